/* FMI 2.0 front, Co-Simulation functions. */
#include "fmi2Functions.h"
#include "api.h"

#define BEGIN(fn, allowed) FMU_BEGIN(fmi2Status, comp, fn, allowed, FMU_ONLY_CS)

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    BEGIN("fmi2SetRealInputDerivatives", FMU_INIT | FMU_STEP_DONE);
    (void)vr; (void)nvr; (void)order; (void)value;
    return (fmi2Status)fmu_error(c, "fmi2SetRealInputDerivatives: inputs are held over a step "
                                 "(canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    BEGIN("fmi2GetRealOutputDerivatives", FMU_STEP_DONE | FMU_TERMINATED | FMU_ERROR);
    (void)vr; (void)nvr; (void)order; (void)value;
    return (fmi2Status)fmu_not_provided(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder=0");
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    BEGIN("fmi2DoStep", FMU_STEP_DONE);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)fmu_cs_step(c, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component comp)
{
    BEGIN("fmi2CancelStep", 0);   /* fmi2DoStep never returns fmi2Pending */
    return fmi2Error;
}

/* ---- status of the last step (no asynchronous steps: only lastSuccessfulTime and terminated) ---------- */

#define STATUS_MODES (FMU_STEP_DONE | FMU_TERMINATED | FMU_ERROR)

static fmi2Status not_available(FmuInstance *c, const char *fn, fmi2StatusKind s)
{
    fmu_log(c, FMU_STATUS_DISCARD, FMU_LOG_DISCARD, "%s: status kind %d not available", fn, (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value)
{
    BEGIN("fmi2GetStatus", STATUS_MODES);
    (void)s; (void)value;
    fmu_log(c, FMU_STATUS_DISCARD, FMU_LOG_DISCARD, "fmi2GetStatus: no asynchronous step is pending");
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value)
{
    BEGIN("fmi2GetRealStatus", STATUS_MODES);
    if (!value) return (fmi2Status)fmu_error(c, "fmi2GetRealStatus: value is NULL");
    if (s != fmi2LastSuccessfulTime) return not_available(c, "fmi2GetRealStatus", s);
    *value = c->d.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value)
{
    BEGIN("fmi2GetIntegerStatus", STATUS_MODES);
    (void)value;
    return not_available(c, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value)
{
    BEGIN("fmi2GetBooleanStatus", STATUS_MODES);
    if (!value) return (fmi2Status)fmu_error(c, "fmi2GetBooleanStatus: value is NULL");
    if (s != fmi2Terminated) return not_available(c, "fmi2GetBooleanStatus", s);
    *value = fmi2False;                              /* the model never requests termination */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value)
{
    BEGIN("fmi2GetStringStatus", STATUS_MODES);
    (void)value;
    return not_available(c, "fmi2GetStringStatus", s);
}
