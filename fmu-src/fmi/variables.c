/* Expansion of the model's variable declaration (config.h) into the tables of variables.h. */
#include <stdio.h>
#include "variables.h"

#define P_(id, start, lo, hi, unit, desc) \
    { #id, FMU_REAL, FMU_PARAMETER, FMU_FIXED, FMU_EXACT, start, lo, hi, unit, desc, -1, NULL },
#define IP_(id, start, lo, hi, desc) \
    { #id, FMU_INTEGER, FMU_PARAMETER, FMU_FIXED, FMU_EXACT, start, lo, hi, NULL, desc, -1, NULL },
#define BP_(id, start, desc) \
    { #id, FMU_BOOLEAN, FMU_PARAMETER, FMU_FIXED, FMU_EXACT, start, 0, 1, NULL, desc, -1, NULL },
#define IN_(id, start, lo, hi, unit, desc) \
    { #id, FMU_REAL, FMU_INPUT, FMU_CONTINUOUS, FMU_EXACT, start, lo, hi, unit, desc, -1, NULL },
#define OUT_(id, unit, desc, deps) \
    { #id, FMU_REAL, FMU_OUTPUT, FMU_CONTINUOUS, FMU_CALCULATED, 0, -FMU_INF, FMU_INF, unit, desc, -1, deps },
#define ST_(id, caus, start, unit, desc) \
    { #id, FMU_REAL, FMU_##caus, FMU_CONTINUOUS, FMU_EXACT, start, -FMU_INF, FMU_INF, unit, desc, -1, #id },
#define DER_(state, unit, desc, deps) \
    { "der(" #state ")", FMU_REAL, FMU_LOCAL, FMU_CONTINUOUS, FMU_CALCULATED, 0, -FMU_INF, FMU_INF, unit, desc, \
      VR_##state, deps },

const FmuVariable fmu_variables[FMU_NVARS] = {
    FMU_ALL_VARIABLES(P_, IP_, BP_, IN_, OUT_, ST_, DER_)
};

#define NONE_(...)
#define PAIR_(id, ...) { VR_##id, VR_der_##id },
const FmuState fmu_states[FMU_NX > 0 ? FMU_NX : 1] = {
    FMU_ALL_VARIABLES(NONE_, NONE_, NONE_, NONE_, NONE_, PAIR_, NONE_)
};

/* FNV-1a over everything in the table that an importer relies on. */
static unsigned long long fnv(unsigned long long h, const char *s)
{
    for (; s && *s; s++) { h ^= (unsigned char)*s; h *= 1099511628211ULL; }
    return h * 1099511628211ULL;
}

/* `x` in decimal followed by `sep` at p; returns the end. (What snprintf "%d" writes: the GUID is
 * computed at every instantiation and FMU state, so it stays free of the stdio machinery.) */
static char *put_int(char *p, int x, char sep)
{
    char digits[12];
    int n = 0;
    unsigned u = x < 0 ? 0u - (unsigned)x : (unsigned)x;
    do { digits[n++] = (char)('0' + u % 10u); u /= 10u; } while (u);
    if (x < 0) *p++ = '-';
    while (n) *p++ = digits[--n];
    *p = sep;
    return sep ? p + 1 : p;
}

void fmu_guid(char out[FMU_GUID_LEN])
{
    unsigned long long a = 14695981039346656037ULL, b = 0x9e3779b97f4a7c15ULL;
    char buf[64];
    a = fnv(a, MODEL_IDENTIFIER); b = fnv(b, MODEL_IDENTIFIER);
    for (int i = 0; i < FMU_NVARS; i++) {
        const FmuVariable *v = &fmu_variables[i];
        char *p = put_int(buf, i, '/');                         /* "%d/%d/%d/%d/%d" */
        p = put_int(p, (int)v->type, '/');
        p = put_int(p, (int)v->causality, '/');
        p = put_int(p, (int)v->variability, '/');
        put_int(p, v->derivative_of, '\0');
        a = fnv(fnv(a, v->name), buf);
        b = fnv(fnv(b, buf), v->name);
    }
    snprintf(out, FMU_GUID_LEN, "{%08llx-%04llx-%04llx-%04llx-%012llx}", a >> 32, (a >> 16) & 0xffff,
             a & 0xffff, b >> 48, b & 0xffffffffffffULL);
}
