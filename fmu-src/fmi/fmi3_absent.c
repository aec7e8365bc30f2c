/* FMI 3.0 front: the parts of the API for what these models do not have (variables of other types,
 * clocks, structural parameters, per-element dependencies, derivatives, scheduled execution). Every
 * function is exported, as FMI 3.0 requires; each refuses a non-empty request with a logged fmi3Error. */
#include "fmi3_front.h"

/* swallows the arguments a refusing function does not read */
static void fmi3_ignore(int none, ...) { (void)none; }

/* Getters and setters of a type without variables: only empty requests succeed. */
#define NONE3(Name, ctype)                                                                                  \
    fmi3Status fmi3Get##Name(fmi3Instance instance, const fmi3ValueReference valueReferences[],             \
                             size_t nValueReferences, ctype values[], size_t nValues)                       \
    {                                                                                                       \
        (void)values; (void)nValues;                                                                        \
        CALL3("fmi3Get" #Name, FMU_READABLE, FMU_ANY,                                                       \
              fmu_no_variables(c, "fmi3Get" #Name, #Name, valueReferences, nValueReferences));              \
    }                                                                                                       \
    fmi3Status fmi3Set##Name(fmi3Instance instance, const fmi3ValueReference valueReferences[],             \
                             size_t nValueReferences, const ctype values[], size_t nValues)                 \
    {                                                                                                       \
        (void)values; (void)nValues;                                                                        \
        CALL3("fmi3Set" #Name, FMU_WRITABLE, FMU_ANY,                                                       \
              fmu_no_variables(c, "fmi3Set" #Name, #Name, valueReferences, nValueReferences));              \
    }
NONE3(Float32, fmi3Float32)
NONE3(Int8, fmi3Int8)
NONE3(UInt8, fmi3UInt8)
NONE3(Int16, fmi3Int16)
NONE3(UInt16, fmi3UInt16)
NONE3(UInt32, fmi3UInt32)
NONE3(Int64, fmi3Int64)
NONE3(UInt64, fmi3UInt64)
NONE3(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    (void)valueSizes; (void)values; (void)nValues;
    CALL3("fmi3GetBinary", FMU_READABLE, FMU_ANY,
          fmu_no_variables(c, "fmi3GetBinary", "Binary", valueReferences, nValueReferences));
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes; (void)values; (void)nValues;
    CALL3("fmi3SetBinary", FMU_WRITABLE, FMU_ANY,
          fmu_no_variables(c, "fmi3SetBinary", "Binary", valueReferences, nValueReferences));
}

/* ---- clocks: the models have none ----------------------------------------------------------------------- */
#define NO_CLOCK3(fn, args, unused)                                                                         \
    fmi3Status fn args                                                                                      \
    {                                                                                                       \
        fmi3_ignore unused;                                                                                 \
        CALL3(#fn, ~FMU_FATAL, FMU_ANY, fmu_no_variables(c, #fn, "Clock", valueReferences, nValueReferences)); \
    }
NO_CLOCK3(fmi3GetClock, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         fmi3Clock values[]), (0, values))
NO_CLOCK3(fmi3SetClock, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const fmi3Clock values[]), (0, values))
NO_CLOCK3(fmi3GetIntervalDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3Float64 intervals[],
                                   fmi3IntervalQualifier qualifiers[]), (0, intervals, qualifiers))
NO_CLOCK3(fmi3GetIntervalFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                    fmi3IntervalQualifier qualifiers[]), (0, counters, resolutions, qualifiers))
NO_CLOCK3(fmi3GetShiftDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3Float64 shifts[]), (0, shifts))
NO_CLOCK3(fmi3GetShiftFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                 size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]), (0, counters, resolutions))
NO_CLOCK3(fmi3SetIntervalDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3Float64 intervals[]), (0, intervals))
NO_CLOCK3(fmi3SetIntervalFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3UInt64 counters[],
                                    const fmi3UInt64 resolutions[]), (0, counters, resolutions))
NO_CLOCK3(fmi3SetShiftDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3Float64 shifts[]), (0, shifts))
NO_CLOCK3(fmi3SetShiftFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                 size_t nValueReferences, const fmi3UInt64 counters[],
                                 const fmi3UInt64 resolutions[]), (0, counters, resolutions))

/* ---- features not provided: refused in every state ------------------------------------------------------ */
#define NOT3(fn, args, why, unused)                                                                         \
    fmi3Status fn args                                                                                      \
    {                                                                                                       \
        fmi3_ignore unused;                                                                                 \
        CALL3(#fn, ~FMU_FATAL, FMU_ANY, fmu_not_provided(c, #fn, why));                                     \
    }
NOT3(fmi3GetNumberOfVariableDependencies, (fmi3Instance instance, fmi3ValueReference valueReference,
     size_t *nDependencies), "providesPerElementDependencies = false", (0, valueReference, nDependencies))
NOT3(fmi3GetVariableDependencies, (fmi3Instance instance, fmi3ValueReference dependent,
     size_t elementIndicesOfDependent[], fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
     fmi3DependencyKind dependencyKinds[], size_t nDependencies), "providesPerElementDependencies = false", (0, dependent, elementIndicesOfDependent, independents, elementIndicesOfIndependents, dependencyKinds,
      nDependencies))
NOT3(fmi3GetDirectionalDerivative, (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
     const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
     fmi3Float64 sensitivity[], size_t nSensitivity), "providesDirectionalDerivatives = false", (0, unknowns, nUnknowns, knowns, nKnowns, seed, nSeed, sensitivity, nSensitivity))
NOT3(fmi3GetAdjointDerivative, (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
     const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
     fmi3Float64 sensitivity[], size_t nSensitivity), "providesAdjointDerivatives = false", (0, unknowns, nUnknowns, knowns, nKnowns, seed, nSeed, sensitivity, nSensitivity))
NOT3(fmi3EnterConfigurationMode, (fmi3Instance instance), "the model has no structural parameters", (0))
NOT3(fmi3ExitConfigurationMode, (fmi3Instance instance), "the model has no structural parameters", (0))
NOT3(fmi3EvaluateDiscreteStates, (fmi3Instance instance), "the model has no clocks", (0))
NOT3(fmi3ActivateModelPartition, (fmi3Instance instance, fmi3ValueReference clockReference,
     fmi3Float64 activationTime), "Scheduled Execution is not supported", (0, clockReference, activationTime))

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: the FMU does not provide Scheduled Execution");
    return NULL;
}
