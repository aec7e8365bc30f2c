/* Coverage-guided fuzzer (libFuzzer) of the FMI 2.0 API of one model, linked with the model's
 * sources; `make fuzz` builds it with
 *   clang -fsanitize=fuzzer,address,undefined,float-cast-overflow
 * so any sanitizer report (heap misuse, leak, UB incl. float-to-int overflow) aborts the run.
 *
 * The input bytes are decoded into a sequence of FMI calls on two instance slots: instantiate
 * (CS or ME), free, setup, enter/exit initialization, set/get Real/Integer/Boolean with any value
 * reference and value (NaN, Inf, huge, in range), doStep with any tc/h, the ME calls, get/set/free
 * FMU states, serialize/deserialize including corrupted serializations (byte flips of a real state,
 * resealed with the correct hash or not), reset, terminate, status and logging calls.
 * Properties, checked on every call (violation: message and abort()):
 *  - the status is fmi2OK, fmi2Warning, fmi2Discard, fmi2Error or fmi2Fatal;
 *  - fmi2GetReal, fmi2GetDerivatives, fmi2GetContinuousStates, fmi2GetRealStatus returning fmi2OK
 *    give finite values; fmi2GetBoolean gives 0 or 1;
 *  - after fmi2Error the instance refuses work (setup, initialization, doStep, set*, ME mode and
 *    state changes, terminate) until fmi2Reset or fmi2SetFMUstate of a state taken before the error;
 *  - a non-finite value for fmi2SetReal / doStep / SetTime / SetContinuousStates is refused;
 *  - a serialization with exactly one changed byte is refused (FNV-1a changes for any single byte);
 *  - a state taken with fmi2GetFMUstate, and its unchanged serialization, are accepted again. 
 * To spend the calls on live instances, an instance that returned fmi2Error is reset (and mostly
 * initialized again) before the next call unless the next operation byte asks to keep it. */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "fmu.h"

#define SLOTS 2
#define STATES 2

/* ---- input decoding ------------------------------------------------------------------------- */
typedef struct { const uint8_t *p; size_t n; } Input;

static uint8_t u8(Input *in)
{
    if (!in->n) return 0;
    in->n--;
    return *in->p++;
}
static unsigned u16(Input *in) { unsigned a = u8(in); return a | (unsigned)u8(in) << 8; }

static const double specials[] = { NAN, INFINITY, -INFINITY, 0.0, -0.0, 1e308, -1e308, 1e-308, 4.9e-324, 1e17,
                                   -1e17, 1e300, 2147483648.0, -2147483649.0, 9.3e18, 1e-9, 1e6, -1e6, 1.0, -1.0 };
#define NSPECIAL (sizeof specials / sizeof specials[0])

/* any double: special, raw bits, small, or within the variable's declared range */
static double real_value(Input *in, const FmuVariable *v)
{
    switch (u8(in) % 4) {
    case 0: return specials[u8(in) % NSPECIAL];
    case 1: {
        uint64_t bits = 0;
        for (int i = 0; i < 8; i++) bits |= (uint64_t)u8(in) << (8 * i);
        double x;
        memcpy(&x, &bits, sizeof x);
        return x;
    }
    case 2: return (double)(int8_t)u8(in) / 8.0;
    default: {
        double lo = v ? fmax(v->min, -1e4) : -1e4, hi = v ? fmin(v->max, 1e4) : 1e4;
        return lo + (hi - lo) * (double)u16(in) / 65535.0;
    }
    }
}

static fmi2ValueReference any_vr(Input *in, int type)
{
    unsigned k = u8(in);
    if (k >= 250) return (fmi2ValueReference)(FMU_VR_TIME + 1 + u16(in));   /* unknown in both standards */
    if (type >= 0) {                                                 /* mostly the requested type */
        int match[FMU_NVARS], n = 0;
        for (int i = 0; i < FMU_NVARS; i++)
            if ((int)fmu_variables[i].type == type) match[n++] = i;
        if (n && k < 230) return (fmi2ValueReference)match[k % (unsigned)n];
    }
    return (fmi2ValueReference)(k % FMU_NVARS);
}

/* ---- properties -------------------------------------------------------------------------------- */
static void broken(const char *what, int line)
{
    fprintf(stderr, "PROPERTY BROKEN (%s:%d): %s\n", MODEL_IDENTIFIER, line, what);
    abort();
}

typedef struct {
    fmi2Component c;
    fmi2Type type;
    int errored;                  /* 1: returned fmi2Error since the last reset/restore; -1 unknown */
    double time;
    fmi2FMUstate state[STATES];
    int state_errored[STATES];
} Slot;

