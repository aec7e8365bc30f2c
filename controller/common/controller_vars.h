/* Variable declarations shared by the controller FMUs (expanded inside each
 * controller's MODEL_VARIABLES; see fmu-src/fmi/variables.h for the macros). */
#ifndef CONTROLLER_VARS_H
#define CONTROLLER_VARS_H

/* units of the controllers beyond the layer's (fmu-src/fmi/units.h); 1 L/min = 1/60000 m3/s.
 * A controller needing more units #undefs MODEL_UNITS and extends CONTROLLER_UNITS. */
#define CONTROLLER_UNITS(U, DU) \
    U("L", 0, 3, 0, 0, 0, 0, 0, 0, 1e-3, 0.0) \
    U("L/min", 0, 3, -1, 0, 0, 0, 0, 0, 1.0 / 60000.0, 0.0) \
    DU("L/min", "L/h", 60.0, 0.0) \
    DU("L/min", "m3/h", 0.06, 0.0) \
    U("L/min/s", 0, 3, -2, 0, 0, 0, 0, 0, 1.0 / 60000.0, 0.0) \
    U("L/min/s2", 0, 3, -3, 0, 0, 0, 0, 0, 1.0 / 60000.0, 0.0) \
    U("L/min/s3", 0, 3, -4, 0, 0, 0, 0, 0, 1.0 / 60000.0, 0.0) \
    U("min/L", 0, -3, 1, 0, 0, 0, 0, 0, 60000.0, 0.0) \
    U("min/(L.s)", 0, -3, 0, 0, 0, 0, 0, 0, 60000.0, 0.0) \
    U("min.s/L", 0, -3, 2, 0, 0, 0, 0, 0, 60000.0, 0.0)
#define MODEL_UNITS(U, DU) CONTROLLER_UNITS(U, DU)

/* measured flow, reference, optional 3rd-order reference prefilter */
#define REFERENCE_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    IN(y, 0.0, -FMU_INF, FMU_INF, "L/min", "Measured glue flow y") \
    IN(yd, 0.0, -FMU_INF, FMU_INF, "L/min", "Reference glue flow y_d (eq. 23)") \
    BP(prefilter, 0, "Smooth the raw setpoint yd with the 3rd-order prefilter (yd derivative inputs unused)") \
    P(prefilter_bw, 5.0, 1e-6, 1e6, "1/s", "Prefilter bandwidth w: w^3 / (s + w)^3") \
    ST(ref1, LOCAL, 0.0, "L/min", "Reference generator state (prefilter or trajectory): the reference") \
    ST(ref2, LOCAL, 0.0, "L/min/s", "Reference generator state: its first derivative") \
    ST(ref3, LOCAL, 0.0, "L/min/s2", "Reference generator state: its second derivative") \
    DER(ref1, "L/min/s", "Reference generator derivative 1", NULL) \
    DER(ref2, "L/min/s2", "Reference generator derivative 2", NULL) \
    DER(ref3, "L/min/s3", "Reference generator derivative 3", NULL) \
    OUT(yd_f, "L/min", "Reference used by the control law (yd, or the prefilter output)", NULL)

/* reference derivatives as inputs (used when the prefilter is off) */
#define REFERENCE_DERIVATIVE_INPUTS(P, IP, BP, IN, OUT, ST, DER) \
    IN(yd_dot, 0.0, -FMU_INF, FMU_INF, "L/min/s", "First derivative of the reference (eq. 25)") \
    IN(yd_ddot, 0.0, -FMU_INF, FMU_INF, "L/min/s2", "Second derivative of the reference") \
    IN(yd_dddot, 0.0, -FMU_INF, FMU_INF, "L/min/s3", "Third derivative of the reference (backstepping only)")

/* control output and its optional limits */
#define CONTROL_OUTPUT_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    OUT(u, "1", "Control signal u to the frequency converter", NULL) \
    BP(limit_u, 0, "Limit the control signal to [u_min, u_max]") \
    P(u_min, -200.0, -1e12, 1e12, "1", "Lower control limit (with limit_u)") \
    P(u_max, 200.0, -1e12, 1e12, "1", "Upper control limit (with limit_u)")

/* Start values of the controller states an importer may choose (issue 29): each such state `s` has a parameter
 * `s_0` (causality parameter, variability fixed) that the state takes at the end of initialization
 * (start_values.c), because a parameter is what every importer applies: libcosim's from_ssp_file skips bindings of
 * variables that are neither parameters nor inputs. Setting `s` itself (before initialization ends) still works.
 * A model lists its pairs in MODEL_STARTS(S, X) as S(X, state, start, unit); START_PARAMETERS(P, LIST) declares
 * the parameters (appended after each model's other variables, so that their value references stay as they were). */
