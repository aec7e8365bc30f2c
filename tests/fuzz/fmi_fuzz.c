/* Seeded property-based fuzzer of the FMI 2.0 API of one model, linked with the
 * model's sources (built with -fsanitize=address,undefined, plus float-cast-overflow when
 * clang is available, by `make fuzz`; plain for valgrind by `make memcheck`). The
 * coverage-guided libFuzzer harness fmi_libfuzzer.c complements it.
 *
 *   fmi_fuzz SEED CALLS     random call sequences; exit 1 on a broken property
 *   fmi_fuzz --cycles N     N instantiate / set up / step / snapshot / free cycles (for valgrind)
 *
 * Properties, checked on the calls this program generates:
 *  - the status is fmi2OK, fmi2Discard or fmi2Error (never garbage, never fatal);
 *  - a call that is invalid by construction (NULL array, unknown value reference, non-finite value,
 *    non-positive / non-finite / huge step, tc not the FMU time, wrong GUID, corrupted serialized state,
 *    ...) returns fmi2Error or fmi2Discard;
 *  - after fmi2Error the instance refuses work (setup, initialization, stepping, setting, mode changes)
 *    until fmi2Reset or fmi2SetFMUstate of a state taken before the error;
 *  - every Real value returned with fmi2OK (fmi2GetReal, fmi2GetDerivatives, fmi2GetContinuousStates,
 *    fmi2GetRealStatus) is finite, and every fmi2GetBoolean value is 0 or 1.
 * Freeing the same instance twice is undefined in FMI (the pointer dangles) and is not generated;
 * fmi2FreeInstance(NULL) and freeing an FMU state twice (NULL after the first) are. */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "variables.h"

#define SLOTS 3
#define STATES 2

static uint64_t rng = 1;
static uint64_t next(void)
{
    rng ^= rng >> 12; rng ^= rng << 25; rng ^= rng >> 27;
    return rng * 2685821657736338717ULL;
}
static int pick(int n) { return (int)(next() % (uint64_t)n); }
static int chance(int percent) { return pick(100) < percent; }

static long calls, errors_seen, failures, dead_calls;   /* dead: on an instance already in error */
static int verbose;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env; (void)category;
    if (!name || !message) { fprintf(stderr, "logger: NULL name or message\n"); failures++; }
    if (verbose) fprintf(stderr, "[%d] %s: %s\n", (int)status, name ? name : "?", message ? message : "?");
}

static const fmi2CallbackFunctions callbacks = { logger, calloc, free, NULL, NULL };

typedef struct {
    fmi2Component c;
    fmi2Type type;
    int errored;               /* an fmi2Error was returned and no reset/restore since */
    double time;
    fmi2FMUstate state[STATES];
    int state_errored[STATES];
} Slot;

static Slot slots[SLOTS];

static void fail(const char *what, int line)
{
    fprintf(stderr, "PROPERTY BROKEN (line %d, call %ld): %s\n", line, calls, what);
    failures++;
}

/* check a status; `invalid`: the call is invalid by construction; `work`: refused when errored */
static fmi2Status check(Slot *s, fmi2Status st, int invalid, int work, int line)
{
    calls++;
    if (s && s->errored && work >= 0) dead_calls++;      /* work < 0: the recovering fmi2Reset */
    if (st != fmi2OK && st != fmi2Discard && st != fmi2Error) fail("status outside OK/Discard/Error", line);
    if (invalid && st == fmi2OK) fail("invalid call accepted", line);
    if (s && work > 0 && s->errored && st != fmi2Error) fail("errored instance did work", line);
    if (s && st == fmi2Error) { s->errored = 1; errors_seen++; }
    return st;
}
#define CHECK(s, call, invalid, work) check((s), (call), (invalid), (work), __LINE__)

static const double odd_values[] = { NAN, INFINITY, -INFINITY, 1e308, -1e308, 1e-308, 0.0, -0.0, 1e12, -1e12 };
static const double steps[] = { 1e-4, 1e-3, 0.01, 0.1, 1.0, 0.0, -1.0, NAN, INFINITY, 1e300, 1e-300, -1e-3 };

static double random_value(const FmuVariable *v, int *odd)
{
    *odd = 0;
    if (chance(15)) {
        double x = odd_values[pick(sizeof odd_values / sizeof odd_values[0])];
        *odd = !isfinite(x) || x < v->min || x > v->max;
        return x;
    }
    double lo = fmax(v->min, -1e3), hi = fmin(v->max, 1e3);
    if (v->type != FMU_REAL) return floor(lo + (hi - lo) * (double)(next() % 1000) / 999.0);
    return lo + (hi - lo) * (double)(next() % 100000) / 99999.0;
}

