/* Building blocks shared by the controller FMUs: the high-gain observer,
 * the reference (inputs or prefilter), the switching function and limits.
 * Each function reads its parameters from the instance (variables declared
 * by the macros of controller_vars.h). */
#ifndef CONTROLLER_H
#define CONTROLLER_H

#include "fmu.h"

#define V(id) (c->d.v[VR_##id])

/* reference and its first three derivatives */
typedef struct { double r, r1, r2, r3; } Reference;

static inline double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* ---- high-gain observer (hgo.c) ---- */
/* observer-error polynomial s^3 + a1 s^2 + a2 s + a3 Hurwitz? (Routh) */
int hgo_hurwitz(double alpha1, double alpha2, double alpha3);
fmi2Status hgo_check(FmuInstance *c);
/* eq. 18: dxhat from the estimate xhat, the held measurement y and the applied u */
void hgo_derivatives(const FmuInstance *c, const double *xhat, double u, double *dxhat);
/* the u the observer is fed: in Co-Simulation the u applied over the step (the held
 * output, as a sampled controller knows it), in Model Exchange the current law u_now */
double hgo_input(const FmuInstance *c, double u_now);
/* estimates the control law uses: xhat, saturated if sat_xhat (Khalil & Praly) */
void hgo_estimates(const FmuInstance *c, const double *xhat, double *xs);
/* nominal f(x) of eq. 16 */
double hgo_f(const FmuInstance *c, const double *x);

/* ---- reference (reference.c) ---- */
Reference reference_get(const FmuInstance *c, const double *x);
void reference_derivatives(const FmuInstance *c, const double *x, double *dx);
void reference_initialize(FmuInstance *c);

/* ---- control output ---- */
double control_limit(const FmuInstance *c, double u);
fmi2Status control_check(FmuInstance *c);

#endif