#define XHAT_START 0.5          /* xhat1..3: the paper's observer start (docs/models.md) */
#define XHAT4_START 0.0         /* the extended state d */
#define START_PARAMETER(P, state, start, unit) \
    P(state##_0, start, -FMU_INF, FMU_INF, unit, "Start value of " #state ", applied when initialization ends " \
      "(setting " #state " itself before then also works; both, unequal, is refused)")
#define START_PARAMETERS(P, LIST) LIST(START_PARAMETER, P)
#define HGO_STARTS(S, X) \
    S(X, xhat1, XHAT_START, "L/min") \
    S(X, xhat2, XHAT_START, "L/min/s") \
    S(X, xhat3, XHAT_START, "L/min/s2") \
    S(X, xhat4, XHAT4_START, "1")

/* high-gain observer, eqs. 18 and 21, with the nominal model of eq. 15 */
#define HGO_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    ST(xhat1, OUTPUT, XHAT_START, "L/min", "HGO estimate of the flow x1 (eq. 18); starts at xhat1_0") \
    ST(xhat2, OUTPUT, XHAT_START, "L/min/s", "HGO estimate of x2 = y'; starts at xhat2_0") \
    ST(xhat3, OUTPUT, XHAT_START, "L/min/s2", "HGO estimate of x3 = y''; starts at xhat3_0") \
    DER(xhat1, "L/min/s", "Observer derivative 1", NULL) \
    DER(xhat2, "L/min/s2", "Observer derivative 2", NULL) \
    DER(xhat3, "L/min/s3", "Observer derivative 3", NULL) \
    ST(xhat4, OUTPUT, XHAT4_START, "1", "Extended state (with eso): lumped disturbance and model error as an " \
       "input offset, d = sigma / g with sigma = y^(3) - f(y) - g u (eq. 16: D / g); starts at xhat4_0") \
    DER(xhat4, "1/s", "Observer derivative 4 (0 without eso)", NULL) \
    BP(eso, 0, "Extended-state observer: also estimate d (xhat4, g xhat4' = alpha4 / eps^4 (y - xhat1)), cancel it") \
    P(alpha4, 1.0, -1e9, 1e9, "1", "Extended-state coefficient alpha_4 (with eso; (eps s + 1)^4 is alpha = 4, 6, 4, 1)") \
    P(eps, 0.01, 1e-9, 1e6, "s", "HGO time scale epsilon; h_i = alpha_i / eps^i (eq. 21)") \
    P(alpha1, 3.0, -1e9, 1e9, "1", "HGO coefficient alpha_1 (eq. 21)") \
    P(alpha2, 3.0, -1e9, 1e9, "1", "HGO coefficient alpha_2 (eq. 21)") \
    P(alpha3, 1.0, -1e9, 1e9, "1", "HGO coefficient alpha_3 (eq. 21)") \
    P(a0, 0.284, -1e9, 1e9, "1/s3", "Nominal model f(x) = -a0 x1 - a1 x2 - a2 x3 (eq. 16)") \
    P(a1, 1.587, -1e9, 1e9, "1/s2", "Nominal model coefficient a1 (eq. 16)") \
    P(a2, 2.358, -1e9, 1e9, "1/s", "Nominal model coefficient a2 (eq. 16)") \
    P(g, 0.02899, -1e9, 1e9, "L/min/s3", "Nominal input gain g (eq. 16); must not be 0") \
    BP(sat_xhat, 0, "Saturate the estimates used by the control law to +-xhat_max (against peaking)") \
    P(xhat_max1, 100.0, 1e-12, 1e12, "L/min", "Saturation level of xhat1 (with sat_xhat)") \
    P(xhat_max2, 100.0, 1e-12, 1e12, "L/min/s", "Saturation level of xhat2 (with sat_xhat)") \
    P(xhat_max3, 1000.0, 1e-12, 1e12, "L/min/s2", "Saturation level of xhat3 (with sat_xhat)")

/* feasible reference trajectory: the nominal model of eq. 15 driven to yd by a saturated state
 * feedback (reference.c); uses the model coefficients of HGO_VARIABLES */
#define TRAJECTORY_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    BP(trajectory, 0, "Plan a feasible near-minimum-time path to yd: the nominal model (eq. 15) under " \
       "|u_r| <= traj_u_max; states ref1..3 = r, r', r'' (yd derivative inputs unused)") \
    P(traj_bw, 3.0, 1e-6, 1e6, "1/s", "Path feedback: closed-loop triple pole at -traj_bw (with trajectory)") \
    P(traj_u_max, 160.0, 1e-12, 1e12, "1", "Input bound |u_r| of the planned path (with trajectory), below u_max") \
    OUT(u_ref, "1", "Feedforward input u_r of the planned path (with trajectory, else 0)", NULL)

