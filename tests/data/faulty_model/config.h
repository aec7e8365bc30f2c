/* A throw-away model for tests/test_isolation.py (copied into a temporary model root, never built by
 * `make fmus`): the first-order lag T x' = K u - x, y = x, that fails inside fmi2DoStep once K > 1000
 * and t >= fault_time, in the way `fault` selects: 1 writes through a NULL pointer (SIGSEGV), 2 calls
 * abort() (SIGABRT), 3 never returns (an endless loop). */
#ifndef FAULTY_CONFIG_H
#define FAULTY_CONFIG_H

#define MODEL_IDENTIFIER "FaultyLag"
#define MODEL_DESCRIPTION "First-order lag that crashes or hangs at a parameter value (test model)"
#define MODEL_SOLVER_STEP 1e-3
#define MODEL_STOP_TIME 1.0
#define MODEL_STEP_SIZE 1e-2

#define MODEL_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    IN(u, 1.0, -FMU_INF, FMU_INF, "1", "Input u") \
    ST(x, LOCAL, 0.0, "1", "Lag state x") \
    DER(x, "1/s", "Derivative of x", "u x") \
    OUT(y, "1", "Output y = x", "x") \
    P(T, 0.5, 1e-6, 1e6, "s", "Time constant T") \
    P(K, 1.0, -1e6, 1e6, "1", "Gain K; above 1000 the model fails") \
    P(fault_time, 0.0, -1e6, 1e6, "s", "Time from which K > 1000 fails") \
    IP(fault, 1, 0, 3, "How it fails: 0 never, 1 NULL write, 2 abort, 3 endless loop")

#endif
