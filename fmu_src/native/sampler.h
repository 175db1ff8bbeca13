/*
 * The C twin of fmu_src/sampler.py: a uniformly sampled record read from the JSON the build
 * ships in the source FMU's resources, its value and its slope at any time, operation for
 * operation as Record.at / slope_at of the record scaled sample by sample (so the native and
 * the pythonfmu GroundMotionSource give the same bits). C99, libc/libm only.
 */
#ifndef ISOFMU_SAMPLER_H
#define ISOFMU_SAMPLER_H

#include <stddef.h>

/* in sample intervals: a time this close to a sample time is that sample (sampler.SNAP) */
#define SAMPLER_SNAP 1e-9

typedef struct {
    double dt, t_end, pga;  /* t_end = (n - 1) dt; pga = max |accel| */
    size_t n;
    double *accel;          /* n samples at t = k dt, from the caller's allocator */
} SampledRecord;

typedef void *(*SamplerAlloc)(size_t count, size_t size);
typedef void (*SamplerFree)(void *p);

/* Read the record of the JSON file at path ({"source": ..., "dt": ..., "accel": [...]}, as
 * sampler.Record.to_json writes it) into rec, its samples allocated with alloc. Returns 0, or
 * 1 with one line naming the file and what is wrong in msg (rec then holds no memory). */
int record_read(const char *path, SampledRecord *rec, SamplerAlloc alloc, SamplerFree release,
                char *msg, size_t size);

/* scale * record at time t (Record.scaled(scale).at(t)) and the slope of scale * record over
 * the interval starting at t (Record.scaled(scale).slope_at(t)). */
double record_at(const SampledRecord *rec, double scale, double t);
double record_slope_at(const SampledRecord *rec, double scale, double t);

#endif
