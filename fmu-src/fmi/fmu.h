/* Version-neutral core of the FMI layer: the instance, the call-sequence state machine and the
 * hooks a model implements. A model is a config.h (identifier, variable declaration) plus a model
 * file with the model_* functions. The core includes no FMI header: statuses and interface types are
 * its own enums, whose values are those of both standards (fmi2Status/fmi3Status, fmi2Type); the
 * fronts fmi2_*.c and fmi3_*.c translate the FMI 2.0 and FMI 3.0 calls into the core's.
 * Nothing here is global and mutable: every instance owns all of its data. */
#ifndef FMU_H
#define FMU_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "variables.h"

/* Status of every core operation: the values of fmi2Status and fmi3Status (OK .. Fatal). */
typedef enum {
    FMU_STATUS_OK, FMU_STATUS_WARNING, FMU_STATUS_DISCARD, FMU_STATUS_ERROR, FMU_STATUS_FATAL
} FmuStatus;

/* Interface of an instance: the values of fmi2Type. */
typedef enum { FMU_MODEL_EXCHANGE, FMU_CO_SIMULATION } FmuInterface;

/* The model files spell statuses and interface types with the FMI 2.0 names; outside the FMI 2.0
 * front (which has the standard's own definitions) those names are the core's. */
#ifndef fmi2FunctionTypes_h
typedef FmuStatus fmi2Status;
#define fmi2OK FMU_STATUS_OK
#define fmi2Warning FMU_STATUS_WARNING
#define fmi2Discard FMU_STATUS_DISCARD
#define fmi2Error FMU_STATUS_ERROR
#define fmi2Fatal FMU_STATUS_FATAL
#define fmi2ModelExchange FMU_MODEL_EXCHANGE
#define fmi2CoSimulation FMU_CO_SIMULATION
#endif

/* Call-sequence states (CS and ME share the bits; FMI 3.0 stepMode is FMU_STEP_DONE). */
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

typedef struct FmuInstance FmuInstance;
typedef void (*FmuFunction)(void);   /* any function pointer (C99: cast back before calling) */

/* What the front hands the core: memory, and a logger adapter that calls the importer's logger. */
typedef struct {
    void *(*allocateMemory)(size_t n, size_t size);   /* zeroed, like calloc */
    void (*freeMemory)(void *p);
    void (*log)(const FmuInstance *c, FmuStatus status, const char *category, const char *message);
    FmuFunction logger;          /* the importer's logger (the front's type), NULL: none */
    void *environment;           /* the importer's environment pointer */
} FmuCallbacks;

struct FmuInstance {
    unsigned magic;
    FmuData d;
    void *extra;                 /* model's extra state (MODEL_HAS_EXTRA_STATE), owned by the model */
    FmuInterface type;
    int fmi_version;             /* 2 or 3: the front that made the instance (names in messages) */
    char *name;
    FmuCallbacks cb;
    bool logging_on;
    unsigned categories;         /* bit mask of enabled log categories */
};

/* ---- implemented by each model ------------------------------------------ */
/* Validate parameters (and inputs) before initialization ends; log every
 * offending parameter by name through fmu_error() and return FMU_STATUS_ERROR. */
FmuStatus model_check(FmuInstance *c);
/* Derived constants and initial conditions, after model_check succeeded. */
void model_initialize(FmuInstance *c);
/* dx = f(t, x) with x, dx in state order (XI_*); inputs are read from c->d.v. */
void model_derivatives(FmuInstance *c, double t, const double *x, double *dx);
/* Outputs at c->d.time from the states x (state order, XI_*) and the inputs in c->d.v. */
void model_outputs(FmuInstance *c, const double *x);
/* Optional (a config.h defining MODEL_HAS_STEP_DONE): end of an accepted
 * integration step (CS sub-step, ME completed step); returns FMU_STATUS_ERROR
 * (after fmu_error) if the model cannot go on. */
FmuStatus model_step_done(FmuInstance *c);
/* Optional (a config.h defining MODEL_HAS_SAMPLE): Co-Simulation communication point, called at the
 * start of every doStep with the inputs the importer set for tc = c->d.time (the sample a sampled-data
 * controller acts on); may change states and extra state, but not the outputs at tc (the importer has read
 * them already; they are not evaluated again before the step). Called again for a repeated doStep from the
 * same time (after a failed step or a restored FMU state), so it must act once per sample time. */
