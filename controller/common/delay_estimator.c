/* Online dead-time estimate for the Smith-type predictor (predictor.c): first-response timing against
 * the predictor's own delay-free model.
 *
 * The predictor runs a delay-free nominal model xm (eq. 15) on the applied input, so the model flow xm1
 * moves when u moves, and the measured flow y = x1(t - L) moves L later (eq. 14). Both flows pass the
 * same first-order high-pass (time constant delay_hp, which removes the operating point and a gain error's
 * offset), and the time each one first crosses the level delay_threshold in the model's direction is
 * interpolated between samples. A pure delay commutes with the filter, so the two crossings are exactly L
 * apart for a model that matches the plant; a gain error k shifts the crossing of the cubic onset
 * (y ~ k g u tau^3 / 6) by (k^(-1/3) - 1) of the model's crossing lag only (about 0.02 s for k = 0.85).
 * This is first-response (transport-lag) identification, as in the event-based delay estimators for
 * Smith predictors (Normey-Rico & Camacho 2007, ch. 7; Bjorklund & Ljung 2003, "A review of time-delay
 * estimation techniques", threshold/area methods), made insensitive to the slope of the onset by timing
 * the model's response with the same rule.
 *
 * Sequence: at rest (EST_IDLE) the model's crossing arms the estimator (EST_WAITING): the observer and the
 * correction are held, since the measurement can tell nothing about the move until it arrives. A
 * measured crossing in [t_model + L_min, t_model + L_max] that the next sample confirms (against a single
 * noise sample over the level) gives L_hat = t_y - t_model, clamped to [L_min, L_max]; the observer is then
 * placed on the model's delayed state plus the held correction, xhat = xm(t - L_hat) + corr, so the law's
 * prediction xm(t) + xhat - xm(t - L_hat) is continuous. Without a response by t_model + L_max the old
 * estimate is kept. The next move is timed once the model has been quiet (|hp xm1| < level / 2) for
 * delay_rest: the estimate is held while the loop is at rest and between moves.
 *
 * delay_model = 1 (plug flow): what is fixed is the pipe's volume, not L. The glue at the meter when the
 * measured flow crosses left the pump when the model flow crossed, so V_hat is the model's pumped volume
 * between the two crossings, and the predictor's L(t) follows its model flow through that volume.
 * gain_estimation (EST_LEARNING, gain_window after the response): the high-passed measured flow is fitted to
 * rho times the high-passed model flow delayed by each of EST_CANDIDATES delays around L_hat (a gain error
 * also moves the level crossing, so the two are fitted together); the best pair sets L_hat and k_hat, and the
 * model's response so far is rescaled to the measured gain (predictor.c). delay_refine fits the delay alone
 * (rho = 1) the same way: the residual of a timed delay off by dL is about dL times the flow's slope, which at
 * a fast path's response is large enough to drive the loop through the observer and the correction; the fit
 * uses the whole window instead of one level crossing against the noise. This is the least-squares form of
 * the adaptive Smith predictors (Normey-Rico & Camacho 2007, sec. 7.4). */
#include <math.h>
#include "delay_estimator.h"

typedef char estimator_is_doubles[sizeof(DelayEstimator) == ESTIMATOR_FIELDS * sizeof(double) ? 1 : -1];
static const int XHAT_VR[3] = { VR_xhat1, VR_xhat2, VR_xhat3 };

bool estimator_on(const FmuInstance *c) { return V(delay_estimation) != 0.0; }

bool estimator_learns(const FmuInstance *c) { return V(gain_estimation) != 0.0 || V(delay_refine) != 0.0; }

