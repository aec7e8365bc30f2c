/* Extra-state hooks (fmu.h, MODEL_HAS_EXTRA_STATE) of the plant: its dead-time history and, with
 * pipe_volume > 0, the plug-flow history of the pipe after it (without a pipe volume the serialization is
 * the dead-time history alone, byte for byte as before the pipe existed). */
#include <math.h>
#include "plant.h"

#define PIPE_VOLUME(c) ((c)->d.v[VR_pipe_volume])

fmi2Status model_extra_create(FmuInstance *c)
{
    PlantExtra *e = fmu_calloc(c, 1, sizeof *e);
    c->extra = e;
    if (!e) return fmi2Error;
    delay_init(&e->delay, c->cb.allocateMemory, c->cb.freeMemory);
    pipe_init(&e->pipe, c->cb.allocateMemory, c->cb.freeMemory);
    return fmi2OK;
}

void model_extra_reset(FmuInstance *c)
{
    delay_clear(plant_delay(c));
    pipe_clear(plant_pipe(c));
}

void model_extra_free(FmuInstance *c)
{
    if (!c->extra) return;
    delay_free(plant_delay(c));
    pipe_free(plant_pipe(c));
    fmu_free(c, c->extra);
    c->extra = NULL;
}

size_t model_extra_size(const FmuInstance *c)
{
    return delay_bytes(plant_delay_const(c)) + (PIPE_VOLUME(c) > 0.0 ? pipe_bytes(plant_pipe_const(c)) : 0);
}

void model_extra_write(const FmuInstance *c, char *buf)
{
    delay_write(plant_delay_const(c), buf);
    if (PIPE_VOLUME(c) > 0.0) pipe_write(plant_pipe_const(c), buf + delay_bytes(plant_delay_const(c)));
}

/* Besides delay_read's checks (size, sample count, finite, strictly increasing times) and pipe_read's
 * (the same for both pipe lines, equal volumes, departures in order): outside the error state nothing
 * lies after the state's time (in the error state a failed step may have recorded beyond it). */
fmi2Status model_extra_read(FmuInstance *c, const char *buf, size_t size)
{
    const bool pipe = PIPE_VOLUME(c) > 0.0;
    const size_t dead = pipe ? history_blob_size(buf, size) : size;
    const double latest = c->d.mode == FMU_ERROR ? INFINITY : c->d.time + 1e-9 * (1.0 + fabs(c->d.time));
    DelayLine probe;
    delay_init(&probe, c->cb.allocateMemory, c->cb.freeMemory);
    int ok = (!pipe || dead > 0) && delay_read(&probe, buf, dead);
    const double last = delay_last_time(&probe);
    delay_free(&probe);
    if (!ok) return fmu_error(c, "FMU state: malformed dead-time history");
    if (last > latest)
        return fmu_error(c, "FMU state: dead-time history reaches t = %.17g, after the state's time %.17g", last,
                         c->d.time);
    if (pipe) {
        const char *why = pipe_read(plant_pipe(c), buf + dead, size - dead, PIPE_VOLUME(c), latest);
        if (why) return fmu_error(c, "FMU state: pipe_volume history: %s", why);
    }
    if (!delay_read(plant_delay(c), buf, dead)) return fmu_error(c, "FMU state: dead-time history: out of memory");
    return fmi2OK;
}
