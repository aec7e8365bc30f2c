/* Online dead-time estimate of the predictor (delay_estimator.c): its memory, kept in the predictor's
 * extra state and saved in FMU states. Every field is a finite double, so a state is validated by
 * checking ranges only. */
#ifndef DELAY_ESTIMATOR_H
#define DELAY_ESTIMATOR_H

#include "controller.h"

enum { EST_IDLE = 0, EST_WAITING = 1, EST_SETTLING = 2, EST_LEARNING = 3 };
/* gain_estimation refines the delay jointly: candidate delays L_hat + (i - EST_HALF) EST_DL, i < EST_CANDIDATES */
enum { EST_HALF = 10, EST_CANDIDATES = 2 * EST_HALF + 1 };
#define EST_DL 0.01

typedef struct {
    double phase;         /* EST_*: at rest / a model move is in transit / waiting for rest again */
    double L_hat;         /* the dead time the predictor uses */
    double sampled;       /* 1 once a sample was taken (then t_last, lp_y, lp_m are defined) */
    double t_last;        /* time of the last sample */
    double lp_y, lp_m;    /* low-pass of the measured flow and of the model flow xm1 (high-pass = x - lp) */
    double r_prev, m_prev;/* high-passed measured and model flow at the last sample */
    double t_model;       /* when the high-passed model flow crossed the level (interpolated) */
    double sign;          /* direction of that move, +-1 */
    double pending;       /* 1: the measurement crossed the level at t_pending, confirmation due */
    double t_pending;
    double t_quiet;       /* start of the current quiet interval of the model (EST_SETTLING) */
    double corr[3];       /* the correction xhat - xm(t - L_hat) when the model moved */
    double V_hat;         /* delay_model 1: the estimated pipe volume */
    double W_model;       /* delay_model 1: the model's pumped volume when the model moved */
    double k_hat;         /* gain_estimation: the input gain factor the model uses (g k_hat) */
    double t_detect;      /* when the response was confirmed (EST_LEARNING runs gain_window from there) */
    double m_rest, d_rest;/* the model flow (its low-pass) and xhat4 when the move was timed */
    double s_yy;          /* least-squares sums of the measured against the delayed model deviation, */
    double s_ym[EST_CANDIDATES], s_mm[EST_CANDIDATES];   /* per candidate delay */
    double fits;          /* gain fits made on this move (gain_refit: one more over the next window; refit_sums: refit_count more) */
    double k_start;       /* k_hat when the move was timed (the units of d_rest) */
    double grid_shift;    /* refit_sums: the candidate delays are L_hat + grid_shift + (i - EST_HALF) EST_DL, so
                           * that after the first fit moved L_hat the sums go on over the same delays (else 0) */
    double n_fit;         /* samples in the sums since the response arrived */
} DelayEstimator;

/* what the estimator needs of the predictor: delay_model 1 (plug flow): the model's pumped volume now, its
 * flow now, and the delay L(t) a pipe of a given volume gives (clamped to [L_min, L_max]); the model
 * history xm_{i+1}(t); gain_estimation: scale the model's deviation from rest (state and history) by rho */
typedef struct {
    bool volume;
    double w_now, q_now;
    double (*delay_for)(const FmuInstance *c, double volume);
    double (*history)(const FmuInstance *c, int i, double t);
    void (*rescale)(FmuInstance *c, double rho, double m_rest);
} Transport;

#define ESTIMATOR_FIELDS (sizeof(DelayEstimator) / sizeof(double))

bool estimator_on(const FmuInstance *c);
/* gain_estimation or delay_refine: a least-squares window (EST_LEARNING) follows the timed response */
bool estimator_learns(const FmuInstance *c);
fmi2Status estimator_check(FmuInstance *c);
/* at rest, no sample taken, the estimate at L0 */
void estimator_reset(DelayEstimator *e, double L0);
/* the observer and the correction are held while a move is in transit (nothing to learn yet) */
bool estimator_holds(const DelayEstimator *e);
/* gain_estimation: the governor's horizon until the move's gain is measured: traj_lookahead before the response
 * (it could arrive now), what is left of the window while it is measured (the first, or with gain_refit the
 * second), negative once it is */
double estimator_gain_due(const FmuInstance *c, const DelayEstimator *e, double t);
/* traj_robust: the highest gain, relative to the model's, the governor must still serve: gain_max until the
 * first fit, then gain_max_fit, but never more than gain_max allowed before the fit (the interval only shrinks:
 * a first fit below the plant's gain must not ask for a gain the path was never kept safe for) */
double estimator_gain_top(const FmuInstance *c, const DelayEstimator *e);
/* the sample at a communication point (MODEL_HAS_SAMPLE) */
void estimator_sample(FmuInstance *c, DelayEstimator *e, const Transport *tr);
/* a deserialized estimator is acceptable (ranges, phase, nothing after the state's time) */
bool estimator_valid(const DelayEstimator *e, double t_state);

#endif