/* statistics over the whole run, printed at exit with FUZZ_STATS=1 (not part of any property) */
static unsigned long long n_calls, n_dead_calls;
static void print_stats(void)
{
    fprintf(stderr, "%s: %llu FMI calls, %.1f %% on instances in error state\n", MODEL_IDENTIFIER, n_calls,
            100.0 * (double)n_dead_calls / (double)(n_calls ? n_calls : 1));
}

static int trace;                 /* FUZZ_TRACE=1: print every call's line and status */

static fmi2Status check(Slot *s, fmi2Status st, int must_fail, int work, int line)
{
    n_calls++;
    if (trace) fprintf(stderr, "fmi_libfuzzer.c:%d -> %d\n", line, (int)st);
    if (s && s->errored == 1 && work >= 0) n_dead_calls++;   /* work < 0: the recovering fmi2Reset */
    if (st != fmi2OK && st != fmi2Warning && st != fmi2Discard && st != fmi2Error && st != fmi2Fatal)
        broken("status outside OK/Warning/Discard/Error/Fatal", line);
    if (must_fail && st == fmi2OK) broken("invalid call accepted", line);
    if (s && work > 0 && s->errored == 1 && st != fmi2Error) broken("instance in error state did work", line);
    if (s && st == fmi2Error) s->errored = 1;
    return st;
}
#define CHECK(s, call, must_fail, work) check((s), (call), (must_fail), (work), __LINE__)

static void finite_or_die(const double *x, size_t n, int line)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i])) broken("fmi2OK with a non-finite value", line);
}

static int print_log;              /* FUZZ_LOG=1: print every message the FMU logs (a finding explains itself) */

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    if (!name || !category || !message) broken("logger called with NULL", __LINE__);
    if (!print_log) return;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "  [%s %s status %d] ", name, category, (int)status);
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}
static const fmi2CallbackFunctions callbacks = { logger, calloc, free, NULL, NULL };

/* ---- operations ------------------------------------------------------------------------------------ */
static void instantiate(Slot *s, Input *in)
{
    char guid[FMU_GUID_LEN];
    fmu_guid(guid);
    unsigned k = u8(in);
    fmi2Type type = k & 1 ? fmi2ModelExchange : fmi2CoSimulation;
    int bad_guid = (k & 0x70) == 0x70;
    fmi2Component c = fmi2Instantiate("fuzz", type, bad_guid ? "{bad}" : guid, NULL, &callbacks, fmi2False,
                                      (k & 2) ? fmi2True : fmi2False);
    if (bad_guid && c) broken("instantiation with a wrong GUID succeeded", __LINE__);
    if (!c) return;
    memset(s, 0, sizeof *s);
    s->c = c;
    s->type = type;
}

static void free_slot(Slot *s)
{
    for (int k = 0; k < STATES; k++)
        if (s->state[k]) CHECK(NULL, fmi2FreeFMUstate(s->c, &s->state[k]), 0, 0);
    fmi2FreeInstance(s->c);
    memset(s, 0, sizeof *s);
}

static void initialize(Slot *s, double t0)
{
    if (CHECK(s, fmi2SetupExperiment(s->c, fmi2False, 0.0, t0, fmi2False, 0.0), 0, 1) == fmi2OK) s->time = t0;
    CHECK(s, fmi2EnterInitializationMode(s->c), 0, 1);
    CHECK(s, fmi2ExitInitializationMode(s->c), 0, 1);
}

static void reset(Slot *s)
{
    if (CHECK(s, fmi2Reset(s->c), 0, -1) == fmi2OK) { s->errored = 0; s->time = 0.0; }
}

static void lifecycle(Slot *s, Input *in)
{
    switch (u8(in) % 6) {
    case 0: {
        int tol = u8(in) & 1, stop_defined = u8(in) & 1;
        double t0 = real_value(in, NULL), stop = real_value(in, NULL), tolerance = real_value(in, NULL);
        fmi2Status st = CHECK(s, fmi2SetupExperiment(s->c, tol, tolerance, t0, stop_defined, stop),
                              !isfinite(t0), 1);
        if (st == fmi2OK) s->time = t0;
        break;
    }
    case 1: CHECK(s, fmi2EnterInitializationMode(s->c), 0, 1); break;
    case 2: CHECK(s, fmi2ExitInitializationMode(s->c), 0, 1); break;
    case 3: CHECK(s, fmi2Terminate(s->c), 0, 1); break;
    case 4: reset(s); break;
    default: initialize(s, (double)(u8(in) % 4));
    }
}

