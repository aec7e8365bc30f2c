/* Seeded, counter-based random numbers: sample k of stream `seed` is a pure
 * function of (seed, k), so it does not depend on step sizes, needs no state
 * in the FMU snapshot, and is identical across instances and processes. */
#ifndef FMU_NOISE_H
#define FMU_NOISE_H

#include <math.h>
#include <stdint.h>

static inline uint64_t noise_mix(uint64_t z)          /* splitmix64 finalizer */
{
    z += 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

/* uniform in (0, 1) */
static inline double noise_uniform01(uint64_t seed, int64_t k, unsigned lane)
{
    uint64_t z = noise_mix(noise_mix(seed * 0x632be59bd9b4e019ULL + lane) ^ (uint64_t)k);
    return ((double)(z >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

/* uniform in (-1, 1) */
static inline double noise_uniform(uint64_t seed, int64_t k)
{
    return 2.0 * noise_uniform01(seed, k, 0) - 1.0;
}

/* standard normal (Box-Muller) */
static inline double noise_normal(uint64_t seed, int64_t k)
{
    double u1 = noise_uniform01(seed, k, 1), u2 = noise_uniform01(seed, k, 2);
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

/* Hold intervals are resolved while |t / period| < NOISE_MAX_INDEX = 2^53 (beyond, doubles
 * cannot tell neighbouring intervals apart); models refuse to start beyond it (model_check). */
#define NOISE_MAX_INDEX 9007199254740992.0

/* index of the hold interval of length `period` that contains t (robust at the edges).
 * Clamped to +-NOISE_MAX_INDEX (NaN -> 0): the sample is held constant out there, and the
 * cast to int64 is always defined. */
static inline int64_t noise_index(double t, double period)
{
    double q = floor(t / period + 1e-9);
    if (!(q == q)) return 0;
    if (q > NOISE_MAX_INDEX) q = NOISE_MAX_INDEX;
    if (q < -NOISE_MAX_INDEX) q = -NOISE_MAX_INDEX;
    return (int64_t)q;
}

/* can hold intervals of `period` still be told apart at time t? */
static inline int noise_resolves(double t, double period)
{
    return fabs(t / period) < NOISE_MAX_INDEX;
}

#endif
