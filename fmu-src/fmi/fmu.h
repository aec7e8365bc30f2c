/* Shared FMI 2.0 layer: the instance, the call-sequence state machine and the
 * hooks a model implements. A model is a config.h (identifier, variable
 * declaration) plus a model file with the model_* functions.
 * Nothing here is global and mutable: every instance owns all of its data. */
#ifndef FMU_H
#define FMU_H

#include <stdbool.h>
#include "fmi2Functions.h"
#include "variables.h"

/* Call-sequence states of the FMI 2.0 state machines (CS and ME share the bits). */
enum {
    FMU_INSTANTIATED = 1 << 0,
    FMU_INIT         = 1 << 1,
    FMU_STEP_DONE    = 1 << 2,   /* CS: stepComplete */
    FMU_EVENT        = 1 << 3,   /* ME: event mode */
    FMU_CONT         = 1 << 4,   /* ME: continuous-time mode */
    FMU_TERMINATED   = 1 << 5,
    FMU_ERROR        = 1 << 6,
    FMU_FATAL        = 1 << 7
};

/* Plain data: everything an FMU state snapshot must restore (no pointers). */
typedef struct {
    int mode;
    double time;
    double stop_time;
    bool stop_defined;
    bool outputs_valid;          /* outputs/derivatives in v[] match states and inputs */
    double v[FMU_NVARS];         /* every variable, indexed by value reference */
} FmuData;

#define FMU_MAGIC 0x474c5545u   /* marks a live instance */

typedef struct FmuInstance {
    unsigned magic;
    FmuData d;
    void *extra;                 /* model's extra state (MODEL_HAS_EXTRA_STATE), owned by the model */
    fmi2Type type;
    char *name;
    fmi2CallbackFunctions cb;
    bool logging_on;
    unsigned categories;         /* bit mask of enabled log categories */
} FmuInstance;

/* ---- implemented by each model ------------------------------------------ */
/* Validate parameters (and inputs) before initialization ends; log every
 * offending parameter by name through fmu_error() and return fmi2Error. */
fmi2Status model_check(FmuInstance *c);
/* Derived constants and initial conditions, after model_check succeeded. */
void model_initialize(FmuInstance *c);
/* dx = f(t, x) with x, dx in state order (XI_*); inputs are read from c->d.v. */
void model_derivatives(FmuInstance *c, double t, const double *x, double *dx);
/* Outputs at c->d.time from the states x (state order, XI_*) and the inputs in c->d.v. */
void model_outputs(FmuInstance *c, const double *x);
/* Optional (a config.h defining MODEL_HAS_STEP_DONE): end of an accepted
 * integration step (CS sub-step, ME completed step); returns fmi2Error
 * (after fmu_error) if the model cannot go on. */
fmi2Status model_step_done(FmuInstance *c);
/* Optional (a config.h defining MODEL_HAS_EXTRA_STATE): state beyond FmuData that the
 * model keeps in c->extra (e.g. the plant's transport-delay history), saved in FMU states. */
fmi2Status model_extra_create(FmuInstance *c);  /* at fmi2Instantiate; may allocate via fmu_calloc into c->extra */
void model_extra_reset(FmuInstance *c);         /* fmi2Reset and instantiation: back to empty */
void model_extra_free(FmuInstance *c);          /* fmi2FreeInstance */
size_t model_extra_size(const FmuInstance *c);  /* bytes of its serialization */
void model_extra_write(const FmuInstance *c, char *buf);
/* validate and load; on failure return fmi2Error after fmu_error() and leave the model's data unchanged.
 * The layer calls it on a scratch instance (extra from model_extra_create + model_extra_reset, d = the
 * candidate state, so c->d is the state being restored) and, once everything passed, moves the scratch's
 * extra pointer into the live instance: the extra data must not point back to its instance. */
fmi2Status model_extra_read(FmuInstance *c, const char *buf, size_t size);

/* ---- services of the layer ----------------------------------------------- */
/* The standard categories, plus logNonFinite: the error of a step or evaluation whose result was NaN or
 * infinite (an importer can tell a diverging model from a refused call by the category alone). */
enum { FMU_LOG_EVENTS = 1, FMU_LOG_WARNING = 2, FMU_LOG_DISCARD = 4, FMU_LOG_ERROR = 8,
       FMU_LOG_FATAL = 16, FMU_LOG_NON_FINITE = 32, FMU_LOG_ALL = 63 };
/* Errors and warnings always reach the logger; events only with debug logging on. */
void fmu_log(FmuInstance *c, fmi2Status status, unsigned category, const char *fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 4, 5)))
#endif
    ;
/* Log an error, move the instance to the error state, return fmi2Error. */
fmi2Status fmu_error(FmuInstance *c, const char *fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* The same, logged under `category` (FMU_LOG_NON_FINITE for a non-finite result). */
fmi2Status fmu_error_as(FmuInstance *c, unsigned category, const char *fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 3, 4)))
#endif
    ;
int fmu_log_category(const char *name);   /* bit of a category name, 0 if unknown */

/* Outputs and state derivatives brought up to date (lazy: only when inputs,
 * states or time changed since the last evaluation). Guarantees finiteness: in
 * initialization mode the parameters pass model_check first; a non-finite result is
 * discarded (the previous values stay) and fmi2Error names the variable. */
fmi2Status fmu_update(FmuInstance *c);
void fmu_get_states(const FmuInstance *c, double *x);
void fmu_set_states(FmuInstance *c, const double *x);

/* CS: integrate from the current time by h with classical RK4 sub-steps. */
fmi2Status fmu_do_step(FmuInstance *c, double tc, double h);

/* FMU state snapshots: a snapshot is its own serialization (one byte blob). */
size_t fmu_snapshot_size(const FmuInstance *c);
void fmu_snapshot_write(const FmuInstance *c, char *buf);
/* Validate everything (header, integrity hash, every value, model invariants, extra state)
 * on a scratch instance first; load into c only if all passed, else fmi2Error and c unchanged
 * apart from its error state. fmu_snapshot_check: the same validation, never loading. */
fmi2Status fmu_snapshot_read(FmuInstance *c, const char *buf, size_t size);
fmi2Status fmu_snapshot_check(FmuInstance *c, const char *buf, size_t size);
/* Recompute the integrity hash of a snapshot of `size` bytes (the fuzzer uses it to get
 * altered contents past the hash, to the value checks). */
void fmu_snapshot_seal(char *buf, size_t size);

/* Float-to-int conversion without undefined behaviour: Integer/Boolean variables hold validated
 * integers (fmi2Set*, FMU states), so this only guards: NaN -> 0, beyond int -> INT_MIN/INT_MAX. */
static inline int fmu_to_int(double x)
{
    if (!(x == x)) return 0;
    if (x <= -2147483648.0) return -2147483647 - 1;
    if (x >= 2147483647.0) return 2147483647;
    return (int)x;
}

void *fmu_calloc(const FmuInstance *c, size_t n, size_t size);
void fmu_free(const FmuInstance *c, void *p);

#endif
