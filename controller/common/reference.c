/* Reference handling and control output shaping shared by the controllers. */
#include <math.h>
#include "controller.h"

Reference reference_get(const FmuInstance *c, const double *x)
{
    Reference r;
    if (V(prefilter) != 0.0) {              /* w^3 / (s + w)^3, states ref1..ref3 = r, r', r'' */
        const double w = V(prefilter_bw);
        r.r = x[XI_ref1];
        r.r1 = x[XI_ref2];
        r.r2 = x[XI_ref3];
        r.r3 = w * w * w * (V(yd) - r.r) - 3.0 * w * w * r.r1 - 3.0 * w * r.r2;
    } else {
        r.r = V(yd);
#ifdef HAS_REFERENCE_DERIVATIVES
        r.r1 = V(yd_dot);
        r.r2 = V(yd_ddot);
        r.r3 = V(yd_dddot);
#else
        r.r1 = r.r2 = r.r3 = 0.0;
#endif
    }
    return r;
}

void reference_derivatives(const FmuInstance *c, const double *x, double *dx)
{
    if (V(prefilter) != 0.0) {
        Reference r = reference_get(c, x);
        dx[XI_ref1] = r.r1;
        dx[XI_ref2] = r.r2;
        dx[XI_ref3] = r.r3;
    } else {
        dx[XI_ref1] = dx[XI_ref2] = dx[XI_ref3] = 0.0;
    }
}

/* the prefilter starts at rest at the first measured flow, so the reference
 * moves smoothly from where the plant is to the setpoint */
void reference_initialize(FmuInstance *c)
{
    if (V(prefilter) != 0.0) {
        V(ref1) = V(y);
        V(ref2) = 0.0;
        V(ref3) = 0.0;
    }
}

double control_limit(const FmuInstance *c, double u)
{
    return V(limit_u) != 0.0 ? clamp(u, V(u_min), V(u_max)) : u;
}

fmi2Status control_check(FmuInstance *c)
{
    if (V(limit_u) != 0.0 && !(V(u_min) < V(u_max)))
        return fmu_error(c, "u_min = %g must be below u_max = %g", V(u_min), V(u_max));
    return fmi2OK;
}
