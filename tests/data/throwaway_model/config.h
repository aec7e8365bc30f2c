/* A throw-away model for tests/test_add_model.py (copied into a temporary model root, never built by
 * `make fmus`): first-order lag T x' = K u - x with output y = 2 x. */
#ifndef LAG_CONFIG_H
#define LAG_CONFIG_H

#define MODEL_IDENTIFIER "ThrowawayLag"
#define MODEL_DESCRIPTION "First-order lag (test model)"
#define MODEL_SOLVER_STEP 1e-3
#define MODEL_STOP_TIME 5.0
#define MODEL_STEP_SIZE 1e-2

#define MODEL_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    IN(u, 0.0, -FMU_INF, FMU_INF, "1", "Input u") \
    ST(x, LOCAL, 0.0, "1", "Lag state x") \
    DER(x, "1/s", "Derivative of x", "u x") \
    OUT(y, "1", "Output y = 2 x", "x") \
    P(T, 0.5, 1e-6, 1e6, "s", "Time constant T") \
    P(K, 3.0, -1e6, 1e6, "1", "Gain K")

#endif
