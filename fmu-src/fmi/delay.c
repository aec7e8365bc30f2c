#include <math.h>
#include <string.h>
#include "delay.h"

#define AT(d, i) (((d)->head + (i)) % (d)->cap)

void delay_init(DelayLine *d, void *(*alloc)(size_t, size_t), void (*release)(void *))
{
    memset(d, 0, sizeof *d);
    d->alloc = alloc;
    d->release = release;
}

void delay_clear(DelayLine *d) { d->head = 0; d->n = 0; }

void delay_free(DelayLine *d)
{
    if (d->release) { d->release(d->t); d->release(d->y); }
    d->t = d->y = NULL;
    d->cap = d->n = d->head = 0;
}

static int grow(DelayLine *d, size_t need)
{
    if (need <= d->cap) return 1;
    if (need > DELAY_MAX_SAMPLES) return 0;
    size_t cap = d->cap ? 2 * d->cap : 64;
    while (cap < need) cap *= 2;
    if (cap > DELAY_MAX_SAMPLES) cap = DELAY_MAX_SAMPLES;
    double *t = d->alloc(cap, sizeof(double)), *y = d->alloc(cap, sizeof(double));
    if (!t || !y) { d->release(t); d->release(y); return 0; }
    for (size_t i = 0; i < d->n; i++) { t[i] = d->t[AT(d, i)]; y[i] = d->y[AT(d, i)]; }
    d->release(d->t); d->release(d->y);
    d->t = t; d->y = y; d->cap = cap; d->head = 0;
    return 1;
}

int delay_push(DelayLine *d, double t, double y, double span)
{
    if (!isfinite(t) || !isfinite(y) || !isfinite(span)) return 0;
    /* drop the oldest sample while the next one still covers t - span */
    while (d->n >= 2 && d->t[AT(d, 1)] <= t - span) { d->head = AT(d, 1); d->n--; }
    if (d->n > 0 && t <= d->t[AT(d, d->n - 1)]) {          /* same time again: replace */
        d->y[AT(d, d->n - 1)] = y;
        return 1;
    }
    /* memory bound: a last sample closer than min_dt to its predecessor is replaced, so the
     * gaps of all but the newest sample are >= min_dt and the span holds < DELAY_MAX_SAMPLES */
    const double min_dt = span / (DELAY_MAX_SAMPLES - 16);
    if (d->n >= 2 && d->t[AT(d, d->n - 1)] - d->t[AT(d, d->n - 2)] < min_dt) {
        d->t[AT(d, d->n - 1)] = t;
        d->y[AT(d, d->n - 1)] = y;
        return 1;
    }
    if (!grow(d, d->n + 1)) return 0;
    d->t[AT(d, d->n)] = t;
    d->y[AT(d, d->n)] = y;
    d->n++;
    return 1;
}

double delay_value(const DelayLine *d, double t)
{
    if (d->n == 0) return 0.0;
    if (t <= d->t[d->head]) return d->y[d->head];
    size_t lo = 0, hi = d->n - 1;
    if (t >= d->t[AT(d, hi)]) return d->y[AT(d, hi)];
    while (hi - lo > 1) {                                 /* t[lo] < t < t[hi] */
        size_t mid = (lo + hi) / 2;
        if (d->t[AT(d, mid)] <= t) lo = mid; else hi = mid;
    }
    double t0 = d->t[AT(d, lo)], t1 = d->t[AT(d, hi)];
    double w = (t - t0) / (t1 - t0);
    return d->y[AT(d, lo)] + w * (d->y[AT(d, hi)] - d->y[AT(d, lo)]);
}

void delay_scale(DelayLine *d, double rest, double factor)
{
    for (size_t i = 0; i < d->n; i++) d->y[AT(d, i)] = rest + factor * (d->y[AT(d, i)] - rest);
}

double delay_last_time(const DelayLine *d) { return d->n ? d->t[AT(d, d->n - 1)] : -INFINITY; }

size_t delay_bytes(const DelayLine *d) { return sizeof(size_t) + 2 * d->n * sizeof(double); }

void delay_write(const DelayLine *d, char *buf)
{
    memcpy(buf, &d->n, sizeof d->n);
    buf += sizeof d->n;
    for (size_t i = 0; i < d->n; i++) {
        memcpy(buf, &d->t[AT(d, i)], sizeof(double)); buf += sizeof(double);
        memcpy(buf, &d->y[AT(d, i)], sizeof(double)); buf += sizeof(double);
    }
}

int delay_read(DelayLine *d, const char *buf, size_t size)
{
    size_t n;
    if (size < sizeof n) return 0;
    memcpy(&n, buf, sizeof n);
    if (n > DELAY_MAX_SAMPLES || size != sizeof n + 2 * n * sizeof(double)) return 0;
    buf += sizeof n;
    double prev = -INFINITY;
    for (size_t i = 0; i < n; i++) {                      /* validate before touching d */
        double t, y;
        memcpy(&t, buf + 2 * i * sizeof(double), sizeof t);
        memcpy(&y, buf + (2 * i + 1) * sizeof(double), sizeof y);
        if (!isfinite(t) || !isfinite(y) || !(t > prev)) return 0;
        prev = t;
    }
    if (!grow(d, n)) return 0;
    d->head = 0;
    d->n = n;
    for (size_t i = 0; i < n; i++) {
        memcpy(&d->t[i], buf, sizeof(double)); buf += sizeof(double);
        memcpy(&d->y[i], buf, sizeof(double)); buf += sizeof(double);
    }
    return 1;
}
