/* Switching term of the sliding-mode step (eq. 35) and its boundary-layer variant. */
#ifndef SMC_H
#define SMC_H

#include "controller.h"

/* sign(s) as in the paper, or sat(s / phi), which removes the chattering */
static inline double smc_switching(const FmuInstance *c, double s)
{
    if (fmu_to_int(V(switching)) == 1) return clamp(s / V(phi), -1.0, 1.0);
    return (double)((s > 0.0) - (s < 0.0));
}

#endif
