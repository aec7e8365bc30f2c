/* FMI 3.0 front, Co-Simulation functions (no event mode, no intermediate update, no early return). */
#include "fmi3_front.h"

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime)
{
    BEGIN3("fmi3DoStep", FMU_STEP_DONE, FMU_ONLY_CS);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return (fmi3Status)fmu_error(c, "fmi3DoStep: NULL output argument");
    const FmuStatus st = fmu_cs_step(c, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = fmi3False;
    *lastSuccessfulTime = c->d.time;         /* a failed step is undone: the time it started from */
    return (fmi3Status)st;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    /* only reachable from event mode, which Co-Simulation instances never enter here */
    CALL3("fmi3EnterStepMode", 0, FMU_ONLY_CS, FMU_STATUS_ERROR);
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues)
{
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    CALL3("fmi3GetOutputDerivatives", FMU_STEP_DONE | FMU_TERMINATED | FMU_ERROR, FMU_ONLY_CS,
          fmu_not_provided(c, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder = 0"));
}
