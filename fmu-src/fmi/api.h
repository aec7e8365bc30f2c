/* Internal to the FMI function files: entry checks of every fmi2 function. */
#ifndef FMU_API_H
#define FMU_API_H

#include "fmu.h"

enum { FMU_ANY, FMU_ONLY_CS, FMU_ONLY_ME };

/* Logs why the call is refused, moves to the error state, returns fmi2Error. */
fmi2Status fmu_illegal(FmuInstance *c, const char *fn, int iface);

/* Start of every fmi2 function taking an instance: NULL/freed instance, the
 * interface type, and the call-sequence state are checked here. */
#define FMU_BEGIN(fn, allowed, iface)                                                       \
    FmuInstance *c = (FmuInstance *)comp;                                                   \
    if (!c || c->magic != FMU_MAGIC) return fmi2Error;                                      \
    if (!(c->d.mode & (allowed)) ||                                                         \
        ((iface) == FMU_ONLY_CS && c->type != fmi2CoSimulation) ||                          \
        ((iface) == FMU_ONLY_ME && c->type != fmi2ModelExchange))                           \
        return fmu_illegal(c, fn, (iface))

#endif