/* dead-time compensation (predictor.c): Smith-type predictor around the observer */
#define PREDICTOR_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    BP(predictor, 0, "Dead-time compensation (Co-Simulation): the observer estimates the delayed state from " \
       "u(t - dead_time); the law uses xm(t) + xhat - xm(t - dead_time) with the delay-free nominal model xm") \
    P(dead_time, 0.0, 0.0, 1e3, "s", "Dead time of the measured flow that the predictor compensates (eq. 14: 2.65 s)") \
    ST(xm1, LOCAL, 0.0, "L/min", "Predictor: delay-free nominal model (eq. 15), flow; starts at the observer estimate") \
    ST(xm2, LOCAL, 0.0, "L/min/s", "Predictor: delay-free nominal model, first derivative") \
    ST(xm3, LOCAL, 0.0, "L/min/s2", "Predictor: delay-free nominal model, second derivative") \
    DER(xm1, "L/min/s", "Predictor model derivative 1 (0 without predictor)", NULL) \
    DER(xm2, "L/min/s2", "Predictor model derivative 2 (0 without predictor)", NULL) \
    DER(xm3, "L/min/s3", "Predictor model derivative 3 (0 without predictor)", NULL) \
    P(pred_tf, 0.0, 0.0, 1e6, "s", "Predictor: time constant of the low-pass on the correction xhat - xm(t - dead_time) " \
      "(0: unfiltered Smith-type prediction)") \
    ST(xc1, LOCAL, 0.0, "L/min", "Predictor: filtered correction of the flow (with pred_tf > 0)") \
    ST(xc2, LOCAL, 0.0, "L/min/s", "Predictor: filtered correction of its first derivative") \
    ST(xc3, LOCAL, 0.0, "L/min/s2", "Predictor: filtered correction of its second derivative") \
    DER(xc1, "L/min/s", "Correction filter derivative 1", NULL) \
    DER(xc2, "L/min/s2", "Correction filter derivative 2", NULL) \
    DER(xc3, "L/min/s3", "Correction filter derivative 3", NULL)

/* online dead-time estimate of the predictor (delay_estimator.c); appended after each controller's own
 * variables so that the value references of the others stay as they were */
#define DELAY_ESTIMATION_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    BP(delay_estimation, 0, "Predictor: estimate the dead time online from the first response of the measured " \
       "flow to each move of the model (dead_time is the start value); Co-Simulation only") \
    P(L_min, 0.5, 0.0, 1e3, "s", "Lowest dead time the estimate may take (with delay_estimation)") \
    P(L_max, 10.0, 0.0, 1e3, "s", "Highest dead time the estimate may take (with delay_estimation)") \
    P(delay_threshold, 0.1, 1e-12, 1e12, "L/min", "Response level that counts as a move: of the high-passed model " \
      "flow and measured flow (well above the sensor noise; with delay_estimation)") \
    P(delay_hp, 1.0, 1e-6, 1e6, "s", "Time constant of the high-pass both flows go through before the level test") \
    P(delay_rest, 1.0, 0.0, 1e6, "s", "Time the model must stay below half the level before the next move is timed") \
    OUT(L_hat, "s", "Dead time the predictor uses: the estimate with delay_estimation, else dead_time", NULL) \
    IP(delay_model, 0, 0, 1, "What the estimate is of: 0 a dead time (L fixed), 1 a plug-flow pipe (its volume " \
       "V fixed, L(t) from the model flow: integral over [t - L, t] of xm1 / 60 = V); with delay_estimation") \
    OUT(V_hat, "L", "Estimated pipe volume (delay_model = 1; else 0)", NULL) \
    BP(gain_estimation, 0, "With delay_estimation: also measure the input gain from the first response (least " \
       "squares of the measured against the delayed model flow over gain_window) and use g k_hat") \
    P(gain_window, 0.5, 1e-3, 1e3, "s", "Time after the response arrived over which the gain (gain_estimation) " \
      "or the delay (delay_refine) is measured") \
    P(traj_caution, 1.0, 1e-3, 1.0, "1", "With gain_estimation and trajectory: the path's input bound is " \
      "traj_caution traj_u_max from rest until the move's gain is measured (a gain error acts open loop until then)") \
    OUT(k_hat, "1", "Estimated input gain factor: the model uses g k_hat (1 without gain_estimation)", NULL) \
    BP(delay_refine, 0, "With delay_estimation: refine the timed delay over gain_window by least squares of the " \
       "measured against the delayed model flow (gain kept; gain_estimation refines it jointly with the gain)")

