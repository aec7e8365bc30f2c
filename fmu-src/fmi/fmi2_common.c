/* FMI 2.0 front, functions common to Model Exchange and Co-Simulation: each is one call of the
 * version-neutral core (api.h), which checks the call sequence and does the work. */
#include "fmi2Functions.h"
#include "api.h"

#define BEGIN(fn, allowed) FMU_BEGIN(fmi2Status, comp, fn, allowed, FMU_ANY)

/* the core's logger adapter: the FMI 2.0 logger takes the instance name and a format */
static void log_fmi2(const FmuInstance *c, FmuStatus status, const char *category, const char *message)
{
    const fmi2CallbackLogger logger = (fmi2CallbackLogger)c->cb.logger;
    logger(c->cb.environment, c->name ? c->name : "?", (fmi2Status)status, category, message);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions) return NULL;
    const FmuCallbacks cb = { functions->allocateMemory, functions->freeMemory, log_fmi2,
                              (FmuFunction)functions->logger, functions->componentEnvironment };
    return fmu_instantiate(2, "fmi2Instantiate", instanceName, (int)fmuType, fmuGUID, &cb, loggingOn != fmi2False);
}

void fmi2FreeInstance(fmi2Component comp) { fmu_free_instance(comp); }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    BEGIN("fmi2SetDebugLogging", ~FMU_FATAL);
    return (fmi2Status)fmu_set_debug_logging(c, "fmi2SetDebugLogging", loggingOn != fmi2False, nCategories,
                                             categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    BEGIN("fmi2SetupExperiment", FMU_INSTANTIATED);
    (void)toleranceDefined;
    (void)tolerance;
    return (fmi2Status)fmu_setup(c, "fmi2SetupExperiment", startTime, stopTimeDefined != fmi2False, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    BEGIN("fmi2EnterInitializationMode", FMU_INSTANTIATED);
    return (fmi2Status)fmu_enter_init(c, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    BEGIN("fmi2ExitInitializationMode", FMU_INIT);
    return (fmi2Status)fmu_exit_init(c, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component comp)
{
    BEGIN("fmi2Terminate", FMU_RUNNING);
    return (fmi2Status)fmu_terminate(c, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component comp)
{
    BEGIN("fmi2Reset", ~FMU_FATAL);
    return (fmi2Status)fmu_reset(c, "fmi2Reset");
}

/* ---- variable access: fmi2Real = double, fmi2Integer and fmi2Boolean = int ---------------------------- */

#define ACCESS(op, Name, ctype, mask, type, elem)                                                         \
    fmi2Status fmi2##op##Name(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, ctype value[]) \
    {                                                                                                     \
        BEGIN("fmi2" #op #Name, mask);                                                                    \
        return (fmi2Status)fmu_##op(c, "fmi2" #op #Name, vr, nvr, value, type, elem);                     \
    }
#define fmu_Get fmu_get
#define fmu_Set fmu_set
ACCESS(Get, Real, fmi2Real, FMU_READABLE, FMU_REAL, FMU_ELEM_DOUBLE)
ACCESS(Get, Integer, fmi2Integer, FMU_READABLE, FMU_INTEGER, FMU_ELEM_INT)
ACCESS(Get, Boolean, fmi2Boolean, FMU_READABLE, FMU_BOOLEAN, FMU_ELEM_INT)
ACCESS(Set, Real, const fmi2Real, FMU_WRITABLE, FMU_REAL, FMU_ELEM_DOUBLE)
ACCESS(Set, Integer, const fmi2Integer, FMU_WRITABLE, FMU_INTEGER, FMU_ELEM_INT)
ACCESS(Set, Boolean, const fmi2Boolean, FMU_WRITABLE, FMU_BOOLEAN, FMU_ELEM_INT)

/* These models have no String variables: only empty requests succeed. */
fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    BEGIN("fmi2GetString", FMU_READABLE);
    (void)value;
    return (fmi2Status)fmu_no_variables(c, "fmi2GetString", "String", vr, nvr);
}
fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    BEGIN("fmi2SetString", FMU_WRITABLE);
    (void)value;
    return (fmi2Status)fmu_no_variables(c, "fmi2SetString", "String", vr, nvr);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    BEGIN("fmi2GetDirectionalDerivative", FMU_READABLE);
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return (fmi2Status)fmu_not_provided(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative=false");
}

/* ---- FMU state ----------------------------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2GetFMUstate", FMU_STATE_MODES);
    return (fmi2Status)fmu_state_get(c, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate)
{
    BEGIN("fmi2SetFMUstate", FMU_STATE_MODES);
    return (fmi2Status)fmu_state_set(c, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2FreeFMUstate", FMU_STATE_MODES);
    return (fmi2Status)fmu_state_free(c, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size)
{
    BEGIN("fmi2SerializedFMUstateSize", FMU_STATE_MODES);
    return (fmi2Status)fmu_state_size(c, "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    BEGIN("fmi2SerializeFMUstate", FMU_STATE_MODES);
    return (fmi2Status)fmu_state_serialize(c, "fmi2SerializeFMUstate", FMUstate, serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2DeSerializeFMUstate", FMU_STATE_MODES);
    return (fmi2Status)fmu_state_deserialize(c, "fmi2DeSerializeFMUstate", serializedState, size, FMUstate);
}
