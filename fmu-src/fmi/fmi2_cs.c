/* FMI 2.0 Co-Simulation functions. */
#include <math.h>
#include "api.h"

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    FMU_BEGIN("fmi2SetRealInputDerivatives", FMU_INIT | FMU_STEP_DONE, FMU_ONLY_CS);
    (void)vr; (void)nvr; (void)order; (void)value;
    return fmu_error(c, "fmi2SetRealInputDerivatives: inputs are held over a step (canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    FMU_BEGIN("fmi2GetRealOutputDerivatives", FMU_STEP_DONE | FMU_TERMINATED | FMU_ERROR, FMU_ONLY_CS);
    (void)vr; (void)nvr; (void)order; (void)value;
    return fmu_error(c, "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder=0)");
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    FMU_BEGIN("fmi2DoStep", FMU_STEP_DONE, FMU_ONLY_CS);
    (void)noSetFMUStatePriorToCurrentPoint;
    const double tc = currentCommunicationPoint, h = communicationStepSize;
    if (!isfinite(h) || h <= 0.0)
        return fmu_error(c, "fmi2DoStep: communicationStepSize = %g must be finite and > 0", h);
    if (isfinite(tc) && !isfinite(tc + h))
        return fmu_error(c, "fmi2DoStep: currentCommunicationPoint + communicationStepSize = %g + %g overflows",
                         tc, h);
    if (!isfinite(tc) || fabs(tc - c->d.time) > 1e-9 * fmax(1.0, fabs(c->d.time)))
        return fmu_error(c, "fmi2DoStep: currentCommunicationPoint = %.17g does not match the FMU time %.17g",
                         tc, c->d.time);
    if (c->d.stop_defined && tc + h > c->d.stop_time + 1e-9 * fmax(1.0, fabs(c->d.stop_time)))
        return fmu_error(c, "fmi2DoStep: step to %.17g goes beyond stopTime = %.17g", tc + h, c->d.stop_time);
    return fmu_do_step(c, tc, h);
}

fmi2Status fmi2CancelStep(fmi2Component comp)
{
    FMU_BEGIN("fmi2CancelStep", 0, FMU_ONLY_CS);   /* fmi2DoStep never returns fmi2Pending */
    return fmi2Error;
}

#define FMU_STATUS_MODES (FMU_STEP_DONE | FMU_TERMINATED | FMU_ERROR)

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value)
{
    FMU_BEGIN("fmi2GetStatus", FMU_STATUS_MODES, FMU_ONLY_CS);
    (void)s; (void)value;
    fmu_log(c, fmi2Discard, FMU_LOG_DISCARD, "fmi2GetStatus: no asynchronous step is pending");
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value)
{
    FMU_BEGIN("fmi2GetRealStatus", FMU_STATUS_MODES, FMU_ONLY_CS);
    if (!value) return fmu_error(c, "fmi2GetRealStatus: value is NULL");
    if (s != fmi2LastSuccessfulTime) {
        fmu_log(c, fmi2Discard, FMU_LOG_DISCARD, "fmi2GetRealStatus: status kind %d not available", (int)s);
        return fmi2Discard;
    }
    *value = c->d.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value)
{
    FMU_BEGIN("fmi2GetIntegerStatus", FMU_STATUS_MODES, FMU_ONLY_CS);
    (void)value;
    fmu_log(c, fmi2Discard, FMU_LOG_DISCARD, "fmi2GetIntegerStatus: status kind %d not available", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value)
{
    FMU_BEGIN("fmi2GetBooleanStatus", FMU_STATUS_MODES, FMU_ONLY_CS);
    if (!value) return fmu_error(c, "fmi2GetBooleanStatus: value is NULL");
    if (s != fmi2Terminated) {
        fmu_log(c, fmi2Discard, FMU_LOG_DISCARD, "fmi2GetBooleanStatus: status kind %d not available", (int)s);
        return fmi2Discard;
    }
    *value = fmi2False;                              /* the model never requests termination */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value)
{
    FMU_BEGIN("fmi2GetStringStatus", FMU_STATUS_MODES, FMU_ONLY_CS);
    (void)value;
    fmu_log(c, fmi2Discard, FMU_LOG_DISCARD, "fmi2GetStringStatus: status kind %d not available", (int)s);
    return fmi2Discard;
}
