/* The FMI 2.0 API implemented with the FMI 3.0 front's functions, for the fuzzers only: linked with the
 * core and the FMI 3.0 front instead of the FMI 2.0 front (build/fuzz3, build/libfuzzer3), it lets
 * fmi_fuzz.c and fmi_libfuzzer.c drive the FMI 3.0 front with their call sequences and check their
 * properties on it. Each fmi2 call becomes the fmi3 call of the same meaning; the few FMI 2.0 calls
 * without an FMI 3.0 counterpart (fmi2SetupExperiment, fmi2SetRealInputDerivatives, fmi2CancelStep,
 * fmi2Get*Status) go to the core with the same entry checks as the FMI 2.0 front. */
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "fmi3Functions.h"
#include "api.h"

typedef struct { fmi2CallbackFunctions cb; } Env;       /* the fmi2 importer's callbacks */

static void forward_log(fmi3InstanceEnvironment e, fmi3Status status, fmi3String category, fmi3String message)
{
    const Env *env = e;
    if (env->cb.logger) env->cb.logger(env->cb.componentEnvironment, "fmi3", (fmi2Status)status, category, message);
}

static Env *env_of(fmi2Component comp)
{
    const FmuInstance *c = comp;
    return c && c->magic == FMU_MAGIC ? c->cb.environment : NULL;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn)
{
    if (!functions || (type != fmi2CoSimulation && type != fmi2ModelExchange)) return NULL;
    Env *env = calloc(1, sizeof *env);
    if (!env) return NULL;
    env->cb = *functions;
    fmi3Instance c = type == fmi2CoSimulation
        ? fmi3InstantiateCoSimulation(name, guid, resources, visible, loggingOn, fmi3False, fmi3False, NULL, 0, env,
                                      forward_log, NULL)
        : fmi3InstantiateModelExchange(name, guid, resources, visible, loggingOn, env, forward_log);
    if (!c) free(env);
    return c;
}

void fmi2FreeInstance(fmi2Component c)
{
    Env *env = env_of(c);
    fmi3FreeInstance(c);
    free(env);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[])
{
    return (fmi2Status)fmi3SetDebugLogging(c, on != fmi2False, n, categories);
}

/* FMI 3.0 takes the experiment with fmi3EnterInitializationMode: kept in the instance until then */
fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop)
{
    (void)tolDefined; (void)tol;
    FMU_BEGIN(fmi2Status, comp, "fmi2SetupExperiment", FMU_INSTANTIATED, FMU_ANY);
    return (fmi2Status)fmu_setup(c, "fmi2SetupExperiment", start, stopDefined != fmi2False, stop);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    const FmuInstance *c = comp;
    const bool live = c && c->magic == FMU_MAGIC;
    return (fmi2Status)fmi3EnterInitializationMode(comp, fmi3False, 0.0, live ? c->d.time : 0.0,
                                                   live && c->d.stop_defined, live ? c->d.stop_time : 0.0);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return (fmi2Status)fmi3ExitInitializationMode(c); }
fmi2Status fmi2Terminate(fmi2Component c) { return (fmi2Status)fmi3Terminate(c); }
fmi2Status fmi2Reset(fmi2Component c) { return (fmi2Status)fmi3Reset(c); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    return (fmi2Status)fmi3GetFloat64(c, vr, n, v, n);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    return (fmi2Status)fmi3SetFloat64(c, vr, n, v, n);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    return (fmi2Status)fmi3GetInt32(c, vr, n, v, n);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    return (fmi2Status)fmi3SetInt32(c, vr, n, v, n);
}