/* time-optimal path of the trajectory option (path.c); appended after DELAY_ESTIMATION_VARIABLES so that the
 * value references of the others stay as they were */
#define PATH_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    IP(traj_shape, 0, 0, 1, "Path of the trajectory option: 0 the nominal model under the saturated triple-pole " \
       "feedback (traj_bw), 1 its minimum-time bang-bang input (two switches, |u_r| <= traj_u_max), planned at " \
       "communication points when yd or the model gain changes, or the bound while the plan still moves " \
       "(Co-Simulation only)") \
    OUT(traj_arrival, "s", "When the planned time-optimal path arrives at rest at yd (traj_shape = 1; else 0)", NULL)

/* robust path over the gain interval (governor.c) and the second gain fit (delay_estimator.c); appended after START_PARAMETERS so that the value references
 * of the others stay as they were */
#define ROBUST_PATH_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    BP(traj_robust, 0, "With gain_estimation and the minimum-time path (traj_shape = 1): until the move's gain is " \
       "measured, hold the largest path input with which a gain gain_max times the model's could still stop " \
       "within traj_margin of the move once the gain can be known (governor.c)") \
    P(gain_max, 1.15, 1.0, 10.0, "1", "Highest input gain factor, relative to the model's, the path stays safe for " \
      "until the move's gain is measured (with traj_robust)") \
    P(traj_lookahead, 0.5, 0.0, 1e3, "s", "With traj_robust: before the response arrives, how long the governor holds " \
      "the input in its test before the braking (once it has arrived: what is left of the gain window)") \
    P(traj_margin, 0.01, 0.0, 1.0, "1", "Overshoot, as a fraction of the move, the highest gain may reach when it " \
      "brakes from the time its gain can be known (with traj_robust)") \
    P(gain_refit, 0.0, 0.0, 1e3, "s", "With gain_estimation: after the first fit, fit the gain and delay again over " \
      "this long a window from then and use the firmer estimate (0: one fit per move)") \
    P(gain_max_fit, 1.0, 1.0, 10.0, "1", "With traj_robust and gain_refit: the highest gain factor, relative to the " \
      "first fit's, the path stays safe for until the second fit (the first fit's uncertainty; 1: none), at most " \
      "what gain_max allowed before the fit") \
    BP(smooth_rescale, 0, "With gain_estimation and trajectory: when the gain estimate rescales the path, the law's " \
       "path filter (x2d of the DSC law) moves with it, so the input does not burst") \
    BP(refit_sums, 0, "With gain_refit: the second fit goes on with the first window's least-squares sums (in the " \
       "rescaled model's units, on the same candidate delays), so it fits the whole response since it arrived, " \
       "not its own window alone") \
    IP(refit_count, 1, 1, 10, "With refit_sums: how many fits follow the first, one every gain_refit s, each on the " \
       "sums since the response arrived (the governor of traj_robust serves until the second; later fits only " \
       "correct the gain)") \
    P(gain_sd_z, 0.0, 0.0, 10.0, "1", "With gain_estimation: each fit sets k_hat to the fitted gain plus this many " \
      "of its standard deviations (the delay fitted with it, the residual's noise), so the path is planned for a " \
      "gain the plant is unlikely to exceed and a later fit revises it downward rather than up (0: the fit itself)")

/* everything the two sliding-mode controllers share */
#define SMC_CONTROLLER_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    REFERENCE_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    TRAJECTORY_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    PREDICTOR_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    REFERENCE_DERIVATIVE_INPUTS(P, IP, BP, IN, OUT, ST, DER) \
    CONTROL_OUTPUT_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    HGO_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    SWITCHING_VARIABLES(P, IP, BP, IN, OUT, ST, DER)

/* switching term of the sliding-mode step */
#define SWITCHING_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    P(eta, 4.0, 0.0, 1e12, "L/min/s3", "Switching gain eta >= sup|D| (eq. 35)") \
    IP(switching, 0, 0, 1, "Switching function: 0 sign(z3) (paper), 1 boundary layer sat(z3/phi)") \
    P(phi, 1.0, 1e-12, 1e12, "L/min/s2", "Boundary-layer width phi (with switching = 1)")

#endif
