/* High-gain observer of paper section 3.1 (eq. 18, gains eq. 21). The signs
 * are those of eq. 18: eq. 22 prints minus signs on the h2, h3 terms, which
 * makes the error dynamics unstable (NOTES.md).
 *
 * Extended-state option (eso): the model of eq. 16 is written y''' = f(y) + g (u + d)
 * with the lumped input disturbance d = sigma / g (D / g of eq. 16 plus every model
 * error), and d is a fourth observer state driven like the others:
 *   xhat1' = xhat2 + h1 e,  xhat2' = xhat3 + h2 e,  xhat3' = f(xhat) + g (u + xhat4) + h3 e,
 *   g xhat4' = h4 e.
 * For constant d and the nominal f the error (x, d) - xhat obeys e' = M e,
 *   M = [[-h1,1,0,0],[-h2,0,1,0],[-h3-a0,-a1,-a2,g],[-h4/g,0,0,0]],
 * det(sI - M) = s^4 + (a2 + h1) s^3 + (a1 + a2 h1 + h2) s^2 + (a0 + a1 h1 + a2 h2 + h3) s + h4.
 * The gains are chosen so that this is exactly s^4 + k1 s^3 + k2 s^2 + k3 s + k4, k_i = alpha_i / eps^i
 * (eq. 21's scaling): alpha = (4, 6, 4, 1) puts all four error poles at -1/eps. (Eq. 21's plain
 * h_i = k_i would leave a slow error mode near the plant's pole -0.285 for a moderate eps.) */
#include <math.h>
#include "controller.h"

/* the four observer states are consecutive in the state vector */
typedef char hgo_states_are_consecutive[(XI_xhat2 == XI_xhat1 + 1 && XI_xhat3 == XI_xhat1 + 2 &&
                                         XI_xhat4 == XI_xhat1 + 3) ? 1 : -1];

int hgo_hurwitz(double alpha1, double alpha2, double alpha3)
{
    return alpha1 > 0.0 && alpha3 > 0.0 && alpha1 * alpha2 > alpha3;
}

int hgo_hurwitz4(double a1, double a2, double a3, double a4)
{
    /* Routh array of s^4 + a1 s^3 + a2 s^2 + a3 s + a4: first column a1, (a1 a2 - a3) / a1,
     * a3 - a1^2 a4 / (a1 a2 - a3), a4 all positive */
    return a1 > 0.0 && a4 > 0.0 && a1 * a2 - a3 > 0.0 && a3 * (a1 * a2 - a3) - a1 * a1 * a4 > 0.0;
}

fmi2Status hgo_check(FmuInstance *c)
{
    fmi2Status st = fmi2OK;
    if (V(eso) != 0.0) {
        if (!hgo_hurwitz4(V(alpha1), V(alpha2), V(alpha3), V(alpha4)))
            st = fmu_error(c, "eso: alpha1..4 = %g, %g, %g, %g: s^4 + alpha1 s^3 + alpha2 s^2 + alpha3 s + alpha4 "
                           "is not Hurwitz (Routh; (eps s + 1)^4 is alpha = 4, 6, 4, 1)",
                           V(alpha1), V(alpha2), V(alpha3), V(alpha4));
    } else if (!hgo_hurwitz(V(alpha1), V(alpha2), V(alpha3))) {
        st = fmu_error(c, "alpha1 = %g, alpha2 = %g, alpha3 = %g: s^3 + alpha1 s^2 + alpha2 s + alpha3 is not "
                       "Hurwitz (need alpha1 > 0, alpha3 > 0, alpha1 alpha2 > alpha3)",
                       V(alpha1), V(alpha2), V(alpha3));
    }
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
    const double k1 = V(alpha1) / eps, k2 = V(alpha2) / (eps * eps), k3 = V(alpha3) / (eps * eps * eps);
    if (V(eso) == 0.0) {                                   /* eq. 18 with eq. 21's gains */
        dxhat[0] = xhat[1] + k1 * e;
        dxhat[1] = xhat[2] + k2 * e;
        dxhat[2] = hgo_f(c, xhat) + model_gain(c) * u + k3 * e;     /* F^(xhat, u) = f(xhat) + g u */
        dxhat[3] = 0.0;
        return;
    }
    const double h1 = k1 - V(a2), h2 = k2 - V(a1) - V(a2) * h1, h3 = k3 - V(a0) - V(a1) * h1 - V(a2) * h2;
    const double h4 = V(alpha4) / (eps * eps * eps * eps);
    dxhat[0] = xhat[1] + h1 * e;
    dxhat[1] = xhat[2] + h2 * e;
    dxhat[2] = hgo_f(c, xhat) + model_gain(c) * (u + xhat[3]) + h3 * e;
    dxhat[3] = h4 * e / model_gain(c);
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
    xs[3] = V(eso) != 0.0 ? xhat[3] : 0.0;
}
