/* The plant's extra state beyond the variable table: the dead-time history of the
 * flow (dead_time) and the plug-flow history of the pipe (pipe_volume, pipe.h), kept in
 * c->extra through the layer's hooks. */
#ifndef PLANT_H
#define PLANT_H

#include "fmu.h"
#include "delay.h"
#include "pipe.h"

typedef struct { DelayLine delay; PipeLine pipe; } PlantExtra;

static inline DelayLine *plant_delay(FmuInstance *c) { return &((PlantExtra *)c->extra)->delay; }
static inline const DelayLine *plant_delay_const(const FmuInstance *c)
{
    return &((const PlantExtra *)c->extra)->delay;
}

static inline PipeLine *plant_pipe(FmuInstance *c) { return &((PlantExtra *)c->extra)->pipe; }
static inline const PipeLine *plant_pipe_const(const FmuInstance *c)
{
    return &((const PlantExtra *)c->extra)->pipe;
}

#endif