/* an unknown value reference lies beyond FMU_VR_TIME, the FMI 3.0 time variable */
static fmi2ValueReference random_vr(int *unknown)
{
    *unknown = chance(5);
    return *unknown ? (fmi2ValueReference)(FMU_VR_TIME + 1 + pick(1000)) : (fmi2ValueReference)pick(FMU_NVARS);
}

static void instantiate(Slot *s)
{
    char guid[FMU_GUID_LEN];
    fmu_guid(guid);
    int bad = chance(5);
    const char *g = bad ? "{not-the-guid}" : guid;
    const char *name = chance(3) ? NULL : "fuzz";
    if (name == NULL) bad = 1;
    fmi2Type type = chance(50) ? fmi2CoSimulation : fmi2ModelExchange;
    const fmi2CallbackFunctions *cb = chance(2) ? NULL : &callbacks;
    bad |= cb == NULL;
    fmi2Component c = fmi2Instantiate(name, type, g, NULL, cb, fmi2False, chance(30));
    calls++;
    if (bad && c) fail("instantiation with bad arguments succeeded", __LINE__);
    if (c) {
        memset(s, 0, sizeof *s);
        s->c = c;
        s->type = type;
    }
}

static void free_slot(Slot *s)
{
    for (int k = 0; k < STATES; k++)
        if (s->state[k]) { CHECK(NULL, fmi2FreeFMUstate(s->c, &s->state[k]), 0, 0); }
    fmi2FreeInstance(s->c);
    calls++;
    memset(s, 0, sizeof *s);
}

static void set_values(Slot *s)
{
    fmi2ValueReference vr[4];
    double rv[4];
    int iv[4];
    int n = pick(4) + (chance(5) ? 0 : 1), invalid = 0;
    FmuType type = (FmuType)pick(3);
    for (int i = 0; i < n; i++) {
        int unknown, odd;
        vr[i] = random_vr(&unknown);
        if (!unknown) type = fmu_variables[vr[i]].type;     /* mostly the right type */
        invalid |= unknown;
        if (!unknown && fmu_variables[vr[i]].type != type) invalid = 1;
        const FmuVariable *v = unknown ? &fmu_variables[0] : &fmu_variables[vr[i]];
        rv[i] = random_value(v, &odd);
        iv[i] = (int)fmax(-2e9, fmin(2e9, isfinite(rv[i]) ? rv[i] : 0.0));
        invalid |= type == FMU_REAL && odd;
    }
    int null_array = chance(3) && n > 0;
    invalid |= null_array;
    if (type == FMU_REAL) CHECK(s, fmi2SetReal(s->c, null_array ? NULL : vr, n, rv), invalid, 1);
    else if (type == FMU_INTEGER) CHECK(s, fmi2SetInteger(s->c, vr, n, null_array ? NULL : iv), invalid, 1);
    else CHECK(s, fmi2SetBoolean(s->c, vr, n, null_array ? NULL : iv), invalid, 1);
}

static void get_values(Slot *s)
{
    fmi2ValueReference vr[FMU_NVARS];
    double rv[FMU_NVARS];
    int iv[FMU_NVARS];
    int n = 0, invalid = 0;
    if (chance(30)) {                                  /* every Real variable at once */
        for (int i = 0; i < FMU_NVARS; i++)
            if (fmu_variables[i].type == FMU_REAL) vr[n++] = (fmi2ValueReference)i;
        if (CHECK(s, fmi2GetReal(s->c, vr, n, rv), 0, 0) == fmi2OK)
            for (int i = 0; i < n; i++)
                if (!isfinite(rv[i])) fail("getter returned a non-finite value", __LINE__);
        return;
    }
    int unknown;
    vr[0] = random_vr(&unknown);
    invalid = unknown;
    FmuType type = unknown ? (FmuType)pick(3) : fmu_variables[vr[0]].type;
    if (chance(10)) { type = (FmuType)pick(3); invalid |= !unknown && type != fmu_variables[vr[0]].type; }
    if (type == FMU_REAL) {
        if (CHECK(s, fmi2GetReal(s->c, vr, 1, rv), invalid, 0) == fmi2OK && !isfinite(rv[0]))
            fail("getter returned a non-finite value", __LINE__);
    } else if (type == FMU_INTEGER) CHECK(s, fmi2GetInteger(s->c, vr, 1, iv), invalid, 0);
    else if (CHECK(s, fmi2GetBoolean(s->c, vr, 1, iv), invalid, 0) == fmi2OK && iv[0] != 0 && iv[0] != 1)
        fail("fmi2GetBoolean returned neither 0 nor 1", __LINE__);
}