static void set_values(Slot *s, Input *in)
{
    fmi2ValueReference vr[4];
    double rv[4];
    fmi2Integer iv[4];
    int type = u8(in) % 3, n = u8(in) % 5, non_finite = 0;
    for (int i = 0; i < n; i++) {
        vr[i] = any_vr(in, type);
        const FmuVariable *v = vr[i] < FMU_NVARS ? &fmu_variables[vr[i]] : NULL;
        rv[i] = real_value(in, v);
        non_finite |= !isfinite(rv[i]);
        double clamped = isfinite(rv[i]) ? fmax(-2147483648.0, fmin(2147483647.0, rv[i])) : 0.0;
        iv[i] = (fmi2Integer)clamped;
        if ((u8(in) & 0xF) == 0xF) iv[i] = (fmi2Integer)(u16(in) | (unsigned)u16(in) << 16);
    }
    int null_array = n > 0 && (u8(in) & 0x3F) == 0x3F;
    if (type == FMU_REAL)
        CHECK(s, fmi2SetReal(s->c, null_array ? NULL : vr, (size_t)n, rv), null_array || non_finite, 1);
    else if (type == FMU_INTEGER)
        CHECK(s, fmi2SetInteger(s->c, vr, (size_t)n, null_array ? NULL : iv), null_array, 1);
    else
        CHECK(s, fmi2SetBoolean(s->c, vr, (size_t)n, null_array ? NULL : iv), null_array, 1);
}

static void get_values(Slot *s, Input *in)
{
    fmi2ValueReference vr[FMU_NVARS];
    double rv[FMU_NVARS];
    fmi2Integer iv[FMU_NVARS];
    int type = u8(in) % 4;
    size_t n = 0;
    if (type == 3) {                                     /* every Real variable at once */
        for (int i = 0; i < FMU_NVARS; i++)
            if (fmu_variables[i].type == FMU_REAL) vr[n++] = (fmi2ValueReference)i;
        if (CHECK(s, fmi2GetReal(s->c, vr, n, rv), 0, 0) == fmi2OK) finite_or_die(rv, n, __LINE__);
        return;
    }
    n = 1 + u8(in) % 3;
    for (size_t i = 0; i < n; i++) vr[i] = any_vr(in, type);
    if (type == FMU_REAL) {
        if (CHECK(s, fmi2GetReal(s->c, vr, n, rv), 0, 0) == fmi2OK) finite_or_die(rv, n, __LINE__);
    } else if (type == FMU_INTEGER) {
        CHECK(s, fmi2GetInteger(s->c, vr, n, iv), 0, 0);
    } else if (CHECK(s, fmi2GetBoolean(s->c, vr, n, iv), 0, 0) == fmi2OK) {
        for (size_t i = 0; i < n; i++)
            if (iv[i] != 0 && iv[i] != 1) broken("fmi2GetBoolean gave neither 0 nor 1", __LINE__);
    }
}

static const double step_sizes[] = { 1e-4, 1e-3, 0.01, 0.1, 1.0, 10.0 };
#define SUBSTEP_BUDGET 100.0
static double substeps_left;                                     /* of the current input */

static void do_step(Slot *s, Input *in)
{
    unsigned k = u8(in);
    double h = k < 200 ? step_sizes[k % 6] : real_value(in, NULL);
    double tc = (u8(in) & 0xF) ? s->time : real_value(in, NULL);
    int bad = !isfinite(h) || h <= 0.0 || !isfinite(tc);
    /* Integration is the cheap part of the state space but the dear part of an execution: a legal step
     * of many solver sub-steps costs milliseconds under the sanitizers. So one input may integrate at
     * most SUBSTEP_BUDGET sub-steps in all; a legal step beyond what is left is skipped (beyond 1e7
     * sub-steps the layer refuses it, which is cheap and stays in). The worst-case step is timed by
     * tests/fuzz/worst_step.py instead. */
    fmi2ValueReference vr = VR_solver_step;
    double hmax;
    if (!bad && fmi2GetReal(s->c, &vr, 1, &hmax) == fmi2OK && h / hmax <= 1e7) {
        double substeps = ceil(h / hmax);
        if (substeps > substeps_left) return;
        substeps_left -= substeps;
    }
    if (CHECK(s, fmi2DoStep(s->c, tc, h, fmi2True), bad, 1) == fmi2OK) s->time = tc + h;
}

