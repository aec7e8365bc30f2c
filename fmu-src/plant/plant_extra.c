/* Extra-state hooks (fmu.h, MODEL_HAS_EXTRA_STATE) of the plant: its dead-time history. */
#include <math.h>
#include "plant.h"

fmi2Status model_extra_create(FmuInstance *c)
{
    PlantExtra *e = fmu_calloc(c, 1, sizeof *e);
    c->extra = e;
    if (!e) return fmi2Error;
    delay_init(&e->delay, c->cb.allocateMemory, c->cb.freeMemory);
    return fmi2OK;
}

void model_extra_reset(FmuInstance *c) { delay_clear(plant_delay(c)); }

void model_extra_free(FmuInstance *c)
{
    if (!c->extra) return;
    delay_free(plant_delay(c));
    fmu_free(c, c->extra);
    c->extra = NULL;
}

size_t model_extra_size(const FmuInstance *c) { return delay_bytes(plant_delay_const(c)); }

void model_extra_write(const FmuInstance *c, char *buf) { delay_write(plant_delay_const(c), buf); }

/* Besides delay_read's checks (size, sample count, finite, strictly increasing times):
 * outside the error state no sample lies after the state's time. */
fmi2Status model_extra_read(FmuInstance *c, const char *buf, size_t size)
{
    DelayLine probe;
    delay_init(&probe, c->cb.allocateMemory, c->cb.freeMemory);
    int ok = delay_read(&probe, buf, size);
    const double last = delay_last_time(&probe);
    delay_free(&probe);
    if (!ok) return fmu_error(c, "FMU state: malformed dead-time history");
    if (c->d.mode != FMU_ERROR && last > c->d.time + 1e-9 * (1.0 + fabs(c->d.time)))
        return fmu_error(c, "FMU state: dead-time history reaches t = %.17g, after the state's time %.17g", last,
                         c->d.time);
    if (!delay_read(plant_delay(c), buf, size)) return fmu_error(c, "FMU state: dead-time history: out of memory");
    return fmi2OK;
}
