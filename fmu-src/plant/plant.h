/* The plant's extra state beyond the variable table: the transport-delay
 * history of the flow (dead_time), kept in c->extra through the layer's hooks. */
#ifndef PLANT_H
#define PLANT_H

#include "fmu.h"
#include "delay.h"

typedef struct { DelayLine delay; } PlantExtra;

static inline DelayLine *plant_delay(FmuInstance *c) { return &((PlantExtra *)c->extra)->delay; }
static inline const DelayLine *plant_delay_const(const FmuInstance *c)
{
    return &((const PlantExtra *)c->extra)->delay;
}

#endif
