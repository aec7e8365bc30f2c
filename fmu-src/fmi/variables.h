/* One declaration of a model's variables (X-macro), expanded here into
 * - the value-reference enum  VR_<id>  (value reference = position in the table),
 * - the variable table        fmu_variables[] that the FMI layer and the
 *                             modelDescription.xml generator both read,
 * - the state table           fmu_states[] (state VR, derivative VR).
 *
 * A model's config.h defines MODEL_VARIABLES(P, IP, BP, IN, OUT, ST, DER) with
 *   P  (id, start, min, max, unit, description)        Real parameter, fixed
 *   IP (id, start, min, max, description)              Integer parameter, fixed
 *   BP (id, start, description)                        Boolean parameter, fixed
 *   IN (id, start, min, max, unit, description)        Real continuous input
 *   OUT(id, unit, description, deps)                   Real continuous output (calculated)
 *   ST (id, causality, start, unit, description)       continuous state (local or output, initial exact)
 *   DER(state, unit, description, deps)                derivative of `state`, id der_<state>
 * deps: space-separated variable names the unknown depends on ("" = none, NULL = all).
 */
#ifndef FMU_VARIABLES_H
#define FMU_VARIABLES_H

#include "config.h"

typedef enum { FMU_REAL, FMU_INTEGER, FMU_BOOLEAN } FmuType;
typedef enum { FMU_PARAMETER, FMU_INPUT, FMU_OUTPUT, FMU_LOCAL } FmuCausality;
typedef enum { FMU_FIXED, FMU_CONTINUOUS } FmuVariability;
typedef enum { FMU_EXACT, FMU_CALCULATED } FmuInitial;

typedef struct {
    const char *name;        /* name in modelDescription.xml */
    FmuType type;
    FmuCausality causality;
    FmuVariability variability;
    FmuInitial initial;
    double start, min, max;  /* min/max are checked on every fmi2Set* */
    const char *unit;        /* NULL for Integer/Boolean */
    const char *description;
    int derivative_of;       /* VR of the state this is the derivative of, or -1 */
    const char *deps;        /* ModelStructure dependencies (names), NULL = depends on all */
} FmuVariable;

#define FMU_VERSION "0.1.0"
#define FMU_INF 1.0e300      /* "no limit" in the table; not written to the XML */

/* Variables every model gets from the shared layer. */
#define FMU_COMMON_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    P(solver_step, MODEL_SOLVER_STEP, 1e-9, 10.0, "s", \
      "Maximal internal step of the fixed-step RK4 solver used in Co-Simulation")

#define FMU_ALL_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    FMU_COMMON_VARIABLES(P, IP, BP, IN, OUT, ST, DER) \
    MODEL_VARIABLES(P, IP, BP, IN, OUT, ST, DER)

/* value-reference enum */
#define FMU_VR_(id, ...) VR_##id,
#define FMU_VRDER_(state, ...) VR_der_##state,
enum { FMU_ALL_VARIABLES(FMU_VR_, FMU_VR_, FMU_VR_, FMU_VR_, FMU_VR_, FMU_VR_, FMU_VRDER_) FMU_NVARS };

/* number of continuous states */
#define FMU_NO_(...)
#define FMU_ONE_(...) +1
enum { FMU_NX = 0 FMU_ALL_VARIABLES(FMU_NO_, FMU_NO_, FMU_NO_, FMU_NO_, FMU_NO_, FMU_ONE_, FMU_NO_) };

/* index of each state in the state vector x[] handed to model_derivatives() */
#define FMU_XI_(id, ...) XI_##id,
enum { FMU_ALL_VARIABLES(FMU_NO_, FMU_NO_, FMU_NO_, FMU_NO_, FMU_NO_, FMU_XI_, FMU_NO_) FMU_XI_END_ };

extern const FmuVariable fmu_variables[FMU_NVARS];

/* FMI 3.0 only: value reference of the independent variable `time` (FMI 2.0 declares none), after the
 * table's, so that every variable has the same value reference in both standards */
#define FMU_VR_TIME FMU_NVARS

/* GUID derived from the variable table, so binary and modelDescription.xml cannot disagree */
#define FMU_GUID_LEN 39
void fmu_guid(char out[FMU_GUID_LEN]);

/* continuous states in declaration order; a state without a DER entry does not compile */
typedef struct { int state; int derivative; } FmuState;
extern const FmuState fmu_states[FMU_NX > 0 ? FMU_NX : 1];

#endif
