/* FMI 3.0 front, functions common to Model Exchange and Co-Simulation: each is one call of the
 * version-neutral core (api.h). Memory comes from calloc/free (FMI 3.0 has no memory callbacks). */
#include <stdlib.h>
#include "fmi3_front.h"

/* the core's logger adapter: the FMI 3.0 logger takes no instance name and no format */
static void log_fmi3(const FmuInstance *c, FmuStatus status, const char *category, const char *message)
{
    ((fmi3LogMessageCallback)c->cb.logger)(c->cb.environment, (fmi3Status)status, category, message);
}

static fmi3Instance instantiate(const char *fn, fmi3String name, int type, fmi3String token,
                                fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage, bool logging_on)
{
    const FmuCallbacks cb = { calloc, free, log_fmi3, (FmuFunction)logMessage, env };
    return fmu_instantiate(3, fn, name, type, token, &cb, logging_on);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath; (void)visible;
    return instantiate("fmi3InstantiateModelExchange", instanceName, FMU_MODEL_EXCHANGE, instantiationToken,
                       instanceEnvironment, logMessage, loggingOn);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)intermediateUpdate;           /* never called: providesIntermediateUpdate = false */
    const char *fn = "fmi3InstantiateCoSimulation";
    fmi3Instance c = instantiate(fn, instanceName, FMU_CO_SIMULATION, instantiationToken, instanceEnvironment,
                                 logMessage, loggingOn);
    if (c && (eventModeUsed || nRequiredIntermediateVariables > 0)) {
        fmu_error(c, "%s: %s", fn, eventModeUsed ? "eventModeUsed = true, but the FMU has no event mode in "
                  "Co-Simulation (hasEventMode = false)" : "requiredIntermediateVariables given, but no "
                  "variable can be accessed in intermediate update mode");
        fmu_free_instance(c);
        return NULL;
    }
    return c;
}

void fmi3FreeInstance(fmi3Instance instance) { fmu_free_instance(instance); }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    CALL3("fmi3SetDebugLogging", ~FMU_FATAL, FMU_ANY,
          fmu_set_debug_logging(c, "fmi3SetDebugLogging", loggingOn, nCategories, categories));
}

/* FMI 3.0 sets the experiment when entering initialization mode (FMI 2.0: fmi2SetupExperiment) */
fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    const char *fn = "fmi3EnterInitializationMode";
    BEGIN3(fn, FMU_INSTANTIATED, FMU_ANY);
    (void)toleranceDefined; (void)tolerance;
    if (fmu_setup(c, fn, startTime, stopTimeDefined, stopTime) != FMU_STATUS_OK) return fmi3Error;
    return (fmi3Status)fmu_enter_init(c, fn);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    CALL3("fmi3ExitInitializationMode", FMU_INIT, FMU_ANY, fmu_exit_init(c, "fmi3ExitInitializationMode"));
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    CALL3("fmi3Terminate", FMU_RUNNING, FMU_ANY, fmu_terminate(c, "fmi3Terminate"));
}

fmi3Status fmi3Reset(fmi3Instance instance) { CALL3("fmi3Reset", ~FMU_FATAL, FMU_ANY, fmu_reset(c, "fmi3Reset")); }

/* ---- variable access: Float64 = double, Int32 = int32_t, Boolean = bool ---------------------------------- */

#define GET3(Name, ctype, type, elem)                                                                     \
    fmi3Status fmi3Get##Name(fmi3Instance instance, const fmi3ValueReference valueReferences[],           \
                             size_t nValueReferences, ctype values[], size_t nValues)                     \
    {                                                                                                     \
        BEGIN3("fmi3Get" #Name, FMU_READABLE, FMU_ANY);                                                   \
        if (fmi3_scalars(c, "fmi3Get" #Name, nValueReferences, nValues) != FMU_STATUS_OK) return fmi3Error; \
        return (fmi3Status)fmu_get(c, "fmi3Get" #Name, valueReferences, nValueReferences, values, type, elem); \
    }
#define SET3(Name, ctype, type, elem)                                                                     \
    fmi3Status fmi3Set##Name(fmi3Instance instance, const fmi3ValueReference valueReferences[],           \
                             size_t nValueReferences, const ctype values[], size_t nValues)               \
    {                                                                                                     \
        BEGIN3("fmi3Set" #Name, FMU_WRITABLE, FMU_ANY);                                                   \
        if (fmi3_scalars(c, "fmi3Set" #Name, nValueReferences, nValues) != FMU_STATUS_OK) return fmi3Error; \
        return (fmi3Status)fmu_set(c, "fmi3Set" #Name, valueReferences, nValueReferences, values, type, elem); \
    }
GET3(Float64, fmi3Float64, FMU_REAL, FMU_ELEM_DOUBLE)
GET3(Int32, fmi3Int32, FMU_INTEGER, FMU_ELEM_INT)
GET3(Boolean, fmi3Boolean, FMU_BOOLEAN, FMU_ELEM_BOOL)
SET3(Float64, fmi3Float64, FMU_REAL, FMU_ELEM_DOUBLE)
SET3(Int32, fmi3Int32, FMU_INTEGER, FMU_ELEM_INT)
SET3(Boolean, fmi3Boolean, FMU_BOOLEAN, FMU_ELEM_BOOL)

/* ---- FMU states: the core's objects, each its own serialization --------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    CALL3("fmi3GetFMUState", FMU_STATE_MODES, FMU_ANY, fmu_state_get(c, "fmi3GetFMUState", FMUState));
}
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    CALL3("fmi3SetFMUState", FMU_STATE_MODES, FMU_ANY, fmu_state_set(c, "fmi3SetFMUState", FMUState));
}
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    CALL3("fmi3FreeFMUState", FMU_STATE_MODES, FMU_ANY, fmu_state_free(c, "fmi3FreeFMUState", FMUState));
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    CALL3("fmi3SerializedFMUStateSize", FMU_STATE_MODES, FMU_ANY,
          fmu_state_size(c, "fmi3SerializedFMUStateSize", FMUState, size));
}
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size)
{
    CALL3("fmi3SerializeFMUState", FMU_STATE_MODES, FMU_ANY,
          fmu_state_serialize(c, "fmi3SerializeFMUState", FMUState, (char *)serializedState, size));
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState)
{
    CALL3("fmi3DeserializeFMUState", FMU_STATE_MODES, FMU_ANY,
          fmu_state_deserialize(c, "fmi3DeserializeFMUState", (const char *)serializedState, size, FMUState));
}
