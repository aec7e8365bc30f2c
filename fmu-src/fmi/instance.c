/* Core: instantiation, the call-sequence state machine and its transitions, for both fronts. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "api.h"
#include "extra.h"

const char *fmu_mode_name(const FmuInstance *c, int mode)
{
    switch (mode) {
    case FMU_INSTANTIATED: return "instantiated";
    case FMU_INIT: return "initializationMode";
    case FMU_STEP_DONE: return c->fmi_version >= 3 ? "stepMode" : "stepComplete";
    case FMU_EVENT: return "eventMode";
    case FMU_CONT: return "continuousTimeMode";
    case FMU_TERMINATED: return "terminated";
    case FMU_ERROR: return "error";
    default: return "fatal";
    }
}

FmuStatus fmu_illegal(FmuInstance *c, const char *fn, int iface)
{
    if (c->d.mode == FMU_FATAL) return FMU_STATUS_FATAL;
    if (iface == FMU_ONLY_CS && c->type != FMU_CO_SIMULATION)
        return fmu_error(c, "%s: only available for Co-Simulation, not in a Model Exchange instance", fn);
    if (iface == FMU_ONLY_ME && c->type != FMU_MODEL_EXCHANGE)
        return fmu_error(c, "%s: only available for Model Exchange, not in a Co-Simulation instance", fn);
    return fmu_error(c, "%s: illegal call sequence: not allowed in state %s", fn, fmu_mode_name(c, c->d.mode));
}

FmuStatus fmu_not_provided(FmuInstance *c, const char *fn, const char *why)
{
    return fmu_error(c, "%s: not provided (%s)", fn, why);
}

FmuInstance *fmu_enter(void *instance, const char *fn, int allowed, int iface, FmuStatus *refused)
{
    FmuInstance *c = instance;
    *refused = FMU_STATUS_ERROR;
    if (!c || c->magic != FMU_MAGIC) return NULL;
    if (!(c->d.mode & allowed) || (iface == FMU_ONLY_CS && c->type != FMU_CO_SIMULATION) ||
        (iface == FMU_ONLY_ME && c->type != FMU_MODEL_EXCHANGE)) {
        *refused = fmu_illegal(c, fn, iface);
        return NULL;
    }
    return c;
}

static void load_start_values(FmuInstance *c)
{
    memset(&c->d, 0, sizeof c->d);
    for (int i = 0; i < FMU_NVARS; i++) c->d.v[i] = fmu_variables[i].start;
    c->d.mode = FMU_INSTANTIATED;
    extra_reset(c);
}

FmuInstance *fmu_instantiate(int fmi_version, const char *fn, const char *name, int type, const char *token,
                             const FmuCallbacks *cb, bool logging_on)
{
    if (!cb || !cb->allocateMemory || !cb->freeMemory) return NULL;
    FmuInstance tmp;                                   /* for logging before allocation */
    memset(&tmp, 0, sizeof tmp);
    tmp.cb = *cb;
    tmp.fmi_version = fmi_version;
    tmp.name = (char *)(name ? name : "?");
    char guid[FMU_GUID_LEN];
    fmu_guid(guid);
    if (!name || !*name) {
        fmu_error(&tmp, "%s: instanceName must be a non-empty string", fn);
        return NULL;
    }
    if (type != FMU_CO_SIMULATION && type != FMU_MODEL_EXCHANGE) {
        fmu_error(&tmp, "%s: unknown fmuType %d", fn, type);
        return NULL;
    }
    if (!token || strcmp(token, guid) != 0) {
        fmu_error(&tmp, "%s: %s %s does not match this binary (%s)", fn,
                  fmi_version >= 3 ? "instantiationToken" : "GUID", token ? token : "NULL", guid);
        return NULL;
    }
    FmuInstance *c = cb->allocateMemory(1, sizeof *c);
    char *copy = cb->allocateMemory(strlen(name) + 1, 1);
    if (!c || !copy) {
        if (c) cb->freeMemory(c);
        if (copy) cb->freeMemory(copy);
        fmu_error(&tmp, "%s: out of memory", fn);
        return NULL;
    }
    memset(c, 0, sizeof *c);
    strcpy(copy, name);
    c->magic = FMU_MAGIC;
    c->cb = *cb;
    c->fmi_version = fmi_version;
    c->name = copy;
    c->type = (FmuInterface)type;
    c->logging_on = logging_on;
    c->categories = FMU_LOG_ALL;
    if (extra_create(c) != FMU_STATUS_OK) {
        fmu_error(&tmp, "%s: the model's extra state could not be created", fn);
        extra_free(c);
        cb->freeMemory(copy);
        cb->freeMemory(c);
        return NULL;
    }
    load_start_values(c);
    fmu_log(c, FMU_STATUS_OK, FMU_LOG_EVENTS, "%s: %s instance of %s", fn,
            type == FMU_CO_SIMULATION ? "Co-Simulation" : "Model Exchange", MODEL_IDENTIFIER);
    return c;
}

