/*
 * What the libFuzzer targets of tests/fuzz/ share: a byte reader over the fuzzer's input, the
 * values worth trying (NaN, infinities, extremes, the model's scales), FMI callbacks, and the
 * invariant every target checks: a call that returned fmi2OK after a step leaves every output
 * finite. A broken invariant aborts, which libFuzzer reports as a crash with the input.
 */
#ifndef ISOFMU_FUZZ_COMMON_H
#define ISOFMU_FUZZ_COMMON_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    const uint8_t *data;
    size_t size, at;
} Bytes;

static inline unsigned take_byte(Bytes *b) { return b->at < b->size ? b->data[b->at++] : 0u; }

static inline int exhausted(const Bytes *b) { return b->at >= b->size; }

/* a double: one byte picks a value worth trying, or the next 8 bytes as they are */
static inline double take_double(Bytes *b) {
    static const double SPECIAL[] = {
        0.0, -0.0, 1.0, -1.0, 0.02, 0.5, 2.0, 1e-300, -1e-300, 1e300, -1e300, 5e-324, 1.7e308,
        3000.0, 8.258e6, 3e5, 3.303e7, 1e5, 2.546e6, 1.6, 0.05, 2e5, 0.1, 1e-12, 1e15, 1e16,
        100.0, 1e-3, 10.0, 0.25};
    unsigned pick = take_byte(b);
    if (pick < 3) {
        double nan = NAN, inf = INFINITY;
        return pick == 0 ? nan : pick == 1 ? inf : -inf;
    }
    pick -= 3;
    if (pick < sizeof SPECIAL / sizeof SPECIAL[0]) return SPECIAL[pick];
    {
        double x = 0.0;
        unsigned char raw[8];
        size_t k;
        for (k = 0; k < 8; k++) raw[k] = (unsigned char)take_byte(b);
        memcpy(&x, raw, sizeof x);
        return x;
    }
}

static inline int take_int(Bytes *b) {
    static const int SPECIAL[] = {0, 1, 2, 3, 4, 5, 6, -1, 10000, 10001, 2147483647, -2147483647};
    unsigned pick = take_byte(b);
    if (pick < sizeof SPECIAL / sizeof SPECIAL[0]) return SPECIAL[pick];
    {
        unsigned lo = take_byte(b), mid = take_byte(b), hi = take_byte(b);
        return (int)(lo | mid << 8 | hi << 16) - (1 << 23);
    }
}

static inline void fuzz_fail(const char *what) {
    fprintf(stderr, "fuzz invariant broken: %s\n", what);
    abort();
}

#endif
