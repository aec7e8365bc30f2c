/* FMI 2.0 functions common to Model Exchange and Co-Simulation:
 * instantiation, initialization, variable access, logging, FMU state. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "api.h"
#include "extra.h"

/* ---- call-sequence helpers ----------------------------------------------- */

static const char *mode_name(int mode)
{
    switch (mode) {
    case FMU_INSTANTIATED: return "instantiated";
    case FMU_INIT: return "initializationMode";
    case FMU_STEP_DONE: return "stepComplete";
    case FMU_EVENT: return "eventMode";
    case FMU_CONT: return "continuousTimeMode";
    case FMU_TERMINATED: return "terminated";
    case FMU_ERROR: return "error";
    default: return "fatal";
    }
}

fmi2Status fmu_illegal(FmuInstance *c, const char *fn, int iface)
{
    if (c->d.mode == FMU_FATAL) return fmi2Fatal;
    if (iface == FMU_ONLY_CS && c->type != fmi2CoSimulation)
        return fmu_error(c, "%s: only available for Co-Simulation, not in a Model Exchange instance", fn);
    if (iface == FMU_ONLY_ME && c->type != fmi2ModelExchange)
        return fmu_error(c, "%s: only available for Model Exchange, not in a Co-Simulation instance", fn);
    return fmu_error(c, "%s: illegal call sequence: not allowed in state %s", fn, mode_name(c->d.mode));
}

static void load_start_values(FmuInstance *c)
{
    memset(&c->d, 0, sizeof c->d);
    for (int i = 0; i < FMU_NVARS; i++) c->d.v[i] = fmu_variables[i].start;
    c->d.mode = FMU_INSTANTIATED;
    extra_reset(c);
}

/* ---- instantiation ---------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    FmuInstance tmp;                                   /* for logging before allocation */
    memset(&tmp, 0, sizeof tmp);
    tmp.cb = *functions;
    tmp.name = (char *)(instanceName ? instanceName : "?");
    char guid[FMU_GUID_LEN];
    fmu_guid(guid);
    if (!instanceName || !*instanceName) {
        fmu_error(&tmp, "fmi2Instantiate: instanceName must be a non-empty string");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        fmu_error(&tmp, "fmi2Instantiate: unknown fmuType %d", (int)fmuType);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, guid) != 0) {
        fmu_error(&tmp, "fmi2Instantiate: GUID %s does not match this binary (%s)", fmuGUID ? fmuGUID : "NULL",
                  guid);
        return NULL;
    }
    FmuInstance *c = functions->allocateMemory(1, sizeof *c);
    char *name = functions->allocateMemory(strlen(instanceName) + 1, 1);
    if (!c || !name) {
        if (c) functions->freeMemory(c);
        if (name) functions->freeMemory(name);
        fmu_error(&tmp, "fmi2Instantiate: out of memory");
        return NULL;
    }
    memset(c, 0, sizeof *c);
    strcpy(name, instanceName);
    c->magic = FMU_MAGIC;
    c->cb = *functions;
    c->name = name;
    c->type = fmuType;
    c->logging_on = loggingOn != fmi2False;
    c->categories = FMU_LOG_ALL;
    if (extra_create(c) != fmi2OK) {
        fmu_error(&tmp, "fmi2Instantiate: the model's extra state could not be created");
        extra_free(c);
        functions->freeMemory(name);
        functions->freeMemory(c);
        return NULL;
    }
    load_start_values(c);
    fmu_log(c, fmi2OK, FMU_LOG_EVENTS, "fmi2Instantiate: %s instance of %s",
            fmuType == fmi2CoSimulation ? "Co-Simulation" : "Model Exchange", MODEL_IDENTIFIER);
    return c;
}

