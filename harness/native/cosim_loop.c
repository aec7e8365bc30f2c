/* Native co-simulation stepping loop of the harness. Python (harness/native/__init__.py)
 * fills a CosimLoop with the fmi2 function pointers of the FMUs that fmpy has
 * loaded, the connections, the source values of a chunk of steps and the
 * recording buffer; cosim_run() then advances the chunk without returning to
 * Python. Values are fmi2Real, fmi2Integer (also enumerations) or fmi2Boolean,
 * each connection, source and recorded variable with its type (COSIM_REAL ...);
 * a connection joins the same type or an Integer output to a Real input;
 * Integer and Boolean values travel and are recorded as doubles (exact). Semantics are those of harness/master.py's Python loop (the
 * reference implementation, tested to give identical results).
 *
 * Interface contract: the caller checks cosim_abi() (version and sizeof of both
 * structs) before the first call; every array comes with its length and the loop
 * never reads or writes past one (an out-of-range index is COSIM_BAD_ARGUMENT). */
#include <math.h>
#include <stddef.h>
#include "fmi2FunctionTypes.h"

#define COSIM_ABI_VERSION 4

enum { COSIM_REAL = 0, COSIM_INTEGER = 1, COSIM_BOOLEAN = 2 };   /* value types */

/* The FMI call in progress, written before every call when `current` is set: a parent process that sees
 * this one die or hang reads it from shared memory (harness/isolation/record.py, the same layout). */
typedef struct {
    int fmu;                          /* index of the FMU */
    int call;                         /* COSIM_CALL_* */
    long step;                        /* communication point n */
} CosimCall;

typedef struct {
    int abi_version;                  /* COSIM_ABI_VERSION of the caller */
    size_t struct_size;               /* sizeof(CosimLoop) of the caller */
    int n_fmus;
    fmi2Component *comp;
    fmi2DoStepTYPE **do_step;
    fmi2GetRealTYPE **get_real;
    fmi2SetRealTYPE **set_real;
    fmi2GetIntegerTYPE **get_integer;
    fmi2SetIntegerTYPE **set_integer;
    fmi2GetBooleanTYPE **get_boolean;
    fmi2SetBooleanTYPE **set_boolean;
    const int *order;                 /* stepping order of the FMUs (n_fmus entries) */
    int jacobi;                       /* 0: Gauss-Seidel, 1: Jacobi */
    int n_conn;                       /* connections src.output -> dst.input */
    const int *conn_src, *conn_dst;
    const fmi2ValueReference *conn_src_vr, *conn_dst_vr;
    const int *conn_src_type, *conn_dst_type;   /* COSIM_REAL, COSIM_INTEGER, COSIM_BOOLEAN */
    int n_src;                        /* sources: values per communication point, row-major */
    const int *src_dst;
    const fmi2ValueReference *src_vr;
    const int *src_type;
    const double *src_values;         /* src_rows rows of n_src values: points n_first .. */
    long src_rows;
    int n_rec;                        /* recorded variables */
    const int *rec_fmu;
    const fmi2ValueReference *rec_vr;
    const int *rec_type;
    long every;                       /* record every k-th communication point */
    double *rec_out;                  /* rec_rows rows of n_rec values, row = n / every */
    long rec_rows;
    volatile CosimCall *current;      /* NULL: no record */
} CosimLoop;

/* why cosim_run stopped */
enum {
    COSIM_OK = 0,
    COSIM_STATUS = 1,         /* an FMI call returned fmi2Error or fmi2Fatal (status, call, fmu) */
    COSIM_NON_FINITE = 2,     /* a value read from an FMU (connection or record) is NaN or infinite */
    COSIM_BAD_ARGUMENT = 3    /* the chunk does not fit the arrays it was given */
};
enum { COSIM_CALL_SET = 0, COSIM_CALL_GET = 1, COSIM_CALL_DO_STEP = 2 };