static void do_step(Slot *s)
{
    double h = steps[pick(sizeof steps / sizeof steps[0])];
    double tc = chance(90) ? s->time : s->time + (chance(50) ? 1.0 : NAN);
    int invalid = !(isfinite(h) && h > 0 && h <= 10.0) || !(tc == s->time) || s->type != fmi2CoSimulation;
    if (CHECK(s, fmi2DoStep(s->c, tc, h, fmi2True), invalid, 1) == fmi2OK) s->time = tc + h;
}

static void model_exchange(Slot *s)
{
    double x[FMU_NX + 2], dx[FMU_NX + 2];
    fmi2EventInfo info;
    fmi2Boolean enter, term;
    int wrong = s->type != fmi2ModelExchange;
    size_t nx = chance(90) ? FMU_NX : (size_t)pick(FMU_NX + 2);
    int bad_nx = nx != FMU_NX;
    switch (pick(9)) {
    case 0: {
        int nan = chance(10);
        CHECK(s, fmi2SetTime(s->c, nan ? NAN : s->time + 0.01), wrong || nan, 1);
        break;
    }
    case 1:
        for (size_t i = 0; i < nx; i++) x[i] = chance(5) ? NAN : (double)pick(100) / 7.0;
        CHECK(s, fmi2SetContinuousStates(s->c, x, nx), wrong || bad_nx, 1);
        break;
    case 2:
        if (CHECK(s, fmi2GetDerivatives(s->c, dx, nx), wrong || bad_nx, 0) == fmi2OK)
            for (size_t i = 0; i < nx; i++)
                if (!isfinite(dx[i])) fail("non-finite derivative", __LINE__);
        break;
    case 3:
        if (CHECK(s, fmi2GetContinuousStates(s->c, x, nx), wrong || bad_nx, 0) == fmi2OK)
            for (size_t i = 0; i < nx; i++)
                if (!isfinite(x[i])) fail("non-finite continuous state", __LINE__);
        break;
    case 4: {
        size_t ni = (size_t)pick(2);
        CHECK(s, fmi2GetEventIndicators(s->c, x, ni), wrong || ni != 0, 0);
        break;
    }
    case 5: CHECK(s, fmi2EnterEventMode(s->c), wrong, 1); break;
    case 6: {
        int null = chance(10);
        CHECK(s, fmi2NewDiscreteStates(s->c, null ? NULL : &info), wrong || null, 1);
        break;
    }
    case 7: CHECK(s, fmi2EnterContinuousTimeMode(s->c), wrong, 1); break;
    default: {
        int null = chance(10);
        CHECK(s, fmi2CompletedIntegratorStep(s->c, fmi2True, null ? NULL : &enter, &term), wrong || null, 1);
    }
    }
}

static void fmu_state(Slot *s)
{
    int k = pick(STATES);
    switch (pick(5)) {
    case 0:
        if (CHECK(s, fmi2GetFMUstate(s->c, &s->state[k]), 0, 0) == fmi2OK) s->state_errored[k] = s->errored;
        break;
    case 1:
        if (s->state[k]) {
            if (CHECK(s, fmi2SetFMUstate(s->c, s->state[k]), 0, 0) == fmi2OK) s->errored = s->state_errored[k];
        } else {
            CHECK(s, fmi2SetFMUstate(s->c, NULL), 1, 0);
        }
        break;
    case 2:                                              /* freeing twice: NULL after the first */
        CHECK(s, fmi2FreeFMUstate(s->c, &s->state[k]), 0, 0);
        CHECK(s, fmi2FreeFMUstate(s->c, &s->state[k]), 0, 0);
        break;
    default: {
        size_t size = 0;
        if (!s->state[k]) break;
        if (CHECK(s, fmi2SerializedFMUstateSize(s->c, s->state[k], &size), 0, 0) != fmi2OK) break;
        fmi2Byte *buf = malloc(size + 8);
        int truncated = chance(10);
        if (CHECK(s, fmi2SerializeFMUstate(s->c, s->state[k], buf, truncated ? size / 2 : size), truncated, 0)
            == fmi2OK) {
            int corrupt = chance(30);
            if (corrupt) buf[pick((int)size)] ^= (fmi2Byte)(1 + pick(255));
            size_t n = chance(10) ? size - 1 : size;
            fmi2FMUstate fresh = NULL;
            /* one changed byte always changes the FNV-1a hash of the state: must be refused */
            fmi2Status st = CHECK(s, fmi2DeSerializeFMUstate(s->c, buf, n, &fresh), n != size || corrupt, 0);
            if (st == fmi2OK && fresh) {
                int other = pick(STATES);
                if (s->state[other]) CHECK(NULL, fmi2FreeFMUstate(s->c, &s->state[other]), 0, 0);
                s->state[other] = fresh;
                s->state_errored[other] = s->state_errored[k];   /* the header holds no mode: same data */
            }
        }
        free(buf);
    }
    }
}

