/* test_portable.c: a model file written on x86-64 (tests/data/portable-policy.dfq, a trained
 * encoder and Q-function from dfq-experiment) loads on every target, its sections re-encode
 * byte for byte, and its policy makes the same images, codes, values and actions of the fixed
 * observations of portable_fixture.c as on x86-64 (tests/data/portable-codes.txt); off x86-64
 * only the portable kernels exist. Run on each cross target under qemu-user by tools/cross-test
 * (docs/embedded.md). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_approx.h"
#include "dfq_check.h"
#include "dfq_error.h"
#include "dfq_kernel.h"
#include "dfq_model.h"
#include "dfq_world.h"
#include "portable_fixture.h"

#define CODE_TOLERANCE 2e-6   /* |code - x86 code|: float rounding (as tests/test_encoder.c) */
#define VALUE_TOLERANCE 1e-9  /* |V - x86 V|: Q-values are doubles, looked up by the code */

typedef struct expected {
    int generation, n;
    portable_result r[PORTABLE_IMAGES];
} expected;

static void read_expected(expected *e, size_t code_size)
{
    FILE *f = fopen(DFQ_TEST_DATA_DIR "/" PORTABLE_CODES_FILE, "r");
    ck_assert_ptr_nonnull(f);
    char line[512];
    e->generation = -1;
    e->n = 0;
    while (fgets(line, sizeof line, f)) {
        portable_result *r = &e->r[e->n];
        int i, used = 0;
        unsigned crc;
        if (line[0] == '#' || sscanf(line, "generation %d", &e->generation) == 1)
            continue;
        ck_assert_int_eq(sscanf(line, "image %d %lf %lf %lf %x %d %lf%n", &i, &r->x, &r->y, &r->sigma,
                                &crc, &r->action, &r->value, &used), 7);
        ck_assert_int_eq(i, e->n);
        ck_assert_int_lt(e->n, PORTABLE_IMAGES);
        r->crc = crc;
        char *at = line + used, *end;
        for (size_t j = 0; j < code_size; j++, at = end) {
            r->code[j] = strtof(at, &end);
            ck_assert_ptr_ne(end, at);
        }
        e->n++;
    }
    fclose(f);
    ck_assert_int_eq(e->n, PORTABLE_IMAGES);
}

static uint8_t *read_model(size_t *len)
{
    uint8_t *buf = NULL;
    ck_assert_int_eq(dfq_model_read_file(DFQ_TEST_DATA_DIR "/" PORTABLE_MODEL_FILE, &buf, len), DFQ_OK);
    return buf;
}

START_TEST(x86_model_gives_the_x86_codes)
{
    size_t len;
    uint8_t *buf = read_model(&len);
    dfq_policy *p = NULL;
    int generation;
    ck_assert_int_eq(dfq_policy_from_model(&p, buf, len, DFQ_WORLD_ACTIONS, 1, &generation), DFQ_OK);
    ck_assert_ptr_nonnull(dfq_policy_qfunction(p));
    size_t code_size = dfq_policy_code_size(p);
    ck_assert_uint_eq(code_size, 2);
    expected e;
    read_expected(&e, code_size);
    ck_assert_int_eq(generation, e.generation);
    double worst_code = 0, worst_value = 0, spread = 0;
    for (int i = 0; i < PORTABLE_IMAGES; i++) {
        portable_result got;
        ck_assert_int_eq(portable_result_of(p, i, &got), DFQ_OK);
        const portable_result *want = &e.r[i];
        ck_assert(got.x == want->x && got.y == want->y && got.sigma == want->sigma);
        ck_assert_msg(got.crc == want->crc, "image %d: CRC 0x%08x, on x86-64 0x%08x", i,
                      (unsigned)got.crc, (unsigned)want->crc);
        for (size_t j = 0; j < code_size; j++) {
            worst_code = fmax(worst_code, fabs((double)got.code[j] - want->code[j]));
            spread = fmax(spread, fabs((double)want->code[j] - e.r[0].code[j]));
        }
        worst_value = fmax(worst_value, fabs(got.value - want->value));
        ck_assert_int_eq(got.action, want->action);
    }
    printf("%d images with the %s kernels: max |code - x86-64| %.2e, max |V - x86-64| %.2e\n",
           PORTABLE_IMAGES, dfq_kernel_isa_name(dfq_kernel_isa_best()), worst_code, worst_value);
    ck_assert_double_gt(spread, 1000 * CODE_TOLERANCE); /* the images do give different codes */
    ck_assert_double_le(worst_code, CODE_TOLERANCE);
    ck_assert_double_le(worst_value, VALUE_TOLERANCE);
    dfq_policy_destroy(p);
    dfq_free(buf);
}
END_TEST