fmi2Status estimator_check(FmuInstance *c)
{
    if (V(gain_estimation) != 0.0 && !estimator_on(c))
        return fmu_error(c, "gain_estimation needs delay_estimation = true (the gain is measured on the first response)");
    if (V(delay_refine) != 0.0 && !estimator_on(c))
        return fmu_error(c, "delay_refine needs delay_estimation = true (it refines the timed delay)");
    if (V(delay_refine) != 0.0 && V(gain_estimation) == 0.0 && V(delay_model) == 1.0)
        return fmu_error(c, "delay_refine fits one fixed delay; with delay_model = 1 the plug-flow delay moves with "
                         "the flow during the fit (use delay_model = 0)");
    if (V(gain_refit) > 0.0 && V(gain_estimation) == 0.0)
        return fmu_error(c, "gain_refit = %g needs gain_estimation = true (it fits the gain a second time)", V(gain_refit));
    if (V(refit_sums) != 0.0 && V(delay_model) == 1.0)
        return fmu_error(c, "refit_sums keeps its sums on fixed candidate delays; with delay_model = 1 the plug-flow "
                         "delay moves with the flow between the fits (use delay_model = 0)");
    if (V(gain_sd_z) > 0.0 && V(gain_estimation) == 0.0)
        return fmu_error(c, "gain_sd_z = %g needs gain_estimation = true (it plans for the fitted gain's upper "
                         "bound)", V(gain_sd_z));
    if (V(refit_sums) != 0.0 && V(gain_refit) <= 0.0)
        return fmu_error(c, "refit_sums needs gain_refit > 0 (it carries the first fit's sums into the second)");
    if (V(smooth_rescale) != 0.0 && V(gain_estimation) == 0.0)
        return fmu_error(c, "smooth_rescale needs gain_estimation = true (it acts when the gain estimate rescales the path)");
    if (!estimator_on(c)) return fmi2OK;
    fmi2Status st = fmi2OK;
    if (V(predictor) == 0.0) st = fmu_error(c, "delay_estimation needs predictor = true");
    if (!(V(L_min) <= V(L_max)))
        st = fmu_error(c, "L_min = %g must not exceed L_max = %g (delay_estimation)", V(L_min), V(L_max));
    if (!(V(dead_time) >= V(L_min) && V(dead_time) <= V(L_max)))
        st = fmu_error(c, "dead_time = %g, the start value of the estimate, must lie in [L_min, L_max] = [%g, %g]",
                       V(dead_time), V(L_min), V(L_max));
    return st;
}

void estimator_reset(DelayEstimator *e, double L0)
{
    *e = (DelayEstimator){ 0 };
    e->phase = EST_IDLE;
    e->L_hat = L0;
    e->sign = 1.0;
    e->k_hat = 1.0;
}

bool estimator_holds(const DelayEstimator *e) { return e->phase == EST_WAITING; }

double estimator_gain_due(const FmuInstance *c, const DelayEstimator *e, double t)
{
    if (e->phase == EST_SETTLING) return -1.0;
    if (e->phase == EST_LEARNING && e->fits >= 2.0) return -1.0;    /* refit_count: later fits only correct */
    if (e->phase == EST_LEARNING)
        return fmax(e->t_detect + (e->fits > 0.0 ? V(gain_refit) : V(gain_window)) - t, 0.0);
    return V(traj_lookahead);
}

double estimator_gain_top(const FmuInstance *c, const DelayEstimator *e)
{
    if (e->fits == 0.0) return V(gain_max);
    return fmin(V(gain_max_fit), V(gain_max) * e->k_start / e->k_hat);
}

/* time at which a signal going from a (at t0) to b (at t1) crosses the level */
static double crossing(double t0, double t1, double a, double b, double level)
{
    return b == a ? t1 : t0 + (t1 - t0) * (level - a) / (b - a);
}

static void place_observer(FmuInstance *c, const DelayEstimator *e, double t,
                           const Transport *tr)
{
    for (int i = 0; i < 3; i++) c->d.v[XHAT_VR[i]] = tr->history(c, i, t - e->L_hat) + e->corr[i];
}

/* the response has arrived: learn the gain next, or wait for rest */
static void responded(DelayEstimator *e, double t, bool learn)
{
    e->phase = learn ? EST_LEARNING : EST_SETTLING;
    e->t_detect = e->t_quiet = t;
    e->s_yy = 0.0;
    e->grid_shift = 0.0;
    e->n_fit = 0.0;
    for (int i = 0; i < EST_CANDIDATES; i++) e->s_ym[i] = e->s_mm[i] = 0.0;
    if (!learn) e->fits = 0.0;
}