static void misc(Slot *s)
{
    double r;
    int i;
    fmi2Status st;
    const char *cats_ok[] = { "logEvents", "logStatusError" }, *cats_bad[] = { "nope" };
    switch (pick(12)) {
    case 0: CHECK(s, fmi2SetDebugLogging(s->c, fmi2True, 2, cats_ok), 0, 0); break;
    case 1: CHECK(s, fmi2SetDebugLogging(s->c, fmi2True, 1, cats_bad), 1, 0); break;
    case 2: CHECK(s, fmi2SetDebugLogging(s->c, fmi2False, 3, NULL), 1, 0); break;
    case 3: {
        int null = chance(10);
        if (CHECK(s, fmi2GetRealStatus(s->c, fmi2LastSuccessfulTime, null ? NULL : &r), null, 0) == fmi2OK &&
            !isfinite(r))
            fail("fmi2GetRealStatus returned a non-finite time", __LINE__);
        break;
    }
    case 4: CHECK(s, fmi2GetBooleanStatus(s->c, (fmi2StatusKind)pick(4), &i), 0, 0); break;
    case 5: CHECK(s, fmi2GetStatus(s->c, fmi2DoStepStatus, &st), 0, 0); break;
    case 6: CHECK(s, fmi2CancelStep(s->c), 1, 0); break;
    case 7: CHECK(s, fmi2GetDirectionalDerivative(s->c, NULL, 0, NULL, 0, NULL, NULL), 1, 0); break;
    case 8: CHECK(s, fmi2SetRealInputDerivatives(s->c, NULL, 0, NULL, NULL), 1, 1); break;
    case 9: CHECK(s, fmi2GetRealOutputDerivatives(s->c, NULL, 0, NULL, NULL), 1, 0); break;
    case 10: {
        fmi2ValueReference vr = 0;
        fmi2String str = "x";
        CHECK(s, fmi2SetString(s->c, &vr, 1, &str), 1, 1);
        break;
    }
    default: CHECK(s, fmi2GetString(s->c, NULL, 0, NULL), 0, 0);
    }
}

static void lifecycle(Slot *s)
{
    switch (pick(6)) {
    case 0: {
        double t0 = chance(10) ? NAN : (double)pick(10);
        int bad_stop = chance(10);
        double stop = bad_stop ? t0 - 1.0 : t0 + 1e6;
        if (CHECK(s, fmi2SetupExperiment(s->c, fmi2False, 0.0, t0, fmi2True, stop), !isfinite(t0) || bad_stop, 1)
            == fmi2OK)
            s->time = t0;
        break;
    }
    case 1: CHECK(s, fmi2EnterInitializationMode(s->c), 0, 1); break;
    case 2: CHECK(s, fmi2ExitInitializationMode(s->c), 0, 1); break;
    case 3: CHECK(s, fmi2Terminate(s->c), 0, 1); break;
    case 4:
        if (CHECK(s, fmi2Reset(s->c), 0, 0) == fmi2OK) { s->errored = 0; s->time = 0.0; }
        break;
    default:                                             /* a valid initialization, to reach deeper states */
        if (CHECK(s, fmi2SetupExperiment(s->c, fmi2False, 0.0, 0.0, fmi2False, 0.0), 0, 1) == fmi2OK) s->time = 0.0;
        CHECK(s, fmi2EnterInitializationMode(s->c), 0, 1);
        CHECK(s, fmi2ExitInitializationMode(s->c), 0, 1);
    }
}