typedef struct {
    int kind;                 /* COSIM_* above */
    int status;               /* fmi2Status of the failing call (COSIM_STATUS) */
    int fmu;                  /* index of the FMU concerned, -1 if none */
    long step;                /* communication point n of the failure */
    int call;                 /* COSIM_CALL_* */
    int item;                 /* connection (call set/get in a connection), source or record index */
    int where;                /* 0 connection, 1 source, 2 record, 3 doStep */
} CosimResult;

__attribute__((visibility("default"))) void cosim_abi(int *version, size_t *loop_size, size_t *result_size)
{
    *version = COSIM_ABI_VERSION;
    *loop_size = sizeof(CosimLoop);
    *result_size = sizeof(CosimResult);
}

static CosimResult ok(void) { CosimResult r = { COSIM_OK, 0, -1, -1, -1, -1, -1 }; return r; }

static CosimResult fail(int kind, int status, int fmu, long n, int call, int item, int where)
{
    CosimResult r = { kind, status, fmu, n, call, item, where };
    return r;
}

static void note(const CosimLoop *L, int f, int call, long n)
{
    if (L->current) { L->current->fmu = f; L->current->call = call; L->current->step = n; }
}

#define CALL(expr, f, n, call, item, where)                                                  \
    do {                                                                                     \
        note(L, (f), (call), (n));                                                           \
        fmi2Status s_ = (expr);                                                              \
        if (s_ > fmi2Warning) return fail(COSIM_STATUS, (int)s_, (f), (n), (call), (item), (where)); \
    } while (0)

/* read one value of type `type` of FMU f as a double */
static fmi2Status get_value(const CosimLoop *L, int f, int type, const fmi2ValueReference *vr, double *out)
{
    fmi2Status s;
    fmi2Integer i = 0;
    if (type == COSIM_REAL) return L->get_real[f](L->comp[f], vr, 1, out);
    s = type == COSIM_INTEGER ? L->get_integer[f](L->comp[f], vr, 1, &i) : L->get_boolean[f](L->comp[f], vr, 1, &i);
    *out = type == COSIM_BOOLEAN ? (double)(i != fmi2False) : (double)i;
    return s;
}

/* set one value of type `type` of FMU f from a double (whole for Integer and Boolean: checked by the caller) */
static fmi2Status set_value(const CosimLoop *L, int f, int type, const fmi2ValueReference *vr, const double *v)
{
    fmi2Integer i;
    if (type == COSIM_REAL) return L->set_real[f](L->comp[f], vr, 1, v);
    if (type == COSIM_INTEGER) {
        i = (fmi2Integer)*v;
        return L->set_integer[f](L->comp[f], vr, 1, &i);
    }
    i = *v != 0.0 ? fmi2True : fmi2False;
    return L->set_boolean[f](L->comp[f], vr, 1, &i);
}

static CosimResult copy_connection(const CosimLoop *L, int k, long n)
{
    double v;
    const int s = L->conn_src[k], d = L->conn_dst[k];
    CALL(get_value(L, s, L->conn_src_type[k], &L->conn_src_vr[k], &v), s, n, COSIM_CALL_GET, k, 0);
    if (!isfinite(v)) return fail(COSIM_NON_FINITE, 0, s, n, COSIM_CALL_GET, k, 0);
    CALL(set_value(L, d, L->conn_dst_type[k], &L->conn_dst_vr[k], &v), d, n, COSIM_CALL_SET, k, 0);
    return ok();
}

/* communication point n: sources, all connections, recording into `row` (or none if row < 0) */
static CosimResult sample(const CosimLoop *L, long n, long i, long row)
{
    CosimResult r = ok();
    for (int k = 0; k < L->n_src; k++) {
        const int d = L->src_dst[k];
        CALL(set_value(L, d, L->src_type[k], &L->src_vr[k], &L->src_values[i * L->n_src + k]), d, n,
             COSIM_CALL_SET, k, 1);
    }
    for (int k = 0; k < L->n_conn; k++) {
        r = copy_connection(L, k, n);
        if (r.kind) return r;
    }
    if (row >= 0)
        for (int k = 0; k < L->n_rec; k++) {
            const int f = L->rec_fmu[k];
            double *out = &L->rec_out[row * L->n_rec + k];
            CALL(get_value(L, f, L->rec_type[k], &L->rec_vr[k], out), f, n, COSIM_CALL_GET, k, 2);
            if (!isfinite(*out)) return fail(COSIM_NON_FINITE, 0, f, n, COSIM_CALL_GET, k, 2);
        }
    return r;
}

