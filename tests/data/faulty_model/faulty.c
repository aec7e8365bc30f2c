/* The lag of config.h and its deliberate faults (tests of crash and hang isolation). */
#include <stdlib.h>
#include "fmu.h"

#define V(id) (c->d.v[VR_##id])

fmi2Status model_check(FmuInstance *c)
{
    return V(T) > 0.0 ? fmi2OK : fmu_error(c, "T = %g: the time constant must be > 0", V(T));
}

void model_initialize(FmuInstance *c) { (void)c; }

static void fail(int how)
{
    volatile int *nowhere = NULL;
    volatile int spin = 1;
    if (how == 1) *nowhere = 1;
    if (how == 2) abort();
    if (how == 3)
        while (spin) {}
}

void model_derivatives(FmuInstance *c, double t, const double *x, double *dx)
{
    if (V(K) > 1000.0 && t >= V(fault_time) && c->d.mode != FMU_INIT) fail(fmu_to_int(V(fault)));
    dx[XI_x] = (V(K) * V(u) - x[XI_x]) / V(T);
}

void model_outputs(FmuInstance *c, const double *x) { V(y) = x[XI_x]; }
