/* GlueDosingPlant: frequency converter (eq. 8) -> squirrel-cage motor (eq. 6)
 * -> pump channel (eq. 7/10), three first-order lags whose product is the
 * nominal model eq. 15, plus the compound disturbance D of eq. 16 and the
 * intermediate-frequency nonlinearities (all off by default).
 *
 * Defaults: the poles of eq. 15, s^3 + 2.358 s^2 + 1.587 s + 0.284, are real
 * (-0.28517, -0.75665, -1.31618), giving the time constants T_v = 3.5066 s
 * (converter, the slowest link as section 2 requires), T_b = 1.3216 s (pump
 * channel) and T_d = 0.75978 s (motor). K_v = 0.3 Hz per unit of u (u = 98
 * gives the paper's 30 Hz operating point), K_d = 29 rpm/Hz (4-pole motor,
 * ~3 % slip), and K_b makes the static gain g/0.284 = 0.10208 L/min per unit
 * of u, i.e. g = K_v K_d K_b / (T_v T_d T_b) = 0.02899 exactly as in eq. 15. */
#ifndef PLANT_CONFIG_H
#define PLANT_CONFIG_H

#define MODEL_IDENTIFIER "GlueDosingPlant"
#define MODEL_DESCRIPTION "Particleboard glue mixing and dosing plant: frequency converter, squirrel-cage motor " \
    "and pump channel (Wang et al. 2018, eqs. 6-16), with disturbance, converter limits, dead zone, dead time, " \
    "plug-flow pipe delay and sensor noise options"
#define MODEL_SOLVER_STEP 1e-3
#define MODEL_STOP_TIME 10.0
#define MODEL_STEP_SIZE 1e-3
#define MODEL_HAS_STEP_DONE 1     /* records the flow histories of the dead time and the pipe */
#define MODEL_HAS_EXTRA_STATE 1   /* the dead-time and pipe histories (plant_extra.c) */

/* units beyond the layer's (fmu-src/fmi/units.h): U(name, kg, m, s, A, K, mol, cd, rad, factor, offset),
 * DU(unit, display name, factor, offset); 1 L = 1e-3 m3, 1 L/min = 1/60000 m3/s, 1 rpm = 2 pi / 60 rad/s */
#define PLANT_RPM 0.10471975511965977
#define MODEL_UNITS(U, DU) \
    U("Hz", 0, 0, -1, 0, 0, 0, 0, 0, 1.0, 0.0) \
    DU("Hz", "1/min", 60.0, 0.0) \
    U("Hz/s", 0, 0, -2, 0, 0, 0, 0, 0, 1.0, 0.0) \
    U("rpm", 0, 0, -1, 0, 0, 0, 0, 1, PLANT_RPM, 0.0) \
    DU("rpm", "rad/s", PLANT_RPM, 0.0) \
    U("rpm/s", 0, 0, -2, 0, 0, 0, 0, 1, PLANT_RPM, 0.0) \
    U("rpm/Hz", 0, 0, 0, 0, 0, 0, 0, 1, PLANT_RPM, 0.0) \
    U("L", 0, 3, 0, 0, 0, 0, 0, 0, 1e-3, 0.0) \
    U("L/min", 0, 3, -1, 0, 0, 0, 0, 0, 1.0 / 60000.0, 0.0) \
    DU("L/min", "L/h", 60.0, 0.0) \
    DU("L/min", "m3/h", 0.06, 0.0) \
    U("L/min/s", 0, 3, -2, 0, 0, 0, 0, 0, 1.0 / 60000.0, 0.0) \
    U("L/min/s2", 0, 3, -3, 0, 0, 0, 0, 0, 1.0 / 60000.0, 0.0) \
    U("L/min/s3", 0, 3, -4, 0, 0, 0, 0, 0, 1.0 / 60000.0, 0.0) \
    U("L/min/rpm", 0, 3, 0, 0, 0, 0, 0, -1, 1.0 / 60000.0 / PLANT_RPM, 0.0)

enum { DIST_NONE = 0, DIST_PAPER = 1, DIST_RANDOM = 2, DIST_CONSTANT = 3 };

