/* FMI 2.0 Model Exchange functions. The models have no event indicators and
 * no discrete states: event mode only passes through. */
#include <math.h>
#include "api.h"

#define FMU_ME_READABLE (FMU_INIT | FMU_EVENT | FMU_CONT | FMU_TERMINATED | FMU_ERROR)

fmi2Status fmi2EnterEventMode(fmi2Component comp)
{
    FMU_BEGIN("fmi2EnterEventMode", FMU_EVENT | FMU_CONT, FMU_ONLY_ME);
    c->d.mode = FMU_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info)
{
    FMU_BEGIN("fmi2NewDiscreteStates", FMU_EVENT, FMU_ONLY_ME);
    if (!info) return fmu_error(c, "fmi2NewDiscreteStates: fmi2EventInfo is NULL");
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
    FMU_BEGIN("fmi2EnterContinuousTimeMode", FMU_EVENT, FMU_ONLY_ME);
    c->d.mode = FMU_CONT;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    FMU_BEGIN("fmi2CompletedIntegratorStep", FMU_CONT, FMU_ONLY_ME);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!enterEventMode || !terminateSimulation)
        return fmu_error(c, "fmi2CompletedIntegratorStep: NULL argument");
#ifdef MODEL_HAS_STEP_DONE
    if (model_step_done(c) != fmi2OK) return fmi2Error;
#endif
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time)
{
    FMU_BEGIN("fmi2SetTime", FMU_EVENT | FMU_CONT, FMU_ONLY_ME);
    if (!isfinite(time)) return fmu_error(c, "fmi2SetTime: time = %g is not finite", time);
    c->d.time = time;
    c->d.outputs_valid = false;
    return fmi2OK;
}

static fmi2Status check_nx(FmuInstance *c, const char *fn, const void *array, size_t nx)
{
    if (nx != FMU_NX) return fmu_error(c, "%s: nx = %zu, the model has %d continuous states", fn, nx, FMU_NX);
    if (nx > 0 && !array) return fmu_error(c, "%s: array is NULL", fn);
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx)
{
    FMU_BEGIN("fmi2SetContinuousStates", FMU_CONT, FMU_ONLY_ME);
    if (check_nx(c, "fmi2SetContinuousStates", x, nx) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nx; i++)
        if (!isfinite(x[i]))
            return fmu_error(c, "fmi2SetContinuousStates: %s = %g is not finite",
                             fmu_variables[fmu_states[i].state].name, x[i]);
    fmu_set_states(c, x);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real eventIndicators[], size_t ni)
{
    FMU_BEGIN("fmi2GetEventIndicators", FMU_ME_READABLE, FMU_ONLY_ME);
    (void)eventIndicators;
    if (ni != 0) return fmu_error(c, "fmi2GetEventIndicators: ni = %zu, the model has no event indicators", ni);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx)
{
    FMU_BEGIN("fmi2GetContinuousStates", FMU_ME_READABLE, FMU_ONLY_ME);
    if (check_nx(c, "fmi2GetContinuousStates", x, nx) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nx; i++)
        if (!isfinite(c->d.v[fmu_states[i].state]))
            return fmu_error(c, "fmi2GetContinuousStates: %s = %g is not finite",
                             fmu_variables[fmu_states[i].state].name, c->d.v[fmu_states[i].state]);
    fmu_get_states(c, x);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real dx[], size_t nx)
{
    FMU_BEGIN("fmi2GetDerivatives", FMU_ME_READABLE, FMU_ONLY_ME);
    if (check_nx(c, "fmi2GetDerivatives", dx, nx) != fmi2OK) return fmi2Error;
    if (c->d.mode != FMU_ERROR && c->d.mode != FMU_TERMINATED && fmu_update(c) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nx; i++) {
        const double x = c->d.v[fmu_states[i].derivative];
        if (!isfinite(x))
            return fmu_error(c, "fmi2GetDerivatives: %s = %g is not finite",
                             fmu_variables[fmu_states[i].derivative].name, x);
        dx[i] = x;
    }
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real x_nominal[], size_t nx)
{
    FMU_BEGIN("fmi2GetNominalsOfContinuousStates",
              FMU_INSTANTIATED | FMU_EVENT | FMU_CONT | FMU_TERMINATED | FMU_ERROR, FMU_ONLY_ME);
    if (check_nx(c, "fmi2GetNominalsOfContinuousStates", x_nominal, nx) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nx; i++) x_nominal[i] = 1.0;
    return fmi2OK;
}