/* refit_sums: the second window goes on with the first one's sums, the model's part in the units of the gain
 * the first fit gave (the history was scaled by rho, so each delayed model deviation is rho times what was
 * summed) and over the same delays (the fit moved L_hat from L_before) */
static void refit_from_sums(DelayEstimator *e, double t, double rho, double L_before)
{
    e->t_detect = e->t_quiet = t;
    e->grid_shift -= e->L_hat - L_before;
    for (int i = 0; i < EST_CANDIDATES; i++) {
        e->s_ym[i] *= rho;
        e->s_mm[i] *= rho * rho;
    }
}

/* second difference of the residual over the candidate delays at best (the parabola's curvature; 0 at an edge) */
static double residual_curvature(const double *res, int best)
{
    if (best <= 0 || best >= EST_CANDIDATES - 1) return 0.0;
    return res[best - 1] - 2.0 * res[best] + res[best + 1];
}

/* gain_sd_z: the standard deviation of the fitted gain factor rho = s_ym / s_mm (relative to the model's) when
 * the delay is fitted with it. The fit minimises R(rho, L) = sum (hp y - rho hp xm1(t - L))^2; its Gauss-Newton
 * information is [[s_mm, c], [c, h]] with c = rho sum m dm/dL = rho / 2 ds_mm/dL and h = rho^2 sum (dm/dL)^2. The
 * residual with rho fitted, R*(L), has the curvature R*'' / 2 = h - c^2 / s_mm (the parabola through the best
 * candidate delay and its neighbours), so h follows, and the gain's variance with the delay unknown is
 * sigma^2 / (s_mm - c^2 / h), sigma^2 = R / (n - 2) the residual's (Cramer-Rao for white noise). At the edge of
 * the candidates the delay's share is not known and the variance with the delay known is taken. */
static double gain_sd(const DelayEstimator *e, const double *res, int best)
{
    if (!(e->n_fit > 2.0 && res[best] > 0.0 && e->s_mm[best] > 0.0)) return 0.0;
    const double rho = e->s_ym[best] / e->s_mm[best];
    double info = e->s_mm[best];
    const double den = residual_curvature(res, best);
    if (den > 0.0) {
        const double c = 0.5 * rho * (e->s_mm[best + 1] - e->s_mm[best - 1]) / (2.0 * EST_DL);
        const double h = 0.5 * den / (EST_DL * EST_DL) + c * c / e->s_mm[best];
        if (h > 0.0) info = fmax(e->s_mm[best] - c * c / h, 1e-3 * e->s_mm[best]);
    }
    return sqrt(res[best] / (e->n_fit - 2.0) / info);
}