static int fuzz(uint64_t seed, long n)
{
    rng = seed * 0x9E3779B97F4A7C15ULL + 1;
    memset(slots, 0, sizeof slots);
    fmi2FreeInstance(NULL);
    while (calls < n) {
        Slot *s = &slots[pick(SLOTS)];
        if (!s->c) { instantiate(s); continue; }
        if (s->errored && chance(90)) {                  /* recover mostly: calls go to live instances */
            if (CHECK(s, fmi2Reset(s->c), 0, -1) == fmi2OK) { s->errored = 0; s->time = 0.0; }
            continue;
        }
        switch (pick(10)) {
        case 0: lifecycle(s); break;
        case 1: case 2: set_values(s); break;
        case 3: get_values(s); break;
        case 4: case 5: do_step(s); break;
        case 6: model_exchange(s); break;
        case 7: fmu_state(s); break;
        case 8: misc(s); break;
        default: if (chance(10)) free_slot(s); else lifecycle(s);
        }
    }
    for (int i = 0; i < SLOTS; i++)
        if (slots[i].c) free_slot(&slots[i]);
    printf("%s seed %llu: %ld calls, %ld fmi2Error returns, %.1f %% of calls on instances in error state, "
           "%ld broken properties\n", MODEL_IDENTIFIER, (unsigned long long)seed, calls, errors_seen,
           100.0 * (double)dead_calls / (double)(calls ? calls : 1), failures);
    return failures ? 1 : 0;
}

/* memcheck mode: full, valid life cycles, alternating CS and ME, with snapshots */
static int cycles(long n)
{
    char guid[FMU_GUID_LEN];
    fmu_guid(guid);
    int dead_time = -1;
    for (int i = 0; i < FMU_NVARS; i++)
        if (strcmp(fmu_variables[i].name, "dead_time") == 0) dead_time = i;
    for (long k = 0; k < n; k++) {
        fmi2Type type = k % 2 ? fmi2ModelExchange : fmi2CoSimulation;
        fmi2Component c = fmi2Instantiate("cycle", type, guid, NULL, &callbacks, fmi2False, fmi2False);
        if (!c) { fprintf(stderr, "instantiate failed\n"); return 1; }
        int ok = fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK;
        if (type == fmi2CoSimulation && k % 4 == 0 && dead_time >= 0) {   /* the delay-line allocations */
            fmi2ValueReference vr = (fmi2ValueReference)dead_time;
            double td = 0.05;
            ok &= fmi2SetReal(c, &vr, 1, &td) == fmi2OK;
        }
        ok &= fmi2EnterInitializationMode(c) == fmi2OK && fmi2ExitInitializationMode(c) == fmi2OK;
        fmi2FMUstate st = NULL, copy = NULL;
        for (int i = 0; i < 10 && ok; i++) {
            if (type == fmi2CoSimulation) ok &= fmi2DoStep(c, 1e-4 * i, 1e-4, fmi2True) == fmi2OK;
            else {
                double dx[FMU_NX + 1];
                ok &= fmi2EnterContinuousTimeMode(c) == fmi2OK || i > 0;
                ok &= fmi2GetDerivatives(c, dx, FMU_NX) == fmi2OK;
            }
            if (i == 5) {
                size_t size = 0;
                ok &= fmi2GetFMUstate(c, &st) == fmi2OK && fmi2SerializedFMUstateSize(c, st, &size) == fmi2OK;
                fmi2Byte *buf = malloc(size);
                ok &= fmi2SerializeFMUstate(c, st, buf, size) == fmi2OK;
                ok &= fmi2DeSerializeFMUstate(c, buf, size, &copy) == fmi2OK && fmi2SetFMUstate(c, copy) == fmi2OK;
                free(buf);
            }
        }
        fmi2FreeFMUstate(c, &st);
        fmi2FreeFMUstate(c, &copy);
        if (type == fmi2CoSimulation) fmi2Terminate(c);
        fmi2FreeInstance(c);
        if (!ok) { fprintf(stderr, "cycle %ld failed\n", k); return 1; }
    }
    printf("%s: %ld cycles\n", MODEL_IDENTIFIER, n);
    return 0;
}

int main(int argc, char **argv)
{
    verbose = getenv("FUZZ_VERBOSE") != NULL;
    if (argc == 3 && strcmp(argv[1], "--cycles") == 0) return cycles(atol(argv[2]));
    if (argc == 3) return fuzz(strtoull(argv[1], NULL, 10), atol(argv[2]));
    fprintf(stderr, "usage: %s SEED CALLS | --cycles N\n", argv[0]);
    return 2;
}