FmuStatus model_sample(FmuInstance *c);
/* Optional (a config.h defining MODEL_HAS_EXTRA_STATE): state beyond FmuData that the
 * model keeps in c->extra (e.g. the plant's transport-delay history), saved in FMU states. */
FmuStatus model_extra_create(FmuInstance *c);  /* at instantiation; may allocate via fmu_calloc into c->extra */
void model_extra_reset(FmuInstance *c);         /* reset and instantiation: back to empty */
void model_extra_free(FmuInstance *c);          /* freeing the instance */
size_t model_extra_size(const FmuInstance *c);  /* bytes of its serialization */
void model_extra_write(const FmuInstance *c, char *buf);
/* validate and load; on failure return FMU_STATUS_ERROR after fmu_error() and leave the model's data unchanged.
 * The layer calls it on a scratch instance (extra from model_extra_create + model_extra_reset, d = the
 * candidate state, so c->d is the state being restored) and, once everything passed, moves the scratch's
 * extra pointer into the live instance: the extra data must not point back to its instance. */
FmuStatus model_extra_read(FmuInstance *c, const char *buf, size_t size);

/* ---- services of the layer ----------------------------------------------- */
/* The standard categories, plus logNonFinite: the error of a step or evaluation whose result was NaN or
 * infinite (an importer can tell a diverging model from a refused call by the category alone). */
enum { FMU_LOG_EVENTS = 1, FMU_LOG_WARNING = 2, FMU_LOG_DISCARD = 4, FMU_LOG_ERROR = 8,
       FMU_LOG_FATAL = 16, FMU_LOG_NON_FINITE = 32, FMU_LOG_ALL = 63 };
/* Errors and warnings always reach the logger; events only with debug logging on. */
void fmu_log(const FmuInstance *c, FmuStatus status, unsigned category, const char *fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 4, 5)))
#endif
    ;
/* Log an error, move the instance to the error state, return FMU_STATUS_ERROR. */
FmuStatus fmu_error(FmuInstance *c, const char *fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* The same, logged under `category` (FMU_LOG_NON_FINITE for a non-finite result). */
FmuStatus fmu_error_as(FmuInstance *c, unsigned category, const char *fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 3, 4)))
#endif
    ;
int fmu_log_category(const char *name);   /* bit of a category name, 0 if unknown */

/* Outputs and state derivatives brought up to date (lazy: only when inputs,
 * states or time changed since the last evaluation). Guarantees finiteness: in
 * initialization mode the parameters pass model_check first; a non-finite result is
 * discarded (the previous values stay) and FMU_STATUS_ERROR names the variable. */
FmuStatus fmu_update(FmuInstance *c);
void fmu_get_states(const FmuInstance *c, double *x);
void fmu_set_states(FmuInstance *c, const double *x);

/* CS: integrate from the current time by h with classical RK4 sub-steps (fn: the calling function). */
FmuStatus fmu_do_step(FmuInstance *c, const char *fn, double tc, double h);

/* FMU state snapshots: a snapshot is its own serialization (one byte blob). */
size_t fmu_snapshot_size(const FmuInstance *c);
void fmu_snapshot_write(const FmuInstance *c, char *buf);
/* Validate everything (header, integrity hash, every value, model invariants, extra state)
 * on a scratch instance first; load into c only if all passed, else FMU_STATUS_ERROR and c unchanged
 * apart from its error state. fmu_snapshot_check: the same validation, never loading. */
FmuStatus fmu_snapshot_read(FmuInstance *c, const char *buf, size_t size);
FmuStatus fmu_snapshot_check(FmuInstance *c, const char *buf, size_t size);
/* Recompute the integrity hash of a snapshot of `size` bytes (the fuzzer uses it to get
 * altered contents past the hash, to the value checks). */
void fmu_snapshot_seal(char *buf, size_t size);

/* Float-to-int conversion without undefined behaviour: Integer/Boolean variables hold validated
 * integers (setters, FMU states), so this only guards: NaN -> 0, beyond int -> INT_MIN/INT_MAX. */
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
