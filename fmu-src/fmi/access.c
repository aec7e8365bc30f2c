/* Core: variable access for both fronts. Values are kept as doubles (v[]); the importer's arrays are
 * double (Real/Float64), int (FMI 2.0 Integer and Boolean, FMI 3.0 Int32) or bool (FMI 3.0 Boolean). */
#include <math.h>
#include <stdbool.h>
#include "api.h"

static const char *type_name(const FmuInstance *c, FmuType t)
{
    if (c->fmi_version >= 3) return t == FMU_REAL ? "Float64" : t == FMU_INTEGER ? "Int32" : "Boolean";
    return t == FMU_REAL ? "Real" : t == FMU_INTEGER ? "Integer" : "Boolean";
}

static double load(const void *values, size_t i, FmuElement elem)
{
    switch (elem) {
    case FMU_ELEM_DOUBLE: return ((const double *)values)[i];
    case FMU_ELEM_INT: return (double)((const int *)values)[i];
    default: return ((const bool *)values)[i] ? 1.0 : 0.0;
    }
}

static void store(void *values, size_t i, double x, FmuElement elem)
{
    switch (elem) {
    case FMU_ELEM_DOUBLE: ((double *)values)[i] = x; break;
    case FMU_ELEM_INT: ((int *)values)[i] = (int)x; break;   /* validated integral and within int */
    default: ((bool *)values)[i] = x != 0.0;
    }
}

static FmuStatus check_refs(FmuInstance *c, const char *fn, const uint32_t vr[], size_t nvr, const void *values,
                            FmuType type)
{
    if (nvr > 0 && (!vr || !values)) return fmu_error(c, "%s: NULL array for %zu values", fn, nvr);
    for (size_t i = 0; i < nvr; i++)
        if (!(vr[i] == FMU_VR_TIME && c->fmi_version >= 3 && type == FMU_REAL) &&
            (vr[i] >= FMU_NVARS || fmu_variables[vr[i]].type != type))
            return fmu_error(c, "%s: no %s variable has value reference %u", fn, type_name(c, type),
                             (unsigned)vr[i]);
    return FMU_STATUS_OK;
}

FmuStatus fmu_get(FmuInstance *c, const char *fn, const uint32_t vr[], size_t nvr, void *values, FmuType type,
                  FmuElement elem)
{
    if (check_refs(c, fn, vr, nvr, values, type) != FMU_STATUS_OK) return FMU_STATUS_ERROR;
    bool calculated = false;                      /* only calculated variables need an evaluation */
    for (size_t i = 0; i < nvr; i++) calculated |= vr[i] < FMU_NVARS && fmu_variables[vr[i]].initial == FMU_CALCULATED;
    if (calculated && c->d.mode != FMU_ERROR && c->d.mode != FMU_TERMINATED && fmu_update(c) != FMU_STATUS_OK)
        return FMU_STATUS_ERROR;
    for (size_t i = 0; i < nvr; i++) {            /* guaranteed: finite, and integers within int */
        const bool time = vr[i] == FMU_VR_TIME;
        const double x = time ? c->d.time : c->d.v[vr[i]];
        if (!isfinite(x) || (type != FMU_REAL && !(x >= -2147483648.0 && x <= 2147483647.0)))
            return fmu_error(c, "%s: %s = %g cannot be returned (not finite or beyond the type's range)", fn,
                             time ? "time" : fmu_variables[vr[i]].name, x);
        store(values, i, x, elem);
    }
    return FMU_STATUS_OK;
}

/* May this variable be set now? (FMI 2.0 sections 3.2.3 / 4.2.4, FMI 3.0 section 2.2.4) */
static bool settable(const FmuInstance *c, const FmuVariable *var)
{
    if (var->initial == FMU_CALCULATED) return false;
    if (c->d.mode & (FMU_INSTANTIATED | FMU_INIT)) return true;   /* parameters, inputs, start values */
    return var->causality == FMU_INPUT;                            /* afterwards inputs only */
}

FmuStatus fmu_set(FmuInstance *c, const char *fn, const uint32_t vr[], size_t nvr, const void *values,
                  FmuType type, FmuElement elem)
{
    if (check_refs(c, fn, vr, nvr, values, type) != FMU_STATUS_OK) return FMU_STATUS_ERROR;
    /* validate everything first, so a refused call changes nothing */
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == FMU_VR_TIME)
            return fmu_error(c, "%s: time is the independent variable: it cannot be set", fn);
        const FmuVariable *var = &fmu_variables[vr[i]];
        const double x = load(values, i, elem);
        if (!settable(c, var))
            return fmu_error(c, "%s: %s cannot be set in state %s", fn, var->name, fmu_mode_name(c, c->d.mode));
        if (!isfinite(x)) return fmu_error(c, "%s: %s = %g is not a finite number", fn, var->name, x);
        if (type != FMU_BOOLEAN && (x < var->min || x > var->max))
            return fmu_error(c, "%s: %s = %.17g is outside its range [%g, %g]", fn, var->name, x, var->min,
                             var->max);
    }
    for (size_t i = 0; i < nvr; i++) {
        double x = load(values, i, elem);
        if (type == FMU_BOOLEAN) x = x != 0.0;
        if (c->d.v[vr[i]] != x) {                 /* an unchanged value keeps the outputs valid */
            c->d.v[vr[i]] = x;
            c->d.outputs_valid = false;
        }
    }
    return FMU_STATUS_OK;
}

FmuStatus fmu_no_variables(FmuInstance *c, const char *fn, const char *type_name, const uint32_t vr[],
                           size_t nvr)
{
    if (nvr > 0)
        return fmu_error(c, "%s: no %s variable has value reference %u", fn, type_name, vr ? (unsigned)vr[0] : 0u);
    return FMU_STATUS_OK;
}
