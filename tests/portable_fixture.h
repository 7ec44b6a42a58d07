/* portable_fixture.h: the fixed observations of the cross-target model test (test_portable.c)
 * and what a policy makes of them, shared by the test and by make_portable_codes.c, which
 * wrote the x86-64 results into tests/data/portable-codes.txt (docs/embedded.md). */
#ifndef PORTABLE_FIXTURE_H
#define PORTABLE_FIXTURE_H

#include <stdint.h>

#include "dfq_policy.h"

#define PORTABLE_IMAGES 8
#define PORTABLE_MAX_CODE 8
#define PORTABLE_MODEL_FILE "portable-policy.dfq"
#define PORTABLE_CODES_FILE "portable-codes.txt"

typedef struct portable_result {
    double x, y, sigma; /* the agent's position and the image noise */
    uint32_t crc;       /* CRC-32 of the 8-bit image */
    int action;         /* greedy action */
    double value;       /* V(z) = max over actions of Q(z, a) */
    float code[PORTABLE_MAX_CODE];
} portable_result;

/* The results of image i (of PORTABLE_IMAGES: every fourth of the 30 evaluation starts,
 * the odd ones with noise sigma 0.1 from a seeded dfq_rng) through policy p, whose code
 * size must be at most PORTABLE_MAX_CODE. Returns 0 or a DFQ_ERR_* code. */
int portable_result_of(dfq_policy *p, int i, portable_result *out);

#endif