static void model_exchange(Slot *s, Input *in)
{
    double x[FMU_NX + 2];
    fmi2EventInfo info;
    fmi2Boolean enter, term;
    size_t nx = (u8(in) & 0xF) ? FMU_NX : (size_t)(u8(in) % (FMU_NX + 2));
    switch (u8(in) % 10) {
    case 0: {
        double t = (u8(in) & 3) ? s->time + 0.01 * (double)(u8(in) % 8) : real_value(in, NULL);
        if (CHECK(s, fmi2SetTime(s->c, t), !isfinite(t), 1) == fmi2OK) s->time = t;
        break;
    }
    case 1: {
        int non_finite = 0;
        for (size_t i = 0; i < nx; i++) { x[i] = real_value(in, NULL); non_finite |= !isfinite(x[i]); }
        CHECK(s, fmi2SetContinuousStates(s->c, x, nx), non_finite, 1);
        break;
    }
    case 2:
        if (CHECK(s, fmi2GetDerivatives(s->c, x, nx), 0, 0) == fmi2OK) finite_or_die(x, nx, __LINE__);
        break;
    case 3:
        if (CHECK(s, fmi2GetContinuousStates(s->c, x, nx), 0, 0) == fmi2OK) finite_or_die(x, nx, __LINE__);
        break;
    case 4: CHECK(s, fmi2GetEventIndicators(s->c, x, (size_t)(u8(in) % 2)), 0, 0); break;
    case 5: CHECK(s, fmi2EnterEventMode(s->c), 0, 1); break;
    case 6: CHECK(s, fmi2NewDiscreteStates(s->c, (u8(in) & 0xF) ? &info : NULL), 0, 1); break;
    case 7: CHECK(s, fmi2EnterContinuousTimeMode(s->c), 0, 1); break;
    case 8:
        if (CHECK(s, fmi2GetNominalsOfContinuousStates(s->c, x, nx), 0, 0) == fmi2OK)
            finite_or_die(x, nx, __LINE__);
        break;
    default:
        CHECK(s, fmi2CompletedIntegratorStep(s->c, fmi2True, (u8(in) & 0xF) ? &enter : NULL, &term), 0, 1);
    }
}

/* serialize state k, corrupt it (byte flips, optionally resealed), deserialize, maybe restore it */
static void serialized(Slot *s, Input *in, int k)
{
    size_t size = 0;
    if (!s->state[k] || CHECK(s, fmi2SerializedFMUstateSize(s->c, s->state[k], &size), 0, 0) != fmi2OK) return;
    fmi2Byte *buf = malloc(size + 1);
    if (!buf) return;
    int truncated = (u8(in) & 0x1F) == 0x1F;
    if (CHECK(s, fmi2SerializeFMUstate(s->c, s->state[k], buf, truncated ? size / 2 : size), truncated, 0)
        != fmi2OK) {
        free(buf);
        return;
    }
    unsigned flips = u8(in) % 4, reseal = u8(in) & 1;
    int changed = 0;
    for (unsigned f = 0; f < flips; f++) {
        size_t at = (size_t)(u16(in) | (unsigned)u8(in) << 16) % size;
        uint8_t mask = u8(in);
        if (!mask) mask = 0x80;
        buf[at] = (fmi2Byte)((uint8_t)buf[at] ^ mask);
        changed++;
    }
    if (reseal) fmu_snapshot_seal(buf, size);
    size_t n = (u8(in) & 0x1F) == 0x1F ? size - 1 : size;
    fmi2FMUstate fresh = NULL;
    int single_flip = changed == 1 && !reseal;
    fmi2Status st = CHECK(s, fmi2DeSerializeFMUstate(s->c, buf, n, &fresh), n != size || single_flip, 0);
    if (st != fmi2OK && n == size && !changed) broken("an unchanged serialized state was refused", __LINE__);
    free(buf);
    if (st != fmi2OK || !fresh) return;
    int other = u8(in) % STATES;
    if (s->state[other]) CHECK(NULL, fmi2FreeFMUstate(s->c, &s->state[other]), 0, 0);
    s->state[other] = fresh;
    s->state_errored[other] = changed ? -1 : s->state_errored[k];    /* altered: mode unknown */
}

