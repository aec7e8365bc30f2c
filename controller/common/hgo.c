/* High-gain observer of paper section 3.1 (eq. 18, gains eq. 21). The signs
 * are those of eq. 18: eq. 22 prints minus signs on the h2, h3 terms, which
 * makes the error dynamics unstable (NOTES.md). */
#include <math.h>
#include "controller.h"

int hgo_hurwitz(double alpha1, double alpha2, double alpha3)
{
    return alpha1 > 0.0 && alpha3 > 0.0 && alpha1 * alpha2 > alpha3;
}

fmi2Status hgo_check(FmuInstance *c)
{
    fmi2Status st = fmi2OK;
    if (!hgo_hurwitz(V(alpha1), V(alpha2), V(alpha3)))
        st = fmu_error(c, "alpha1 = %g, alpha2 = %g, alpha3 = %g: s^3 + alpha1 s^2 + alpha2 s + alpha3 is not "
                       "Hurwitz (need alpha1 > 0, alpha3 > 0, alpha1 alpha2 > alpha3)",
                       V(alpha1), V(alpha2), V(alpha3));
    if (V(g) == 0.0) st = fmu_error(c, "g = 0: the nominal input gain must not be zero");
    return st;
}

double hgo_f(const FmuInstance *c, const double *x)
{
    return -V(a0) * x[0] - V(a1) * x[1] - V(a2) * x[2];
}

void hgo_derivatives(const FmuInstance *c, const double *xhat, double u, double *dxhat)
{
    const double e = V(y) - xhat[0], eps = V(eps);
    const double h1 = V(alpha1) / eps, h2 = V(alpha2) / (eps * eps), h3 = V(alpha3) / (eps * eps * eps);
    dxhat[0] = xhat[1] + h1 * e;
    dxhat[1] = xhat[2] + h2 * e;
    dxhat[2] = hgo_f(c, xhat) + V(g) * u + h3 * e;     /* F^(xhat, u) = f(xhat) + g u */
}

double hgo_input(const FmuInstance *c, double u_now)
{
    return c->type == fmi2CoSimulation ? V(u) : u_now;
}

void hgo_estimates(const FmuInstance *c, const double *xhat, double *xs)
{
    if (V(sat_xhat) != 0.0) {
        xs[0] = clamp(xhat[0], -V(xhat_max1), V(xhat_max1));
        xs[1] = clamp(xhat[1], -V(xhat_max2), V(xhat_max2));
        xs[2] = clamp(xhat[2], -V(xhat_max3), V(xhat_max3));
    } else {
        xs[0] = xhat[0]; xs[1] = xhat[1]; xs[2] = xhat[2];
    }
}