void fmu_free_instance(void *instance)
{
    FmuInstance *c = instance;
    if (!c || c->magic != FMU_MAGIC) return;
    void (*release)(void *) = c->cb.freeMemory;
    extra_free(c);
    c->magic = 0;
    release(c->name);
    release(c);
}

FmuStatus fmu_set_debug_logging(FmuInstance *c, const char *fn, bool on, size_t n, const char *const names[])
{
    if (n > 0 && !names) return fmu_error(c, "%s: categories is NULL but nCategories = %zu", fn, n);
    unsigned mask = n == 0 ? FMU_LOG_ALL : 0;
    for (size_t i = 0; i < n; i++) {
        int bit = fmu_log_category(names[i]);
        if (!bit) return fmu_error(c, "%s: unknown log category \"%s\"", fn, names[i] ? names[i] : "NULL");
        mask |= (unsigned)bit;
    }
    c->logging_on = on;
    c->categories = mask;
    return FMU_STATUS_OK;
}

FmuStatus fmu_setup(FmuInstance *c, const char *fn, double start, bool stop_defined, double stop)
{
    if (!isfinite(start)) return fmu_error(c, "%s: startTime = %g is not finite", fn, start);
    if (stop_defined && (!isfinite(stop) || stop < start))
        return fmu_error(c, "%s: stopTime = %g must be finite and >= startTime = %g", fn, stop, start);
    c->d.time = start;
    c->d.stop_defined = stop_defined;
    c->d.stop_time = stop_defined ? stop : 0.0;      /* an undefined stopTime may be garbage */
    c->d.outputs_valid = false;
    return FMU_STATUS_OK;
}

FmuStatus fmu_enter_init(FmuInstance *c, const char *fn)
{
    c->d.mode = FMU_INIT;
    c->d.outputs_valid = false;
    fmu_log(c, FMU_STATUS_OK, FMU_LOG_EVENTS, "%s: initialization mode at t = %.17g", fn, c->d.time);
    return FMU_STATUS_OK;
}

FmuStatus fmu_exit_init(FmuInstance *c, const char *fn)
{
    if (model_check(c) != FMU_STATUS_OK) {
        if (c->d.mode != FMU_ERROR) return fmu_error(c, "%s: invalid parameters", fn);
        return FMU_STATUS_ERROR;
    }
    model_initialize(c);
    c->d.outputs_valid = false;
    if (fmu_update(c) != FMU_STATUS_OK) return FMU_STATUS_ERROR;
    const bool cs = c->type == FMU_CO_SIMULATION;
    c->d.mode = cs ? FMU_STEP_DONE : FMU_EVENT;
    fmu_log(c, FMU_STATUS_OK, FMU_LOG_EVENTS, "%s: parameters accepted, %s", fn,
            cs ? "ready to step" : "event mode");
    return FMU_STATUS_OK;
}

FmuStatus fmu_terminate(FmuInstance *c, const char *fn)
{
    c->d.mode = FMU_TERMINATED;
    fmu_log(c, FMU_STATUS_OK, FMU_LOG_EVENTS, "%s: terminated at t = %.17g", fn, c->d.time);
    return FMU_STATUS_OK;
}

FmuStatus fmu_reset(FmuInstance *c, const char *fn)
{
    load_start_values(c);
    fmu_log(c, FMU_STATUS_OK, FMU_LOG_EVENTS, "%s: back to the start values", fn);
    return FMU_STATUS_OK;
}
