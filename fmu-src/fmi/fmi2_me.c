/* FMI 2.0 front, Model Exchange functions. The models have no event indicators and no discrete
 * states: event mode only passes through. */
#include "fmi2Functions.h"
#include "api.h"

#define BEGIN(fn, allowed) FMU_BEGIN(fmi2Status, comp, fn, allowed, FMU_ONLY_ME)

fmi2Status fmi2EnterEventMode(fmi2Component comp)
{
    BEGIN("fmi2EnterEventMode", FMU_EVENT | FMU_CONT);
    c->d.mode = FMU_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info)
{
    BEGIN("fmi2NewDiscreteStates", FMU_EVENT);
    if (!info) return (fmi2Status)fmu_error(c, "fmi2NewDiscreteStates: fmi2EventInfo is NULL");
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp)
{
    BEGIN("fmi2EnterContinuousTimeMode", FMU_EVENT);
    c->d.mode = FMU_CONT;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    BEGIN("fmi2CompletedIntegratorStep", FMU_CONT);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!enterEventMode || !terminateSimulation)
        return (fmi2Status)fmu_error(c, "fmi2CompletedIntegratorStep: NULL argument");
    if (fmu_me_completed_step(c, "fmi2CompletedIntegratorStep") != FMU_STATUS_OK) return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time)
{
    BEGIN("fmi2SetTime", FMU_EVENT | FMU_CONT);
    return (fmi2Status)fmu_me_set_time(c, "fmi2SetTime", time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx)
{
    BEGIN("fmi2SetContinuousStates", FMU_CONT);
    return (fmi2Status)fmu_me_set_states(c, "fmi2SetContinuousStates", x, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real eventIndicators[], size_t ni)
{
    BEGIN("fmi2GetEventIndicators", FMU_ME_READABLE);
    (void)eventIndicators;
    return (fmi2Status)fmu_me_get_event_indicators(c, "fmi2GetEventIndicators", ni);
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx)
{
    BEGIN("fmi2GetContinuousStates", FMU_ME_READABLE);
    return (fmi2Status)fmu_me_get_states(c, "fmi2GetContinuousStates", x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real dx[], size_t nx)
{
    BEGIN("fmi2GetDerivatives", FMU_ME_READABLE);
    return (fmi2Status)fmu_me_get_derivatives(c, "fmi2GetDerivatives", dx, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real x_nominal[], size_t nx)
{
    BEGIN("fmi2GetNominalsOfContinuousStates", FMU_INSTANTIATED | FMU_EVENT | FMU_CONT | FMU_TERMINATED | FMU_ERROR);
    return (fmi2Status)fmu_me_get_nominals(c, "fmi2GetNominalsOfContinuousStates", x_nominal, nx);
}
