/* FMI 3.0 front, Model Exchange functions. The models have no event indicators and no discrete
 * states: event mode only passes through. */
#include "fmi3_front.h"

#define ME3(fn, allowed, call) CALL3(fn, allowed, FMU_ONLY_ME, call)

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    BEGIN3("fmi3EnterEventMode", FMU_CONT, FMU_ONLY_ME);
    c->d.mode = FMU_EVENT;
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    BEGIN3("fmi3UpdateDiscreteStates", FMU_EVENT, FMU_ONLY_ME);
    fmi3Boolean *flags[] = { discreteStatesNeedUpdate, terminateSimulation, nominalsOfContinuousStatesChanged,
                             valuesOfContinuousStatesChanged, nextEventTimeDefined };
    for (size_t i = 0; i < sizeof flags / sizeof flags[0]; i++)
        if (!flags[i]) return (fmi3Status)fmu_error(c, "fmi3UpdateDiscreteStates: NULL output argument");
    if (!nextEventTime) return (fmi3Status)fmu_error(c, "fmi3UpdateDiscreteStates: nextEventTime is NULL");
    for (size_t i = 0; i < sizeof flags / sizeof flags[0]; i++) *flags[i] = fmi3False;
    *nextEventTime = 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    BEGIN3("fmi3EnterContinuousTimeMode", FMU_EVENT, FMU_ONLY_ME);
    c->d.mode = FMU_CONT;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    const char *fn = "fmi3CompletedIntegratorStep";
    BEGIN3(fn, FMU_CONT, FMU_ONLY_ME);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!enterEventMode || !terminateSimulation) return (fmi3Status)fmu_error(c, "%s: NULL output argument", fn);
    *enterEventMode = *terminateSimulation = fmi3False;
    return (fmi3Status)fmu_me_completed_step(c, fn);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    ME3("fmi3SetTime", FMU_EVENT | FMU_CONT, fmu_me_set_time(c, "fmi3SetTime", time));
}
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    ME3("fmi3SetContinuousStates", FMU_CONT,
        fmu_me_set_states(c, "fmi3SetContinuousStates", continuousStates, nContinuousStates));
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    ME3("fmi3GetContinuousStateDerivatives", FMU_ME_READABLE,
        fmu_me_get_derivatives(c, "fmi3GetContinuousStateDerivatives", derivatives, nContinuousStates));
}
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    ME3("fmi3GetContinuousStates", FMU_ME_READABLE,
        fmu_me_get_states(c, "fmi3GetContinuousStates", continuousStates, nContinuousStates));
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    ME3("fmi3GetNominalsOfContinuousStates", FMU_INSTANTIATED | FMU_ME_READABLE,
        fmu_me_get_nominals(c, "fmi3GetNominalsOfContinuousStates", nominals, nContinuousStates));
}
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{
    (void)eventIndicators;
    ME3("fmi3GetEventIndicators", FMU_ME_READABLE,
        fmu_me_get_event_indicators(c, "fmi3GetEventIndicators", nEventIndicators));
}

/* the sizes of the arrays above (FMI 3.0 asks the instance, FMI 2.0 reads them from modelDescription.xml) */
static fmi3Status count(fmi3Instance instance, const char *fn, size_t *n, size_t value)
{
    BEGIN3(fn, ~FMU_FATAL, FMU_ANY);
    if (!n) return (fmi3Status)fmu_error(c, "%s: NULL output argument", fn);
    *n = value;
    return fmi3OK;
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    return count(instance, "fmi3GetNumberOfEventIndicators", nEventIndicators, 0);
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    return count(instance, "fmi3GetNumberOfContinuousStates", nContinuousStates, FMU_NX);
}