static void sample_once(FmuInstance *c, DelayEstimator *e, const Transport *tr)
{
    const double t = c->d.time, y = V(y), xm1 = V(xm1), level = V(delay_threshold);
    if (e->sampled != 0.0 && t <= e->t_last) return;                  /* this sample was taken */
    if (e->sampled == 0.0) {
        e->sampled = 1.0;
        e->t_last = e->t_quiet = t;
        e->lp_y = y;
        e->lp_m = xm1;
        return;
    }
    const double dt = t - e->t_last, a = dt / (V(delay_hp) + dt);   /* backward-Euler low-pass */
    e->lp_y += a * (y - e->lp_y);
    e->lp_m += a * (xm1 - e->lp_m);
    const double r = y - e->lp_y, m = xm1 - e->lp_m;

    switch ((int)e->phase) {
    case EST_IDLE:
        if (fabs(m) >= level) {                                       /* the model moved: time it */
            e->sign = m > 0.0 ? 1.0 : -1.0;
            e->t_model = crossing(e->t_last, t, e->sign * e->m_prev, e->sign * m, level);
            for (int i = 0; i < 3; i++) e->corr[i] = c->d.v[XHAT_VR[i]] - tr->history(c, i, t - e->L_hat);
            if (tr->volume) e->W_model = tr->w_now - tr->q_now * (t - e->t_model) / 60.0;
            e->m_rest = e->lp_m;                /* the model's level at rest (for the gain rescaling) */
            e->d_rest = V(xhat4);
            e->k_start = e->k_hat;
            e->fits = 0.0;
            e->pending = 0.0;
            e->phase = EST_WAITING;
        }
        break;
    case EST_WAITING: {
        const double sr = e->sign * r, sr_prev = e->sign * e->r_prev;
        if (e->pending != 0.0) {
            if (sr >= level) {                                        /* confirmed: the response arrived */
                if (tr->volume) {              /* the glue at the meter left the pump when the model moved */
                    e->V_hat = fmax(tr->w_now - tr->q_now * (t - e->t_pending) / 60.0 - e->W_model, 0.0);
                    e->L_hat = tr->delay_for(c, e->V_hat);
                } else {
                    e->L_hat = clamp(e->t_pending - e->t_model, V(L_min), V(L_max));
                }
                place_observer(c, e, t, tr);
                responded(e, t, estimator_learns(c));
                break;
            }
            e->pending = 0.0;                                         /* a noise sample: wait on */
        }
        if (sr >= level && sr_prev < level) {
            const double t_y = crossing(e->t_last, t, sr_prev, sr, level);
            if (t_y >= e->t_model + V(L_min)) { e->pending = 1.0; e->t_pending = t_y; }
        } else if (t > e->t_model + V(L_max) + 2.0 * dt) {             /* no response: keep the estimate */
            place_observer(c, e, t, tr);
            responded(e, t, false);
        }
        break;
    }
    case EST_LEARNING: {        /* hp y(t) ~ rho hp xm1(t - L): least squares in rho for each candidate L (a gain */
        e->n_fit += 1.0;
        e->s_yy += r * r;     /* error also shifts the level crossing); both high-passed, so no rest level enters */
        for (int i = 0; i < EST_CANDIDATES; i++) {
            const double past = t - e->L_hat - e->grid_shift - (i - EST_HALF) * EST_DL;
            const double dm = tr->history(c, 0, past) - tr->history(c, 3, past);
            e->s_ym[i] += r * dm;
            e->s_mm[i] += dm * dm;
        }
        if (t - e->t_detect >= (e->fits > 0.0 ? V(gain_refit) : V(gain_window))) {
            int best = -1;
            double rho = 1.0;
            const double L_before = e->L_hat;
            const bool gain = V(gain_estimation) != 0.0;
            double res[EST_CANDIDATES];
            for (int i = 0; i < EST_CANDIDATES; i++) {        /* the residual with rho fitted, or with rho = 1 */
                if (gain) res[i] = e->s_mm[i] > 0.0 ? e->s_yy - e->s_ym[i] * e->s_ym[i] / e->s_mm[i] : INFINITY;
                else res[i] = e->s_mm[i] > 0.0 ? e->s_yy - 2.0 * e->s_ym[i] + e->s_mm[i] : INFINITY;
                if (res[i] < INFINITY && (best < 0 || res[i] < res[best])) best = i;
            }
            if (best >= 0) {
                double shift = best - EST_HALF;               /* parabola through the best and its neighbours */
                const double den = residual_curvature(res, best);
                if (den > 0.0) shift += clamp(0.5 * (res[best - 1] - res[best + 1]) / den, -0.5, 0.5);
                const double L = clamp(e->L_hat + e->grid_shift + shift * EST_DL, V(L_min), V(L_max));
                if (tr->volume) e->V_hat = fmax(e->V_hat + tr->q_now * (L - e->L_hat) / 60.0, 0.0);
                e->L_hat = L;
                if (!gain) {                     /* delay_refine: the predictor goes on with the refined delay */
                    responded(e, t, false);
                    break;
                }
                const double k_fit = e->k_hat * e->s_ym[best] / e->s_mm[best];
                const double k = clamp(V(gain_sd_z) > 0.0 ? k_fit + V(gain_sd_z) * e->k_hat * gain_sd(e, res, best)
                                                          : k_fit, 0.5, 2.0);
                rho = k / e->k_hat;
                tr->rescale(c, rho, e->m_rest);    /* the model's response so far, as the plant's gain makes it */
                e->lp_m = e->m_rest + rho * (e->lp_m - e->m_rest);
                /* the disturbance estimate at rest in the units of the new gain: at rest the model holds
                 * g (u + d) = a0 m_rest, and g (u + d) = g rho (u + d') gives d' = d + (a0 m_rest / g)(1/rho - 1) */
                if (e->fits == 0.0) V(xhat4) = e->d_rest + V(a0) * e->m_rest / model_gain(c) * (1.0 / rho - 1.0);
                else V(xhat4) = e->d_rest + V(a0) * e->m_rest / (V(g) * e->k_start) * (e->k_start / k - 1.0);
                e->k_hat = k;
                place_observer(c, e, t, tr);
            }
            const double refits = V(refit_sums) != 0.0 ? V(refit_count) : 1.0;
            if (V(gain_refit) > 0.0 && e->fits < refits) {  /* gain_refit: a second window from here, */
                if (V(refit_sums) != 0.0) refit_from_sums(e, t, rho, L_before);
                else responded(e, t, true);                 /* on the rescaled history (issue 31) */
                e->fits += 1.0;
                break;
            }
            responded(e, t, false);
        }
        break;
    }
    default:                                                          /* EST_SETTLING */
        if (fabs(m) >= 0.5 * level) e->t_quiet = t;
        else if (t - e->t_quiet >= V(delay_rest)) e->phase = EST_IDLE;
    }
    e->r_prev = r;
    e->m_prev = m;
    e->t_last = t;
}