void fmi2FreeInstance(fmi2Component comp)
{
    FmuInstance *c = comp;
    if (!c || c->magic != FMU_MAGIC) return;
    fmi2CallbackFreeMemory release = c->cb.freeMemory;
    extra_free(c);
    c->magic = 0;
    release(c->name);
    release(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    FMU_BEGIN("fmi2SetDebugLogging", ~FMU_FATAL, FMU_ANY);
    if (nCategories > 0 && !categories)
        return fmu_error(c, "fmi2SetDebugLogging: categories is NULL but nCategories = %zu", nCategories);
    unsigned mask = nCategories == 0 ? FMU_LOG_ALL : 0;
    for (size_t i = 0; i < nCategories; i++) {
        int bit = fmu_log_category(categories[i]);
        if (!bit) return fmu_error(c, "fmi2SetDebugLogging: unknown log category \"%s\"",
                                   categories[i] ? categories[i] : "NULL");
        mask |= (unsigned)bit;
    }
    c->logging_on = loggingOn != fmi2False;
    c->categories = mask;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    FMU_BEGIN("fmi2SetupExperiment", FMU_INSTANTIATED, FMU_ANY);
    (void)toleranceDefined;
    (void)tolerance;
    if (!isfinite(startTime))
        return fmu_error(c, "fmi2SetupExperiment: startTime = %g is not finite", startTime);
    if (stopTimeDefined && (!isfinite(stopTime) || stopTime < startTime))
        return fmu_error(c, "fmi2SetupExperiment: stopTime = %g must be finite and >= startTime = %g", stopTime,
                         startTime);
    c->d.time = startTime;
    c->d.stop_defined = stopTimeDefined != fmi2False;
    c->d.stop_time = c->d.stop_defined ? stopTime : 0.0;   /* an undefined stopTime may be garbage */
    c->d.outputs_valid = false;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    FMU_BEGIN("fmi2EnterInitializationMode", FMU_INSTANTIATED, FMU_ANY);
    c->d.mode = FMU_INIT;
    c->d.outputs_valid = false;
    fmu_log(c, fmi2OK, FMU_LOG_EVENTS, "fmi2EnterInitializationMode: initialization mode at t = %.17g", c->d.time);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    FMU_BEGIN("fmi2ExitInitializationMode", FMU_INIT, FMU_ANY);
    if (model_check(c) != fmi2OK) {
        if (c->d.mode != FMU_ERROR) return fmu_error(c, "fmi2ExitInitializationMode: invalid parameters");
        return fmi2Error;
    }
    model_initialize(c);
    c->d.outputs_valid = false;
    if (fmu_update(c) != fmi2OK) return fmi2Error;
    c->d.mode = c->type == fmi2CoSimulation ? FMU_STEP_DONE : FMU_EVENT;
    fmu_log(c, fmi2OK, FMU_LOG_EVENTS, "fmi2ExitInitializationMode: parameters accepted, %s",
            c->type == fmi2CoSimulation ? "ready to step" : "event mode");
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp)
{
    FMU_BEGIN("fmi2Terminate", FMU_STEP_DONE | FMU_EVENT | FMU_CONT, FMU_ANY);
    c->d.mode = FMU_TERMINATED;
    fmu_log(c, fmi2OK, FMU_LOG_EVENTS, "fmi2Terminate: terminated at t = %.17g", c->d.time);
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp)
{
    FMU_BEGIN("fmi2Reset", ~FMU_FATAL, FMU_ANY);
    load_start_values(c);
    fmu_log(c, fmi2OK, FMU_LOG_EVENTS, "fmi2Reset: back to the start values");
    return fmi2OK;
}

/* ---- variable access -------------------------------------------------------- */

#define FMU_READABLE (FMU_INIT | FMU_STEP_DONE | FMU_EVENT | FMU_CONT | FMU_TERMINATED | FMU_ERROR)
#define FMU_WRITABLE (FMU_INSTANTIATED | FMU_INIT | FMU_STEP_DONE | FMU_EVENT | FMU_CONT)

static const char *type_name(FmuType t)
{
    return t == FMU_REAL ? "Real" : t == FMU_INTEGER ? "Integer" : "Boolean";
}

static fmi2Status check_refs(FmuInstance *c, const char *fn, const fmi2ValueReference vr[], size_t nvr,
                             const void *values, FmuType type)
{
    if (nvr > 0 && (!vr || !values)) return fmu_error(c, "%s: NULL array for %zu values", fn, nvr);
    for (size_t i = 0; i < nvr; i++)
        if (vr[i] >= FMU_NVARS || fmu_variables[vr[i]].type != type)
            return fmu_error(c, "%s: no %s variable has value reference %u", fn, type_name(type), vr[i]);
    return fmi2OK;
}

static fmi2Status get_values(fmi2Component comp, const char *fn, const fmi2ValueReference vr[], size_t nvr,
                             void *values, FmuType type)
{
    FMU_BEGIN(fn, FMU_READABLE, FMU_ANY);
    if (check_refs(c, fn, vr, nvr, values, type) != fmi2OK) return fmi2Error;
    bool calculated = false;                      /* only calculated variables need an evaluation */
    for (size_t i = 0; i < nvr; i++) calculated |= fmu_variables[vr[i]].initial == FMU_CALCULATED;
    if (calculated && c->d.mode != FMU_ERROR && c->d.mode != FMU_TERMINATED && fmu_update(c) != fmi2OK)
        return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {            /* guaranteed: finite, and integers within int */
        double x = c->d.v[vr[i]];
        if (!isfinite(x) || (type != FMU_REAL && !(x >= -2147483648.0 && x <= 2147483647.0)))
            return fmu_error(c, "%s: %s = %g cannot be returned (not finite or beyond the type's range)", fn,
                             fmu_variables[vr[i]].name, x);
        if (type == FMU_REAL) ((fmi2Real *)values)[i] = x;
        else ((fmi2Integer *)values)[i] = (fmi2Integer)x;   /* fmi2Boolean is int too */
    }
    return fmi2OK;
}

/* May this variable be set now? (FMI 2.0 sections 3.2.3 / 4.2.4) */
static bool settable(const FmuInstance *c, const FmuVariable *var)
{
    if (var->initial == FMU_CALCULATED) return false;
    if (c->d.mode & (FMU_INSTANTIATED | FMU_INIT)) return true;   /* parameters, inputs, start values */
    return var->causality == FMU_INPUT;                            /* afterwards inputs only */
}

static fmi2Status set_values(fmi2Component comp, const char *fn, const fmi2ValueReference vr[], size_t nvr,
                             const void *values, FmuType type)
{
    FMU_BEGIN(fn, FMU_WRITABLE, FMU_ANY);
    if (check_refs(c, fn, vr, nvr, values, type) != fmi2OK) return fmi2Error;
    /* validate everything first, so a refused call changes nothing */
    for (size_t i = 0; i < nvr; i++) {
        const FmuVariable *var = &fmu_variables[vr[i]];
        double x = type == FMU_REAL ? ((const fmi2Real *)values)[i] : (double)((const fmi2Integer *)values)[i];
        if (!settable(c, var))
            return fmu_error(c, "%s: %s cannot be set in state %s", fn, var->name, mode_name(c->d.mode));
        if (!isfinite(x)) return fmu_error(c, "%s: %s = %g is not a finite number", fn, var->name, x);
        if (type != FMU_BOOLEAN && (x < var->min || x > var->max))
            return fmu_error(c, "%s: %s = %.17g is outside its range [%g, %g]", fn, var->name, x, var->min,
                             var->max);
    }
    for (size_t i = 0; i < nvr; i++) {
        double x = type == FMU_REAL ? ((const fmi2Real *)values)[i] : (double)((const fmi2Integer *)values)[i];
        if (type == FMU_BOOLEAN) x = x != 0.0;
        if (c->d.v[vr[i]] != x) {                 /* an unchanged value keeps the outputs valid */
            c->d.v[vr[i]] = x;
            c->d.outputs_valid = false;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    return get_values(c, "fmi2GetReal", vr, nvr, value, FMU_REAL);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    return get_values(c, "fmi2GetInteger", vr, nvr, value, FMU_INTEGER);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    return get_values(c, "fmi2GetBoolean", vr, nvr, value, FMU_BOOLEAN);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    return set_values(c, "fmi2SetReal", vr, nvr, value, FMU_REAL);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    return set_values(c, "fmi2SetInteger", vr, nvr, value, FMU_INTEGER);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    return set_values(c, "fmi2SetBoolean", vr, nvr, value, FMU_BOOLEAN);
}

/* These models have no String variables: only empty requests succeed. */
fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    FMU_BEGIN("fmi2GetString", FMU_READABLE, FMU_ANY);
    (void)value;
    if (nvr > 0) return fmu_error(c, "fmi2GetString: no String variable has value reference %u", vr ? vr[0] : 0u);
    return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    FMU_BEGIN("fmi2SetString", FMU_WRITABLE, FMU_ANY);
    (void)value;
    if (nvr > 0) return fmu_error(c, "fmi2SetString: no String variable has value reference %u", vr ? vr[0] : 0u);
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    FMU_BEGIN("fmi2GetDirectionalDerivative", FMU_READABLE, FMU_ANY);
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return fmu_error(c, "fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative=false)");
}

/* ---- FMU state ----------------------------------------------------------------- */

#define FMU_STATE_MODES (FMU_INSTANTIATED | FMU_INIT | FMU_STEP_DONE | FMU_EVENT | FMU_CONT | FMU_TERMINATED | \
                         FMU_ERROR)

typedef struct { size_t size; char bytes[]; } Snapshot;

static Snapshot *snapshot_alloc(FmuInstance *c, size_t size)
{
    Snapshot *s = fmu_calloc(c, 1, sizeof(Snapshot) + size);
    if (s) s->size = size;
    return s;
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate)
{
    FMU_BEGIN("fmi2GetFMUstate", FMU_STATE_MODES, FMU_ANY);
    if (!FMUstate) return fmu_error(c, "fmi2GetFMUstate: FMUstate is NULL");
    size_t size = fmu_snapshot_size(c);
    Snapshot *s = *FMUstate;
    if (!s || s->size != size) {                 /* reuse a state of the right size */
        Snapshot *fresh = snapshot_alloc(c, size);
        if (!fresh) return fmu_error(c, "fmi2GetFMUstate: out of memory");
        fmu_free(c, s);
        s = fresh;
    }
    fmu_snapshot_write(c, s->bytes);
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate)
{
    FMU_BEGIN("fmi2SetFMUstate", FMU_STATE_MODES, FMU_ANY);
    const Snapshot *s = FMUstate;
    if (!s) return fmu_error(c, "fmi2SetFMUstate: FMUstate is NULL");
    return fmu_snapshot_read(c, s->bytes, s->size);
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate)
{
    FMU_BEGIN("fmi2FreeFMUstate", FMU_STATE_MODES, FMU_ANY);
    if (!FMUstate) return fmu_error(c, "fmi2FreeFMUstate: FMUstate is NULL");
    fmu_free(c, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size)
{
    FMU_BEGIN("fmi2SerializedFMUstateSize", FMU_STATE_MODES, FMU_ANY);
    const Snapshot *s = FMUstate;
    if (!s || !size) return fmu_error(c, "fmi2SerializedFMUstateSize: NULL argument");
    *size = s->size;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    FMU_BEGIN("fmi2SerializeFMUstate", FMU_STATE_MODES, FMU_ANY);
    const Snapshot *s = FMUstate;
    if (!s || !serializedState) return fmu_error(c, "fmi2SerializeFMUstate: NULL argument");
    if (size < s->size)
        return fmu_error(c, "fmi2SerializeFMUstate: buffer of %zu bytes, %zu needed", size, s->size);
    memcpy(serializedState, s->bytes, s->size);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    FMU_BEGIN("fmi2DeSerializeFMUstate", FMU_STATE_MODES, FMU_ANY);
    if (!serializedState || !FMUstate) return fmu_error(c, "fmi2DeSerializeFMUstate: NULL argument");
    /* every check of fmi2SetFMUstate, without loading (the instance stays unchanged) */
    if (fmu_snapshot_check(c, serializedState, size) != fmi2OK)
        return fmu_error(c, "fmi2DeSerializeFMUstate: the serialized state is invalid");
    Snapshot *s = snapshot_alloc(c, size);
    if (!s) return fmu_error(c, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(s->bytes, serializedState, size);
    *FMUstate = s;                               /* output only: a new state */
    return fmi2OK;
}
