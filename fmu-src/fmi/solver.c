/* Co-Simulation: fixed-step classical RK4 with inputs held over the step. */
#include <math.h>
#include <string.h>
#include "fmu.h"

void fmu_get_states(const FmuInstance *c, double *x)
{
    for (int i = 0; i < FMU_NX; i++) x[i] = c->d.v[fmu_states[i].state];
}

void fmu_set_states(FmuInstance *c, const double *x)
{
    for (int i = 0; i < FMU_NX; i++) c->d.v[fmu_states[i].state] = x[i];
    c->d.outputs_valid = false;
}

/* index of the first non-finite variable, or -1 */
static int first_nonfinite(const double *v)
{
    for (int i = 0; i < FMU_NVARS; i++)
        if (!isfinite(v[i])) return i;
    return -1;
}

/* outputs and derivatives from the current states, inputs and time, unchecked */
static void evaluate(FmuInstance *c)
{
    double x[FMU_NX + 1], dx[FMU_NX + 1];
    fmu_get_states(c, x);
    model_outputs(c, x);                     /* first: a sampled controller's held u is an output */
    model_derivatives(c, c->d.time, x, dx);
    for (int i = 0; i < FMU_NX; i++) c->d.v[fmu_states[i].derivative] = dx[i];
}

FmuStatus fmu_update(FmuInstance *c)
{
    if (c->d.outputs_valid) return FMU_STATUS_OK;
    if (c->d.mode == FMU_INIT && model_check(c) != FMU_STATUS_OK)      /* parameters not yet checked */
        return fmu_error(c, "cannot evaluate the model in initialization mode with these parameters");
    double saved[FMU_NVARS];
    memcpy(saved, c->d.v, sizeof saved);
    evaluate(c);
    int bad = first_nonfinite(c->d.v);
    if (bad >= 0) {
        const double value = c->d.v[bad];
        memcpy(c->d.v, saved, sizeof saved);
        return fmu_error_as(c, FMU_LOG_NON_FINITE, "%s evaluates to %g at t = %.17g (not finite); check "
                            "parameters, inputs and "
                         "states", fmu_variables[bad].name, value, c->d.time);
    }
    c->d.outputs_valid = true;
    return FMU_STATUS_OK;
}

static void rk4(FmuInstance *c, double t, double h, double *x)
{
    double k1[FMU_NX + 1], k2[FMU_NX + 1], k3[FMU_NX + 1], k4[FMU_NX + 1], xs[FMU_NX + 1];
    model_derivatives(c, t, x, k1);
    for (int i = 0; i < FMU_NX; i++) xs[i] = x[i] + 0.5 * h * k1[i];
    model_derivatives(c, t + 0.5 * h, xs, k2);
    for (int i = 0; i < FMU_NX; i++) xs[i] = x[i] + 0.5 * h * k2[i];
    model_derivatives(c, t + 0.5 * h, xs, k3);
    for (int i = 0; i < FMU_NX; i++) xs[i] = x[i] + h * k3[i];
    model_derivatives(c, t + h, xs, k4);
    for (int i = 0; i < FMU_NX; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

/* Worst-case work of one doStep: 1e7 RK4 sub-steps; larger steps are refused. Measured
 * (tests/fuzz/worst_step.py, one core of a loaded 2-core machine): plant 0.4 s (0.7 s with dead
 * time, noise and random disturbance), Pid 1.2 s, HgoSmcDsc 1.6 s, BacksteppingSmc 1.9 s. */
#define FMU_MAX_SUBSTEPS 1e7

FmuStatus fmu_do_step(FmuInstance *c, const char *fn, double tc, double H)
{
    const double hmax = c->d.v[VR_solver_step];
    if (!(H / hmax <= FMU_MAX_SUBSTEPS))      /* also false for NaN: refused */
        return fmu_error(c, "%s: communicationStepSize %g needs more than %g internal steps of "
                         "solver_step = %g s", fn, H, FMU_MAX_SUBSTEPS, hmax);
    if (fmu_update(c) != FMU_STATUS_OK) return FMU_STATUS_ERROR;   /* outputs at tc: what the importer read */
#ifdef MODEL_HAS_SAMPLE
    /* the outputs at tc stay as the importer read them: a sample that changes states must keep them */
    if (model_sample(c) != FMU_STATUS_OK) return FMU_STATUS_ERROR;
#endif

    /* full sub-steps of hmax, then a shorter last one. Step lengths come from H and hmax
     * alone (not from differences of time values), so the result does not depend on how the
     * importer rounds tc; sub-step times are tc + i*hmax (never accumulated), the last is tc + H.
     * n_full <= 1e7 by the check above, so the conversion to long is defined. */
    long n_full = (long)floor(H / hmax);
    double rest = H - (double)n_full * hmax;
    long n = n_full + (rest > 1e-9 * hmax || n_full == 0 ? 1 : 0);

    double backup[FMU_NVARS], x[FMU_NX + 1];
    const double t_backup = c->d.time;
    memcpy(backup, c->d.v, sizeof backup);
    fmu_get_states(c, x);
    FmuStatus st = FMU_STATUS_OK;
    for (long i = 0; i < n && st == FMU_STATUS_OK; i++) {
        const bool last = i == n - 1;
        rk4(c, tc + (double)i * hmax, last ? H - (double)(n - 1) * hmax : hmax, x);
        fmu_set_states(c, x);
        c->d.time = last ? tc + H : tc + (double)(i + 1) * hmax;
#ifdef MODEL_HAS_STEP_DONE
        st = model_step_done(c);
#endif
    }
    int bad = -1;
    if (st == FMU_STATUS_OK) {
        evaluate(c);
        bad = first_nonfinite(c->d.v);
    }
    if (st != FMU_STATUS_OK || bad >= 0) {           /* keep the last good values: v stays finite */
        const double t_bad = c->d.time;
        memcpy(c->d.v, backup, sizeof backup);
        c->d.time = t_backup;
        c->d.outputs_valid = true;             /* backup was evaluated at t_backup */
        if (bad < 0)
            return fmu_error(c, "%s: the model failed at t = %.17g; the instance keeps the values of "
                             "t = %.17g", fn, t_bad, t_backup);
        return fmu_error_as(c, FMU_LOG_NON_FINITE, "%s: %s became non-finite at t = %.17g; the instance "
                            "keeps the values of t = %.17g", fn, fmu_variables[bad].name, t_bad, t_backup);
    }
    c->d.outputs_valid = true;
    return FMU_STATUS_OK;
}