/* Decoding and re-encoding every section, and packing them again, gives the file's bytes. */
START_TEST(x86_model_re_encodes_byte_for_byte)
{
    size_t len;
    uint8_t *buf = read_model(&len);
    dfq_model_section sections[DFQ_MODEL_MAX_SECTIONS];
    int n = 0;
    ck_assert_int_eq(dfq_model_unpack(buf, len, sections, DFQ_MODEL_MAX_SECTIONS, &n), DFQ_OK);
    ck_assert_int_eq(n, 3);
    uint8_t *net_bytes = NULL, *q_bytes = NULL, *packed = NULL;
    size_t net_len = 0, q_len = 0, packed_len = 0;
    const dfq_model_section *s = dfq_model_find(sections, n, DFQ_MODEL_NET);
    ck_assert_ptr_nonnull(s);
    dfq_net *net = NULL;
    ck_assert_int_eq(dfq_model_net_decode(s->data, s->size, NULL, &net), DFQ_OK);
    ck_assert_int_eq(dfq_model_net_encode(net, &net_bytes, &net_len), DFQ_OK);
    ck_assert_uint_eq(net_len, s->size);
    ck_assert_int_eq(memcmp(net_bytes, s->data, net_len), 0);
    s = dfq_model_find(sections, n, DFQ_MODEL_QFUNCTION);
    ck_assert_ptr_nonnull(s);
    dfq_approx *q = NULL;
    ck_assert_int_eq(dfq_approx_deserialize(&q, s->data, s->size, NULL), DFQ_OK);
    q_len = dfq_approx_serialized_size(q);
    ck_assert_uint_eq(q_len, s->size);
    q_bytes = dfq_alloc(q_len);
    ck_assert_int_eq(dfq_approx_serialize(q, q_bytes, q_len, NULL), DFQ_OK);
    ck_assert_int_eq(memcmp(q_bytes, s->data, q_len), 0);
    ck_assert_int_eq(dfq_model_pack(sections, n, &packed, &packed_len), DFQ_OK);
    ck_assert_uint_eq(packed_len, len);
    ck_assert_int_eq(memcmp(packed, buf, len), 0);
    dfq_free(packed);
    dfq_free(q_bytes);
    dfq_approx_destroy(q);
    dfq_free(net_bytes);
    dfq_net_destroy(net);
    dfq_free(buf);
}
END_TEST

#ifndef __x86_64__
/* Off x86-64 only the portable kernels are compiled, whatever DFQ_ISA asks for. */
START_TEST(only_the_portable_kernels_off_x86)
{
    ck_assert(!dfq_kernel_isa_supported(DFQ_ISA_AVX2));
    ck_assert(!dfq_kernel_isa_supported(DFQ_ISA_AVX512));
    ck_assert_ptr_null(dfq_kernel_ops_get(DFQ_ISA_AVX2));
    ck_assert_ptr_null(dfq_kernel_ops_get(DFQ_ISA_AVX512));
    setenv("DFQ_ISA", "avx2", 1);
    ck_assert_int_eq(dfq_kernel_isa_best(), DFQ_ISA_PORTABLE);
    unsetenv("DFQ_ISA");
    ck_assert_int_eq(dfq_kernel_isa_best(), DFQ_ISA_PORTABLE);
    ck_assert_int_eq(dfq_kernel_ops_get(DFQ_ISA_AUTO)->isa, DFQ_ISA_PORTABLE);
}
END_TEST
#endif

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("portable");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, x86_model_gives_the_x86_codes);
    tcase_add_test(tc, x86_model_re_encodes_byte_for_byte);
#ifndef __x86_64__
    tcase_add_test(tc, only_the_portable_kernels_off_x86);
#endif
    suite_add_tcase(s, tc);
    return s;
}
