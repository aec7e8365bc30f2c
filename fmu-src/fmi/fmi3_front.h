/* Internal to the FMI 3.0 front (fmi3_*.c): its entry macros over the core's (api.h). */
#ifndef FMU_FMI3_FRONT_H
#define FMU_FMI3_FRONT_H

#include "fmi3Functions.h"
#include "api.h"

/* c = the checked instance, else return the refusal; `instance` is every fmi3 function's argument */
#define BEGIN3(fn, allowed, iface) FMU_BEGIN(fmi3Status, instance, fn, allowed, iface)

/* a function whose whole body is one core call with the checked instance c */
#define CALL3(fn, allowed, iface, call) \
    do { BEGIN3(fn, allowed, iface); return (fmi3Status)(call); } while (0)

/* FMI 3.0 arrays: every variable of these models is a scalar, so nValues must equal nValueReferences */
static inline FmuStatus fmi3_scalars(FmuInstance *c, const char *fn, size_t nvr, size_t nvalues)
{
    if (nvalues != nvr)
        return fmu_error(c, "%s: nValues = %zu, but the %zu variables are scalars (nValues = %zu)", fn, nvalues,
                         nvr, nvr);
    return FMU_STATUS_OK;
}

#endif
