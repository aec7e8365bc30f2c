/* Native co-simulation stepping loop of the harness. Python (harness/native.py)
 * fills a CosimLoop with the fmi2 function pointers of the FMUs that fmpy has
 * loaded, the connections, the source values of a chunk of steps and the
 * recording buffer; cosim_run() then advances the chunk without returning to
 * Python. Semantics are those of harness/master.py's Python loop (the
 * reference implementation, tested to give identical results). */
#include <stddef.h>
#include "fmi2FunctionTypes.h"

typedef struct {
    int n_fmus;
    fmi2Component *comp;
    fmi2DoStepTYPE **do_step;
    fmi2GetRealTYPE **get_real;
    fmi2SetRealTYPE **set_real;
    const int *order;                 /* stepping order of the FMUs */
    int jacobi;                       /* 0: Gauss-Seidel, 1: Jacobi */
    int n_conn;                       /* connections src.output -> dst.input */
    const int *conn_src, *conn_dst;
    const fmi2ValueReference *conn_src_vr, *conn_dst_vr;
    int n_src;                        /* sources: values per communication point, row-major */
    const int *src_dst;
    const fmi2ValueReference *src_vr;
    const double *src_values;         /* rows n_first .. n_first + n_steps */
    int n_rec;                        /* recorded variables */
    const int *rec_fmu;
    const fmi2ValueReference *rec_vr;
    long every;                       /* record every k-th communication point */
    double *rec_out;                  /* rows x n_rec, row = n / every */
} CosimLoop;

typedef struct { int status, fmu; long step; int call; } CosimResult;   /* call: 0 set, 1 get, 2 doStep */

#define CHECK(expr, f, n, what)                                                    \
    do {                                                                            \
        fmi2Status s_ = (expr);                                                     \
        if (s_ > fmi2Warning) { r.status = s_; r.fmu = (f); r.step = (n); r.call = (what); return r; } \
    } while (0)

static CosimResult ok(void) { CosimResult r = { 0, -1, -1, -1 }; return r; }

static CosimResult copy_connection(const CosimLoop *L, int k, long n)
{
    CosimResult r = ok();
    double v;
    const int s = L->conn_src[k], d = L->conn_dst[k];
    CHECK(L->get_real[s](L->comp[s], &L->conn_src_vr[k], 1, &v), s, n, 1);
    CHECK(L->set_real[d](L->comp[d], &L->conn_dst_vr[k], 1, &v), d, n, 0);
    return r;
}

/* communication point n: sources, all connections, recording into `row` (or none if row < 0) */
static CosimResult sample(const CosimLoop *L, long n, long i, long row)
{
    CosimResult r = ok();
    for (int k = 0; k < L->n_src; k++) {
        const int d = L->src_dst[k];
        CHECK(L->set_real[d](L->comp[d], &L->src_vr[k], 1, &L->src_values[i * L->n_src + k]), d, n, 0);
    }
    for (int k = 0; k < L->n_conn; k++) {
        r = copy_connection(L, k, n);
        if (r.status) return r;
    }
    if (row >= 0)
        for (int k = 0; k < L->n_rec; k++) {
            const int f = L->rec_fmu[k];
            CHECK(L->get_real[f](L->comp[f], &L->rec_vr[k], 1, &L->rec_out[row * L->n_rec + k]), f, n, 1);
        }
    return r;
}

/* Advance n_steps communication steps from point n_first (t = t0 + n H);
 * with final_row >= 0 also sample the point n_first + n_steps into that row. */
__attribute__((visibility("default")))
CosimResult cosim_run(const CosimLoop *L, double t0, double h, long n_first, long n_steps, long final_row)
{
    CosimResult r = ok();
    for (long i = 0; i < n_steps; i++) {
        const long n = n_first + i;
        const double t = t0 + (double)n * h;
        r = sample(L, n, i, n % L->every == 0 ? n / L->every : -1);
        if (r.status) return r;
        for (int j = 0; j < L->n_fmus; j++) {
            const int f = L->order[j];
            if (!L->jacobi && j > 0)                    /* Gauss-Seidel: refresh inputs of f first */
                for (int k = 0; k < L->n_conn; k++)
                    if (L->conn_dst[k] == f) {
                        r = copy_connection(L, k, n);
                        if (r.status) return r;
                    }
            CHECK(L->do_step[f](L->comp[f], t, h, fmi2True), f, n, 2);
        }
    }
    if (final_row >= 0) r = sample(L, n_first + n_steps, n_steps, final_row);
    return r;
}
