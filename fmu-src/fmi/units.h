/* Unit declarations (X-macro), read by the modelDescription.xml generator only.
 * A model's config.h may define MODEL_UNITS(U, DU) with
 *   U (name, kg, m, s, A, K, mol, cd, rad, factor, offset)  a unit: value in SI = factor * value + offset,
 *                                                          SI = kg^kg m^m s^s A^A K^K mol^mol cd^cd rad^rad
 *   DU(unit, name, factor, offset)                         a display unit of `unit`:
 *                                                          display value = factor * value + offset
 * (FMI 2.0 section 2.2.2: <Unit><BaseUnit/><DisplayUnit/></Unit>). The generator writes the units
 * that variables use and fails the build on a variable unit that is declared nowhere. */
#ifndef FMU_UNITS_H
#define FMU_UNITS_H

#include "config.h"

/* dimensionless and time units every model may use */
#define FMU_COMMON_UNITS(U, DU) \
    U("1", 0, 0, 0, 0, 0, 0, 0, 0, 1.0, 0.0) \
    U("s", 0, 0, 1, 0, 0, 0, 0, 0, 1.0, 0.0) \
    DU("s", "ms", 1000.0, 0.0) \
    DU("s", "min", 1.0 / 60.0, 0.0) \
    U("1/s", 0, 0, -1, 0, 0, 0, 0, 0, 1.0, 0.0) \
    U("1/s2", 0, 0, -2, 0, 0, 0, 0, 0, 1.0, 0.0) \
    U("1/s3", 0, 0, -3, 0, 0, 0, 0, 0, 1.0, 0.0)

#ifndef MODEL_UNITS
#define MODEL_UNITS(U, DU)
#endif

#define FMU_ALL_UNITS(U, DU) FMU_COMMON_UNITS(U, DU) MODEL_UNITS(U, DU)

#endif