#define MODEL_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    IN(u, 0.0, -FMU_INF, FMU_INF, "1", "Control signal deviation u of the frequency converter (eq. 8 input)") \
    IN(d_ext, 0.0, -FMU_INF, FMU_INF, "L/min/s3", \
       "External disturbance added to the compound disturbance D (enters x3' of eq. 16)") \
    ST(converter_freq, OUTPUT, 0.0, "Hz", "Converter output frequency deviation omega_1 (eq. 8)") \
    ST(motor_speed, OUTPUT, 0.0, "rpm", "Motor speed deviation omega (eq. 6)") \
    ST(x1, LOCAL, 0.0, "L/min", "Glue flow at the pump outlet before the transport delay (x1 of eq. 16)") \
    DER(converter_freq, "Hz/s", "Rate of change of the converter frequency", "u d_ext converter_freq") \
    DER(motor_speed, "rpm/s", "Motor acceleration", "converter_freq motor_speed") \
    DER(x1, "L/min/s", "Flow rate of change", "motor_speed x1") \
    OUT(y, "L/min", "Glue flow h (eq. 10) at the flowmeter, after the optional transport delays (pipe_volume, " \
        "then dead_time)", "x1") \
    OUT(y_meas, "L/min", "Measured glue flow: y plus seeded sensor noise", "x1") \
    OUT(x2, "L/min/s", "First derivative of the flow x1 (x2 of eq. 16)", "motor_speed x1") \
    OUT(x3, "L/min/s2", "Second derivative of the flow x1 (x3 of eq. 16)", "converter_freq motor_speed x1") \
    OUT(D, "L/min/s3", "Compound disturbance D of eq. 16 applied now (profile plus d_ext)", "d_ext") \
    P(T_v, 3.50663611152246, 1e-6, 1e6, "s", "Converter time constant T_v (eq. 8)") \
    P(K_v, 0.3, -1e6, 1e6, "Hz", "Converter gain K_v: Hz per unit of u (eq. 8)") \
    P(T_d, 0.7597763358173548, 1e-6, 1e6, "s", "Motor time constant T_d (eq. 6)") \
    P(K_d, 29.0, -1e6, 1e6, "rpm/Hz", "Motor gain K_d (eq. 6)") \
    P(T_b, 1.3216157216742697, 1e-6, 1e6, "s", "Pump-channel time constant T_b (eq. 7/10)") \
    P(K_b, 0.011733041929739355, -1e6, 1e6, "L/min/rpm", "Pump-channel gain K_b - K_g (eq. 7/10)") \
    IP(disturbance, DIST_NONE, 0, 3, "Compound disturbance D profile: 0 none, 1 paper (0.1 sin 4t + 0.1 cos 6t), " \
       "2 random (seeded, uniform in +-d_amplitude, held for d_period), 3 constant d_amplitude") \
    P(d_amplitude, 0.1, -1e6, 1e6, "L/min/s3", "Amplitude of the random disturbance / value of the constant one") \
    P(d_period, 0.1, 1e-9, 1e6, "s", "Hold period of the random disturbance") \
    IP(d_seed, 1, 0, 2147483647, "Seed of the random disturbance") \
    BP(limit_range, 0, "Limit the converter frequency to [f_min, f_max]") \
    P(f_min, 0.0, -1e4, 1e4, "Hz", "Lowest converter frequency deviation (with limit_range)") \
    P(f_max, 50.0, -1e4, 1e4, "Hz", "Highest converter frequency deviation (with limit_range)") \
    BP(limit_rate, 0, "Limit the converter frequency ramp (acceleration/deceleration time)") \
    P(f_nom, 50.0, 1e-6, 1e4, "Hz", "Nominal frequency the ramp times refer to") \
    P(t_acc, 5.0, 1e-6, 1e6, "s", "Acceleration time from 0 to f_nom (with limit_rate)") \
    P(t_dec, 5.0, 1e-6, 1e6, "s", "Deceleration time from f_nom to 0 (with limit_rate)") \
    P(dead_zone, 0.0, 0.0, 1e6, "1", "Half-width of the actuator dead zone on u (0: off)") \
    P(dead_time, 0.0, 0.0, 1e3, "s", "Transport delay of the flow (eq. 14: 2.65 s; 0: off; Co-Simulation only). The history " \
      "holds at most 1e6 samples (16 MB): samples closer than dead_time/1e6 are merged") \
    P(noise_sd, 0.0, 0.0, 1e3, "L/min", "Standard deviation of the sensor noise on y_meas (0: off)") \
    P(noise_period, 1e-3, 1e-9, 1e3, "s", "Sample period of the sensor noise (held in between)") \
    IP(noise_seed, 1, 0, 2147483647, "Seed of the sensor noise") \
    P(pipe_volume, 0.0, 0.0, 1e6, "L", "Glue volume of the pipe between pump and flowmeter: plug-flow transport " \
      "delay L(t) with integral of x1/60 over [t - L, t] = pipe_volume, before dead_time (0: off; Co-Simulation " \
      "only). Each of its two histories holds at most 1e6 samples (16 MB): samples closer than pipe_volume/1e6 " \
      "of pumped volume are merged") \
    OUT(transport_delay, "s", "Current plug-flow transport delay L(t) of the pipe (0 without pipe_volume)", "")

#endif
