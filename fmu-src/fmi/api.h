/* The core's operations for the fronts (fmi2_*.c, fmi3_*.c): every FMI function is a thin call of one
 * of these. Each operation takes `fn`, the name of the calling FMI function, for its messages; every
 * refusal is logged and returns FMU_STATUS_ERROR (the instance moves to the error state). */
#ifndef FMU_API_H
#define FMU_API_H

#include "fmu.h"

enum { FMU_ANY, FMU_ONLY_CS, FMU_ONLY_ME };

/* State masks shared by the fronts. */
#define FMU_READABLE (FMU_INIT | FMU_STEP_DONE | FMU_EVENT | FMU_CONT | FMU_TERMINATED | FMU_ERROR)
#define FMU_WRITABLE (FMU_INSTANTIATED | FMU_INIT | FMU_STEP_DONE | FMU_EVENT | FMU_CONT)
#define FMU_STATE_MODES (FMU_INSTANTIATED | FMU_READABLE)
#define FMU_ME_READABLE (FMU_INIT | FMU_EVENT | FMU_CONT | FMU_TERMINATED | FMU_ERROR)
#define FMU_RUNNING (FMU_STEP_DONE | FMU_EVENT | FMU_CONT)

/* Entry check of every FMI function taking an instance: NULL or freed instance (NULL, status
 * FMU_STATUS_ERROR, nothing logged: there is nowhere to log), interface type and call-sequence state
 * (NULL after logging why, status Error, or Fatal in the fatal state). Otherwise the instance. */
FmuInstance *fmu_enter(void *instance, const char *fn, int allowed, int iface, FmuStatus *refused);

/* Start of a front function with the instance argument `inst`: c is the checked instance, or the
 * function returns the refusal as STATUS, the front's status type. */
#define FMU_BEGIN(STATUS, inst, fn, allowed, iface)                                             \
    FmuStatus fmu_refused_;                                                                 \
    FmuInstance *c = fmu_enter(inst, fn, allowed, iface, &fmu_refused_);                    \
    if (!c) return (STATUS)fmu_refused_

/* ---- instance (instance.c) ---------------------------------------------------------------------- */
/* A new instance in state instantiated, or NULL after logging why through cb (an empty name, an
 * unknown interface, a token that is not this binary's GUID, no memory). */
FmuInstance *fmu_instantiate(int fmi_version, const char *fn, const char *name, int type, const char *token,
                             const FmuCallbacks *cb, bool logging_on);
void fmu_free_instance(void *instance);
FmuStatus fmu_set_debug_logging(FmuInstance *c, const char *fn, bool on, size_t n, const char *const names[]);
/* start/stop time (FMI 2.0 fmi2SetupExperiment, FMI 3.0 part of fmi3EnterInitializationMode) */
FmuStatus fmu_setup(FmuInstance *c, const char *fn, double start, bool stop_defined, double stop);
FmuStatus fmu_enter_init(FmuInstance *c, const char *fn);
FmuStatus fmu_exit_init(FmuInstance *c, const char *fn);     /* CS: step mode, ME: event mode */
FmuStatus fmu_terminate(FmuInstance *c, const char *fn);
FmuStatus fmu_reset(FmuInstance *c, const char *fn);
const char *fmu_mode_name(const FmuInstance *c, int mode);   /* the standard's name */
FmuStatus fmu_illegal(FmuInstance *c, const char *fn, int iface);
FmuStatus fmu_not_provided(FmuInstance *c, const char *fn, const char *why);

/* ---- variable access (access.c) ------------------------------------------------------------------ */
/* element type of the importer's value array */
typedef enum { FMU_ELEM_DOUBLE, FMU_ELEM_INT, FMU_ELEM_BOOL } FmuElement;   /* double, int (32 bit), bool */
FmuStatus fmu_get(FmuInstance *c, const char *fn, const uint32_t vr[], size_t nvr, void *values, FmuType type,
                  FmuElement elem);
FmuStatus fmu_set(FmuInstance *c, const char *fn, const uint32_t vr[], size_t nvr, const void *values,
                  FmuType type, FmuElement elem);
/* a type the model has no variable of (String, Float32, ...): only empty requests succeed */
FmuStatus fmu_no_variables(FmuInstance *c, const char *fn, const char *type_name, const uint32_t vr[],
                           size_t nvr);

/* ---- Co-Simulation and Model Exchange (modes.c) -------------------------------------------------- */
FmuStatus fmu_cs_step(FmuInstance *c, const char *fn, double tc, double h);
FmuStatus fmu_me_completed_step(FmuInstance *c, const char *fn);
FmuStatus fmu_me_set_time(FmuInstance *c, const char *fn, double t);
FmuStatus fmu_me_set_states(FmuInstance *c, const char *fn, const double x[], size_t nx);
FmuStatus fmu_me_get_states(FmuInstance *c, const char *fn, double x[], size_t nx);
FmuStatus fmu_me_get_derivatives(FmuInstance *c, const char *fn, double dx[], size_t nx);
FmuStatus fmu_me_get_nominals(FmuInstance *c, const char *fn, double x[], size_t nx);
FmuStatus fmu_me_get_event_indicators(FmuInstance *c, const char *fn, size_t ni);

/* ---- FMU states (states.c): opaque objects, each its own serialization ------------------------------- */
FmuStatus fmu_state_get(FmuInstance *c, const char *fn, void **state);
FmuStatus fmu_state_set(FmuInstance *c, const char *fn, const void *state);
FmuStatus fmu_state_free(FmuInstance *c, const char *fn, void **state);
FmuStatus fmu_state_size(FmuInstance *c, const char *fn, const void *state, size_t *size);
FmuStatus fmu_state_serialize(FmuInstance *c, const char *fn, const void *state, char *buf, size_t size);
FmuStatus fmu_state_deserialize(FmuInstance *c, const char *fn, const char *buf, size_t size, void **state);

#endif
