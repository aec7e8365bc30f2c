/* A throw-away model for tests/test_add_model.py: the first-order lag T x' = K u - x. */
#include "fmu.h"

#define V(id) (c->d.v[VR_##id])

fmi2Status model_check(FmuInstance *c)
{
    return V(K) == 0.0 ? fmu_error(c, "K = 0: the gain must not be zero") : fmi2OK;
}

void model_initialize(FmuInstance *c) { (void)c; }

void model_derivatives(FmuInstance *c, double t, const double *x, double *dx)
{
    (void)t;
    dx[XI_x] = (V(K) * V(u) - x[XI_x]) / V(T);
}

void model_outputs(FmuInstance *c, const double *x) { V(y) = 2.0 * x[XI_x]; }