static void fmu_state(Slot *s, Input *in)
{
    int k = u8(in) % STATES;
    switch (u8(in) % 4) {
    case 0:
        if (CHECK(s, fmi2GetFMUstate(s->c, &s->state[k]), 0, 0) == fmi2OK) s->state_errored[k] = s->errored;
        break;
    case 1:
        if (s->state[k]) {
            fmi2Status st = CHECK(s, fmi2SetFMUstate(s->c, s->state[k]), 0, 0);
            if (st == fmi2OK) s->errored = s->state_errored[k];
            else if (s->state_errored[k] != -1) broken("a state taken by fmi2GetFMUstate was refused", __LINE__);
        } else {
            CHECK(s, fmi2SetFMUstate(s->c, NULL), 1, 0);
        }
        break;
    case 2:
        CHECK(s, fmi2FreeFMUstate(s->c, &s->state[k]), 0, 0);
        break;
    default: serialized(s, in, k);
    }
}

static void misc(Slot *s, Input *in)
{
    double r;
    fmi2Integer i;
    fmi2Boolean b;
    fmi2Status st;
    const char *cats[] = { "logEvents", "logStatusError", "nope" };
    switch (u8(in) % 12) {
    case 0: CHECK(s, fmi2SetDebugLogging(s->c, u8(in) & 1, (size_t)(u8(in) % 4), cats), 0, 0); break;
    case 1:
        if (CHECK(s, fmi2GetRealStatus(s->c, (fmi2StatusKind)(u8(in) % 4), &r), 0, 0) == fmi2OK)
            finite_or_die(&r, 1, __LINE__);
        break;
    case 2: CHECK(s, fmi2GetBooleanStatus(s->c, (fmi2StatusKind)(u8(in) % 4), &b), 0, 0); break;
    case 3: CHECK(s, fmi2GetStatus(s->c, fmi2DoStepStatus, &st), 0, 0); break;
    case 4: CHECK(s, fmi2GetIntegerStatus(s->c, fmi2DoStepStatus, &i), 0, 0); break;
    case 5: CHECK(s, fmi2CancelStep(s->c), 1, 0); break;
    case 6: CHECK(s, fmi2GetDirectionalDerivative(s->c, NULL, 0, NULL, 0, NULL, NULL), 1, 0); break;
    case 7: CHECK(s, fmi2GetRealOutputDerivatives(s->c, NULL, 0, NULL, NULL), 1, 0); break;
    case 8: CHECK(s, fmi2SetRealInputDerivatives(s->c, NULL, 0, NULL, NULL), 1, 1); break;
    case 9: {
        fmi2String str = NULL;
        CHECK(s, fmi2GetStringStatus(s->c, fmi2PendingStatus, &str), 0, 0);
        break;
    }
    case 10: {
        fmi2ValueReference vr = 0;
        fmi2String str = NULL;
        CHECK(s, fmi2GetString(s->c, &vr, u8(in) % 2, &str), 0, 0);
        if (strcmp(fmi2GetVersion(), "2.0") || strcmp(fmi2GetTypesPlatform(), "default"))
            broken("wrong version or types platform", __LINE__);
        break;
    }
    default: {
        fmi2ValueReference vr = 0;
        fmi2String str = "x";
        CHECK(s, fmi2SetString(s->c, &vr, u8(in) % 2, &str), 0, 1);
    }
    }
}

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc; (void)argv;
    if (getenv("FUZZ_STATS")) atexit(print_stats);
    trace = getenv("FUZZ_TRACE") != NULL;
    print_log = getenv("FUZZ_LOG") != NULL;
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    Input in = { data, size };
    Slot slots[SLOTS];
    substeps_left = SUBSTEP_BUDGET;
    memset(slots, 0, sizeof slots);
    for (int calls = 0; in.n > 0 && calls < 2000; calls++) {
        unsigned op = u8(&in);
        Slot *s = &slots[(op >> 7) & 1];
        if (!s->c) { instantiate(s, &in); continue; }
        if (s->errored == 1 && (op & 0x70) != 0x70) {       /* recover (7 of 8): keep the calls on live work */
            reset(s);
            if (op & 0x20) initialize(s, 0.0);
        }
        switch (op & 0xF) {
        case 0: lifecycle(s, &in); break;
        case 1: case 2: set_values(s, &in); break;
        case 3: get_values(s, &in); break;
        case 4: case 5: case 6: do_step(s, &in); break;
        case 7: case 8: model_exchange(s, &in); break;
        case 9: case 10: fmu_state(s, &in); break;
        case 11: misc(s, &in); break;
        case 12: initialize(s, (double)(u8(&in) % 4)); break;
        case 13: if ((u8(&in) & 7) == 7) free_slot(s); else reset(s); break;
        default: get_values(s, &in);
        }
    }
    for (int i = 0; i < SLOTS; i++)
        if (slots[i].c) free_slot(&slots[i]);
    return 0;
}
