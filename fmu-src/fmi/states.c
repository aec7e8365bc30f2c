/* Core: FMU state objects for both fronts. An object is { size, bytes }, the bytes being the snapshot
 * (snapshot.c), which is its own serialization. */
#include <string.h>
#include "api.h"

typedef struct { size_t size; char bytes[]; } Snapshot;

static Snapshot *snapshot_alloc(FmuInstance *c, size_t size)
{
    Snapshot *s = fmu_calloc(c, 1, sizeof(Snapshot) + size);
    if (s) s->size = size;
    return s;
}

FmuStatus fmu_state_get(FmuInstance *c, const char *fn, void **state)
{
    if (!state) return fmu_error(c, "%s: FMUstate is NULL", fn);
    size_t size = fmu_snapshot_size(c);
    Snapshot *s = *state;
    if (!s || s->size != size) {                 /* reuse a state of the right size */
        Snapshot *fresh = snapshot_alloc(c, size);
        if (!fresh) return fmu_error(c, "%s: out of memory", fn);
        fmu_free(c, s);
        s = fresh;
    }
    fmu_snapshot_write(c, s->bytes);
    *state = s;
    return FMU_STATUS_OK;
}

FmuStatus fmu_state_set(FmuInstance *c, const char *fn, const void *state)
{
    const Snapshot *s = state;
    if (!s) return fmu_error(c, "%s: FMUstate is NULL", fn);
    return fmu_snapshot_read(c, s->bytes, s->size);
}

FmuStatus fmu_state_free(FmuInstance *c, const char *fn, void **state)
{
    if (!state) return fmu_error(c, "%s: FMUstate is NULL", fn);
    fmu_free(c, *state);
    *state = NULL;
    return FMU_STATUS_OK;
}

FmuStatus fmu_state_size(FmuInstance *c, const char *fn, const void *state, size_t *size)
{
    const Snapshot *s = state;
    if (!s || !size) return fmu_error(c, "%s: NULL argument", fn);
    *size = s->size;
    return FMU_STATUS_OK;
}

FmuStatus fmu_state_serialize(FmuInstance *c, const char *fn, const void *state, char *buf, size_t size)
{
    const Snapshot *s = state;
    if (!s || !buf) return fmu_error(c, "%s: NULL argument", fn);
    if (size < s->size) return fmu_error(c, "%s: buffer of %zu bytes, %zu needed", fn, size, s->size);
    memcpy(buf, s->bytes, s->size);
    return FMU_STATUS_OK;
}

FmuStatus fmu_state_deserialize(FmuInstance *c, const char *fn, const char *buf, size_t size, void **state)
{
    if (!buf || !state) return fmu_error(c, "%s: NULL argument", fn);
    /* every check of setting the state, without loading (the instance stays unchanged) */
    if (fmu_snapshot_check(c, buf, size) != FMU_STATUS_OK)
        return fmu_error(c, "%s: the serialized state is invalid", fn);
    Snapshot *s = snapshot_alloc(c, size);
    if (!s) return fmu_error(c, "%s: out of memory", fn);
    memcpy(s->bytes, buf, size);
    *state = s;                                  /* output only: a new state */
    return FMU_STATUS_OK;
}