/* fmi2Boolean is int, fmi3Boolean is bool: converted through a copy */
#define MAX_BOOLEANS 1024
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    fmi3Boolean b[MAX_BOOLEANS];
    if (n > MAX_BOOLEANS) return fmi2Error;
    fmi2Status st = (fmi2Status)fmi3GetBoolean(c, vr, n, v ? b : NULL, n);
    for (size_t i = 0; st == fmi2OK && i < n; i++) v[i] = b[i];
    return st;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{
    fmi3Boolean b[MAX_BOOLEANS];
    if (n > MAX_BOOLEANS) return fmi2Error;
    for (size_t i = 0; v && i < n; i++) b[i] = v[i] != 0;
    return (fmi2Status)fmi3SetBoolean(c, vr, n, v ? b : NULL, n);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    return (fmi2Status)fmi3GetString(c, vr, n, v, n);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{
    return (fmi2Status)fmi3SetString(c, vr, n, v, n);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[])
{
    return (fmi2Status)fmi3GetDirectionalDerivative(c, u, nu, k, nk, dk, nk, du, nu);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { return (fmi2Status)fmi3GetFMUState(c, s); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return (fmi2Status)fmi3SetFMUState(c, s); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { return (fmi2Status)fmi3FreeFMUState(c, s); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{
    return (fmi2Status)fmi3SerializedFMUStateSize(c, s, n);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{
    return (fmi2Status)fmi3SerializeFMUState(c, s, (fmi3Byte *)b, n);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{
    return (fmi2Status)fmi3DeserializeFMUState(c, (const fmi3Byte *)b, n, s);
}

/* ---- Co-Simulation ------------------------------------------------------------------------------------ */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real tc, fmi2Real h, fmi2Boolean noSetPrior)
{
    fmi3Boolean event, terminate, early;
    fmi3Float64 reached;
    return (fmi2Status)fmi3DoStep(c, tc, h, noSetPrior != fmi2False, &event, &terminate, &early, &reached);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[])
{
    return (fmi2Status)fmi3GetOutputDerivatives(c, vr, n, order, v, n);
}

/* no FMI 3.0 counterparts: refused (or, lastSuccessfulTime, answered) by the core as by the FMI 2.0 front */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
{
    (void)vr; (void)n; (void)order; (void)v;
    FMU_BEGIN(fmi2Status, comp, "fmi2SetRealInputDerivatives", FMU_INIT | FMU_STEP_DONE, FMU_ONLY_CS);
    return (fmi2Status)fmu_not_provided(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs = false");
}
fmi2Status fmi2CancelStep(fmi2Component comp)
{
    FMU_BEGIN(fmi2Status, comp, "fmi2CancelStep", 0, FMU_ONLY_CS);
    return fmi2Error;
}
#define STATUS_MODES (FMU_STEP_DONE | FMU_TERMINATED | FMU_ERROR)
#define NO_STATUS(fn, ctype)                                                                               \
    fmi2Status fn(fmi2Component comp, const fmi2StatusKind s, ctype *value)                               \
    {                                                                                                     \
        (void)s; (void)value;                                                                             \
        FMU_BEGIN(fmi2Status, comp, #fn, STATUS_MODES, FMU_ONLY_CS);                                      \
        return (void)c, fmi2Discard;                                                                      \
    }
NO_STATUS(fmi2GetStatus, fmi2Status)
NO_STATUS(fmi2GetIntegerStatus, fmi2Integer)
NO_STATUS(fmi2GetStringStatus, fmi2String)
NO_STATUS(fmi2GetBooleanStatus, fmi2Boolean)
fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value)
{
    FMU_BEGIN(fmi2Status, comp, "fmi2GetRealStatus", STATUS_MODES, FMU_ONLY_CS);
    if (!value || s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = c->d.time;
    return fmi2OK;
}

/* ---- Model Exchange ----------------------------------------------------------------------------------- */

fmi2Status fmi2EnterEventMode(fmi2Component c) { return (fmi2Status)fmi3EnterEventMode(c); }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    fmi3Boolean need, terminate, nominals, values, defined;
    fmi3Float64 next;
    fmi3Boolean *p = info ? &need : NULL;                 /* a NULL fmi2EventInfo: NULL outputs */
    fmi2Status st = (fmi2Status)fmi3UpdateDiscreteStates(c, p, &terminate, &nominals, &values, &defined, &next);
    if (st == fmi2OK && info) {
        info->newDiscreteStatesNeeded = need;
        info->terminateSimulation = terminate;
        info->nominalsOfContinuousStatesChanged = nominals;
        info->valuesOfContinuousStatesChanged = values;
        info->nextEventTimeDefined = defined;
        info->nextEventTime = next;
    }
    return st;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return (fmi2Status)fmi3EnterContinuousTimeMode(c); }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetPrior, fmi2Boolean *enter,
                                       fmi2Boolean *terminate)
{
    fmi3Boolean e, t;
    fmi2Status st = (fmi2Status)fmi3CompletedIntegratorStep(c, noSetPrior != fmi2False, enter ? &e : NULL,
                                                            terminate ? &t : NULL);
    if (st == fmi2OK) { *enter = e; *terminate = t; }
    return st;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { return (fmi2Status)fmi3SetTime(c, t); }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n)
{
    return (fmi2Status)fmi3SetContinuousStates(c, x, n);
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n)
{
    return (fmi2Status)fmi3GetEventIndicators(c, z, n);
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    return (fmi2Status)fmi3GetContinuousStates(c, x, n);
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n)
{
    return (fmi2Status)fmi3GetContinuousStateDerivatives(c, dx, n);
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    return (fmi2Status)fmi3GetNominalsOfContinuousStates(c, x, n);
}