static int indices_ok(const int *idx, int count, int limit)
{
    for (int k = 0; k < count; k++)
        if (idx[k] < 0 || idx[k] >= limit) return 0;
    return 1;
}

/* a connection joins the same type, or an Integer output to a Real input */
static int types_ok(const CosimLoop *L)
{
    for (int k = 0; k < L->n_conn; k++) {
        const int s = L->conn_src_type[k], d = L->conn_dst_type[k];
        if (s != d && !(s == COSIM_INTEGER && d == COSIM_REAL)) return 0;
    }
    return indices_ok(L->conn_src_type, L->n_conn, 3) && indices_ok(L->src_type, L->n_src, 3) &&
           indices_ok(L->rec_type, L->n_rec, 3);
}

/* Does the chunk fit the arrays? Rows written: n / every for the points n_first .. n_first + n_steps - 1,
 * plus final_row; source rows read: 0 .. n_steps (the last only with final_row >= 0). */
static int fits(const CosimLoop *L, long n_first, long n_steps, long final_row)
{
    if (L->abi_version != COSIM_ABI_VERSION || L->struct_size != sizeof(CosimLoop)) return 0;
    if (L->n_fmus < 1 || L->every < 1 || n_first < 0 || n_steps < 0) return 0;
    if (!indices_ok(L->order, L->n_fmus, L->n_fmus) || !indices_ok(L->conn_src, L->n_conn, L->n_fmus) ||
        !indices_ok(L->conn_dst, L->n_conn, L->n_fmus) || !indices_ok(L->src_dst, L->n_src, L->n_fmus) ||
        !indices_ok(L->rec_fmu, L->n_rec, L->n_fmus) || !types_ok(L))
        return 0;
    if (L->n_src > 0 && n_steps + (final_row >= 0 ? 1 : 0) > L->src_rows) return 0;
    if (L->n_rec > 0 && n_steps > 0 && (n_first + n_steps - 1) / L->every >= L->rec_rows) return 0;
    if (L->n_rec > 0 && final_row >= L->rec_rows) return 0;
    return 1;
}

/* Advance n_steps communication steps from point n_first (t = t0 + n H);
 * with final_row >= 0 also sample the point n_first + n_steps into that row. */
__attribute__((visibility("default")))
CosimResult cosim_run(const CosimLoop *L, double t0, double h, long n_first, long n_steps, long final_row)
{
    CosimResult r = ok();
    if (!L || !fits(L, n_first, n_steps, final_row)) return fail(COSIM_BAD_ARGUMENT, 0, -1, n_first, -1, -1, -1);
    for (long i = 0; i < n_steps; i++) {
        const long n = n_first + i;
        const double t = t0 + (double)n * h;
        r = sample(L, n, i, n % L->every == 0 ? n / L->every : -1);
        if (r.kind) return r;
        for (int j = 0; j < L->n_fmus; j++) {
            const int f = L->order[j];
            if (!L->jacobi && j > 0)                    /* Gauss-Seidel: refresh inputs of f first */
                for (int k = 0; k < L->n_conn; k++)
                    if (L->conn_dst[k] == f) {
                        r = copy_connection(L, k, n);
                        if (r.kind) return r;
                    }
            CALL(L->do_step[f](L->comp[f], t, h, fmi2True), f, n, COSIM_CALL_DO_STEP, -1, 3);
        }
    }
    if (final_row >= 0) r = sample(L, n_first + n_steps, n_steps, final_row);
    return r;
}
