/* Transport delay line: history of (t, value) samples, linear interpolation
 * between them, growing as needed, pruned to the delay span. */
#ifndef FMU_DELAY_H
#define FMU_DELAY_H

#include <stddef.h>
#include "fmi2FunctionTypes.h"

typedef struct {
    double *t, *y;               /* ring buffers of capacity cap */
    size_t cap, head, n;         /* oldest sample at head, n samples */
    fmi2CallbackAllocateMemory alloc;
    fmi2CallbackFreeMemory release;
} DelayLine;

void delay_init(DelayLine *d, fmi2CallbackAllocateMemory alloc, fmi2CallbackFreeMemory release);
void delay_clear(DelayLine *d);
void delay_free(DelayLine *d);
/* Append a sample (t increasing), dropping samples older than t - span
 * (span: the delay); returns 0 if memory ran out. */
int delay_push(DelayLine *d, double t, double y, double span);
/* Value at time t: interpolated; the first sample before the history, the last after it. */
double delay_value(const DelayLine *d, double t);

size_t delay_bytes(const DelayLine *d);
void delay_write(const DelayLine *d, char *buf);
/* Replace the history from delay_write() output; returns 0 on malformed data or no memory. */
int delay_read(DelayLine *d, const char *buf, size_t size);

#endif