bool estimator_valid(const DelayEstimator *e, double t_state)
{
    const double *f = (const double *)e;
    for (size_t i = 0; i < ESTIMATOR_FIELDS; i++)
        if (!isfinite(f[i])) return false;
    /* compared as doubles: a corrupted state may hold any finite value, which (int) cannot take */
    const bool phase = e->phase == EST_IDLE || e->phase == EST_WAITING || e->phase == EST_SETTLING ||
                       e->phase == EST_LEARNING;
    return phase && (e->sampled == 0.0 || e->sampled == 1.0) && (e->pending == 0.0 || e->pending == 1.0) &&
           fabs(e->sign) == 1.0 && e->L_hat >= 0.0 && e->L_hat <= 1e3 && e->V_hat >= 0.0 &&
           e->k_hat >= 0.5 && e->k_hat <= 2.0 && e->fits >= 0.0 && e->fits <= 10.0 && e->fits == floor(e->fits) &&
           (e->k_start == 0.0 || (e->k_start >= 0.5 && e->k_start <= 2.0)) && fabs(e->grid_shift) <= 1e3 &&
           e->n_fit >= 0.0 && e->n_fit == floor(e->n_fit) &&
           (e->sampled == 0.0 || e->t_last <= t_state + 1e-9 * (1.0 + fabs(t_state)));
}

/* A measured or model flow so large that a low-pass or a least-squares sum overflows (a flow of 1e150 L/min:
 * no dosing line, but an importer may send it) leaves nothing to estimate from: the estimator starts again
 * from its last delay and gain with a warning, so every field stays finite and its FMU state stays one the FMU
 * accepts (a libFuzzer finding: s_mm = inf made the FMU refuse its own state) */
void estimator_sample(FmuInstance *c, DelayEstimator *e, const Transport *tr)
{
    const double L_hat = e->L_hat, k_hat = e->k_hat;
    sample_once(c, e, tr);
    const double *f = (const double *)e;
    for (size_t i = 0; i < ESTIMATOR_FIELDS; i++)
        if (!isfinite(f[i])) {
            fmu_log(c, FMU_STATUS_WARNING, FMU_LOG_WARNING, "delay estimator: the measured flow y = %g or the "
                    "model flow xm1 = %g overflowed its sums at t = %g: the estimate starts again from L_hat = %g, "
                    "k_hat = %g", V(y), V(xm1), c->d.time, L_hat, k_hat);
            estimator_reset(e, L_hat);
            e->k_hat = k_hat;                       /* the model's history is in its units */
            return;
        }
}
