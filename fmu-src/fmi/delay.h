/* Transport delay line: history of (t, value) samples, linear interpolation
 * between them, growing as needed, pruned to the delay span.
 * Memory bound: at most DELAY_MAX_SAMPLES samples (16 MB of t and y). Samples closer
 * than span / (DELAY_MAX_SAMPLES - 16) to their predecessor are merged (the newest
 * replaces the last), so any span/step combination fits; in practice (span / step
 * below ~1e6) nothing is merged and the history keeps every sample. */
#ifndef FMU_DELAY_H
#define FMU_DELAY_H

#include <stddef.h>
#include <stddef.h>

#define DELAY_MAX_SAMPLES 1000000

typedef struct {
    double *t, *y;               /* ring buffers of capacity cap */
    size_t cap, head, n;         /* oldest sample at head, n samples */
    void *(*alloc)(size_t n, size_t size);
    void (*release)(void *p);
} DelayLine;

void delay_init(DelayLine *d, void *(*alloc)(size_t, size_t), void (*release)(void *));
void delay_clear(DelayLine *d);
void delay_free(DelayLine *d);
/* Append a sample (t increasing), dropping samples older than t - span
 * (span: the delay); returns 0 if memory ran out or t, y are not finite. */
int delay_push(DelayLine *d, double t, double y, double span);
/* Value at time t: interpolated; the first sample before the history, the last after it. */
double delay_value(const DelayLine *d, double t);
/* Every sample's value y replaced by rest + factor (y - rest). */
void delay_scale(DelayLine *d, double rest, double factor);
/* Time of the newest sample (-inf if empty). */
double delay_last_time(const DelayLine *d);

size_t delay_bytes(const DelayLine *d);
void delay_write(const DelayLine *d, char *buf);
/* Replace the history from delay_write() output; returns 0 (and leaves d unchanged) on
 * malformed data (size, more than DELAY_MAX_SAMPLES samples, non-finite values, times not
 * strictly increasing) or no memory. */
int delay_read(DelayLine *d, const char *buf, size_t size);

#endif
