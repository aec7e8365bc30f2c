/* Internal to the layer: calls of the optional extra-state hooks of fmu.h
 * (MODEL_HAS_EXTRA_STATE), no-ops for a model without extra state. */
#ifndef FMU_EXTRA_H
#define FMU_EXTRA_H

#include "fmu.h"

#ifdef MODEL_HAS_EXTRA_STATE
static inline FmuStatus extra_create(FmuInstance *c) { return model_extra_create(c); }
static inline void extra_reset(FmuInstance *c) { model_extra_reset(c); }
static inline void extra_free(FmuInstance *c) { model_extra_free(c); }
static inline size_t extra_size(const FmuInstance *c) { return model_extra_size(c); }
static inline void extra_write(const FmuInstance *c, char *buf) { model_extra_write(c, buf); }
static inline FmuStatus extra_read(FmuInstance *c, const char *buf, size_t size)
{
    return model_extra_read(c, buf, size);
}
#else
static inline FmuStatus extra_create(FmuInstance *c) { c->extra = NULL; return FMU_STATUS_OK; }
static inline void extra_reset(FmuInstance *c) { (void)c; }
static inline void extra_free(FmuInstance *c) { c->extra = NULL; }
static inline size_t extra_size(const FmuInstance *c) { (void)c; return 0; }
static inline void extra_write(const FmuInstance *c, char *buf) { (void)c; (void)buf; }
static inline FmuStatus extra_read(FmuInstance *c, const char *buf, size_t size)
{
    (void)buf;
    return size == 0 ? FMU_STATUS_OK : fmu_error(c, "FMU state: %zu bytes of extra state, the model has none", size);
}
#endif

#endif
