/* test_model.c: model files: bit-exact save/load round trips (file and buffer), a distinct error
 * for every kind of damage, nothing left allocated on any failure, atomic writes, the META
 * section's writer and reader. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_check.h"
#include "dfq_crc32.h"
#include "dfq_error.h"
#include "dfq_model.h"

static dfq_net *small_net(uint64_t seed)
{
    dfq_net *net = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&net, "6x6,r3:4x4,c3:3x3,2", seed), DFQ_OK);
    return net;
}

static void put_u32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

/* Rewrites the trailing CRC so that a deliberately edited buffer passes the checksum. */
static void reseal(uint8_t *buf, size_t len)
{
    put_u32(buf + len - 4, dfq_crc32(0, buf, len - 4));
}

START_TEST(lange2010_file_round_trip_is_bit_exact)
{
    long live = dfq_alloc_live();
    dfq_net *ae = NULL, *back = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&ae, "lange2010", 42), DFQ_OK);
    char path[] = "/tmp/dfq_test_model_XXXXXX";
    int fd = mkstemp(path);
    ck_assert_int_ge(fd, 0);
    close(fd);
    ck_assert_int_eq(dfq_model_save_net(ae, path), DFQ_OK);
    ck_assert_int_eq(access("/tmp/dfq_test_model.tmp", F_OK), -1);
    ck_assert_int_eq(dfq_model_load_net(path, ae, &back), DFQ_OK);
    ck_assert(dfq_net_same_topology(ae, back));
    ck_assert_uint_eq(back->n_params, 329212);
    ck_assert_int_eq(memcmp(ae->params, back->params, ae->n_params * sizeof(float)), 0);
    FILE *f = fopen(path, "rb");
    fseek(f, 0, SEEK_END);
    /* header 24 + section header 16 + 4 + 20 layers * 24 + 8 + params * 4 + crc 4 */
    ck_assert_int_eq(ftell(f), 24 + 16 + 4 + 20 * 24 + 8 + 329212 * 4 + 4);
    fclose(f);
    unlink(path);
    dfq_net_destroy(back);
    dfq_net_destroy(ae);
    ck_assert_int_eq(dfq_model_load_net("/nonexistent/dir/model.dfq", NULL, &back), DFQ_ERR_NOT_FOUND);
    ck_assert_int_eq(dfq_model_load_net("/tmp", NULL, &back), DFQ_ERR_IS_DIRECTORY);
    dfq_net *net = small_net(1);
    ck_assert_int_eq(dfq_model_save_net(net, "/nonexistent/dir/model.dfq"), DFQ_ERR_NOT_FOUND);
    dfq_net_destroy(net);
    ck_assert_int_eq(dfq_alloc_live(), live);
}
END_TEST

START_TEST(every_truncation_is_reported)
{
    dfq_net *net = small_net(2), *back = NULL;
    uint8_t *buf = NULL;
    size_t len = 0;
    ck_assert_int_eq(dfq_model_save_net_buffer(net, &buf, &len), DFQ_OK);
    long live = dfq_alloc_live();
    for (size_t cut = 0; cut < len; cut++) {
        int rc = dfq_model_load_net_buffer(buf, cut, NULL, &back);
        ck_assert_msg(rc == DFQ_ERR_TRUNCATED, "cut at %zu of %zu: %s", cut, len, dfq_error_name(rc));
        ck_assert_ptr_null(back);
        ck_assert_int_eq(dfq_alloc_live(), live);
    }
    ck_assert_int_eq(dfq_model_load_net_buffer(buf, len, NULL, &back), DFQ_OK);
    ck_assert_int_eq(memcmp(net->params, back->params, net->n_params * sizeof(float)), 0);
    dfq_net_destroy(back);
    dfq_free(buf);
    dfq_net_destroy(net);
}
END_TEST

START_TEST(every_flipped_byte_is_reported)
{
    dfq_net *net = small_net(3), *back = NULL;
    uint8_t *buf = NULL;
    size_t len = 0;
    ck_assert_int_eq(dfq_model_save_net_buffer(net, &buf, &len), DFQ_OK);
    long live = dfq_alloc_live();
    for (size_t at = 0; at < len; at++) {
        buf[at] ^= 0x10;
        int rc = dfq_model_load_net_buffer(buf, len, NULL, &back);
        int want = at < 8 ? DFQ_ERR_BAD_MAGIC : at < 12 ? DFQ_ERR_VERSION : DFQ_ERR_CHECKSUM;
        if (at >= 16 && at < 24) /* the total length: now larger (truncated) or smaller (malformed) */
            want = (buf[at] & 0x10) ? DFQ_ERR_TRUNCATED : DFQ_ERR_MALFORMED;
        ck_assert_msg(rc == want, "byte %zu: got %s, want %s", at, dfq_error_name(rc), dfq_error_name(want));
        ck_assert_ptr_null(back);
        ck_assert_int_eq(dfq_alloc_live(), live);
        buf[at] ^= 0x10;
    }
    dfq_free(buf);
    dfq_net_destroy(net);
}
END_TEST

START_TEST(resealed_damage_is_malformed_or_wrong)
{
    dfq_net *net = small_net(4), *other = NULL, *back = NULL;
    uint8_t *buf = NULL;
    size_t len = 0;
    ck_assert_int_eq(dfq_model_save_net_buffer(net, &buf, &len), DFQ_OK);
    ck_assert_int_eq(dfq_autoencoder_create(&other, "6x6,r3:4x4,3", 1), DFQ_OK);
    long live = dfq_alloc_live();
    /* another version, with a valid checksum */
    put_u32(buf + 8, 2);
    reseal(buf, len);
    ck_assert_int_eq(dfq_model_load_net_buffer(buf, len, NULL, &back), DFQ_ERR_VERSION);
    put_u32(buf + 8, DFQ_MODEL_VERSION);
    /* an impossible layer count, a layer kind that does not exist, a wrong parameter count */
    const size_t payload = 24 + 16;
    static const size_t fields[] = {0, 4, 4 + 24 * 6};
    for (size_t i = 0; i < 3; i++) {
        uint8_t saved[4];
        memcpy(saved, buf + payload + fields[i], 4);
        put_u32(buf + payload + fields[i], i == 0 ? 0u : 77u);
        reseal(buf, len);
        ck_assert_int_eq(dfq_model_load_net_buffer(buf, len, NULL, &back), DFQ_ERR_MALFORMED);
        memcpy(buf + payload + fields[i], saved, 4);
    }
    reseal(buf, len);
    /* a well-formed file of another topology */
    ck_assert_int_eq(dfq_model_load_net_buffer(buf, len, other, &back), DFQ_ERR_TOPOLOGY);
    ck_assert_int_eq(dfq_model_load_net_buffer(buf, len, net, &back), DFQ_OK);
    dfq_net_destroy(back);
    back = NULL;
    /* trailing bytes after the declared length */
    uint8_t *longer = dfq_alloc(len + 1);
    memcpy(longer, buf, len);
    longer[len] = 0;
    ck_assert_int_eq(dfq_model_load_net_buffer(longer, len + 1, NULL, &back), DFQ_ERR_MALFORMED);
    dfq_free(longer);
    ck_assert_int_eq(dfq_alloc_live(), live);
    ck_assert_ptr_null(back);
    dfq_net_destroy(other);
    dfq_free(buf);
    dfq_net_destroy(net);
}
END_TEST

START_TEST(allocation_failures_leak_nothing)
{
    dfq_net *net = small_net(5), *back = NULL;
    uint8_t *buf = NULL;
    size_t len = 0;
    ck_assert_int_eq(dfq_model_save_net_buffer(net, &buf, &len), DFQ_OK);
    long live = dfq_alloc_live();
    int failures = 0;
    for (long n = 1;; n++) {
        dfq_alloc_fail_after(n);
        int rc = dfq_model_load_net_buffer(buf, len, NULL, &back);
        dfq_alloc_fail_after(0);
        if (rc == DFQ_OK)
            break;
        ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
        ck_assert_ptr_null(back);
        ck_assert_int_eq(dfq_alloc_live(), live);
        failures++;
    }
    ck_assert_int_ge(failures, 8);
    dfq_net_destroy(back);
    for (long n = 1;; n++) {
        uint8_t *again = NULL;
        size_t again_len = 0;
        dfq_alloc_fail_after(n);
        int rc = dfq_model_save_net_buffer(net, &again, &again_len);
        dfq_alloc_fail_after(0);
        if (rc == DFQ_OK) {
            ck_assert_int_eq(memcmp(again, buf, len), 0);
            dfq_free(again);
            break;
        }
        ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
        ck_assert_int_eq(dfq_alloc_live(), live);
    }
    dfq_free(buf);
    dfq_net_destroy(net);
}
END_TEST

START_TEST(sections_pack_and_unpack)
{
    const uint8_t a[] = {1, 2, 3}, meta[] = "generation=3\n";
    dfq_model_section in[3] = {{DFQ_MODEL_META, meta, sizeof meta - 1}, {DFQ_MODEL_QFUNCTION, a, 3},
                               {DFQ_MODEL_NET, NULL, 0}};
    uint8_t *buf = NULL;
    size_t len = 0;
    ck_assert_int_eq(dfq_model_pack(in, 3, &buf, &len), DFQ_OK);
    dfq_model_section out[4];
    int n = 0;
    ck_assert_int_eq(dfq_model_unpack(buf, len, out, 4, &n), DFQ_OK);
    ck_assert_int_eq(n, 3);
    const dfq_model_section *q = dfq_model_find(out, n, DFQ_MODEL_QFUNCTION);
    ck_assert_ptr_nonnull(q);
    ck_assert_uint_eq(q->size, 3);
    ck_assert_int_eq(memcmp(q->data, a, 3), 0);
    ck_assert_uint_eq(dfq_model_find(out, n, DFQ_MODEL_META)->size, sizeof meta - 1);
    ck_assert_ptr_null(dfq_model_find(out, n, 99));
    ck_assert_int_eq(dfq_model_unpack(buf, len, out, 2, &n), DFQ_ERR_MALFORMED);
    dfq_free(buf);
}
END_TEST

/* The META section's one writer and reader: what dfq_model_meta_format writes reads back
 * through a packed file; keys count only at a line's start; absent keys, non-numbers,
 * overflow, text without a final newline or NUL, and a damaged file give -1. */
START_TEST(meta_written_and_read)
{
    const dfq_model_meta in = {7, 1234, 1200};
    char text[DFQ_MODEL_META_MAX];
    int len = dfq_model_meta_format(&in, text, sizeof text);
    ck_assert_str_eq(text, "generation=7\nobservations=1234\ntransitions=1200\n");
    ck_assert_int_eq(len, (int)strlen(text));
    char small[20];
    ck_assert_int_eq(dfq_model_meta_format(&in, small, sizeof small), DFQ_ERR_SIZE);
    const dfq_model_meta negative = {-1, 0, 0};
    ck_assert_int_eq(dfq_model_meta_format(&negative, text, sizeof text), DFQ_ERR_INVALID);
    len = dfq_model_meta_format(&in, text, sizeof text);

    const uint8_t net[] = {9};
    dfq_model_section s[2] = {{DFQ_MODEL_NET, net, 1}, {DFQ_MODEL_META, (const uint8_t *)text, (size_t)len}};
    uint8_t *buf = NULL;
    size_t blen = 0;
    ck_assert_int_eq(dfq_model_pack(s, 2, &buf, &blen), DFQ_OK);
    dfq_model_meta out;
    ck_assert_int_eq(dfq_model_meta_read(buf, blen, &out), DFQ_OK);
    ck_assert_int_eq(out.generation, 7);
    ck_assert_int_eq(out.observations, 1234);
    ck_assert_int_eq(out.transitions, 1200);
    buf[blen - 1] ^= 1; /* the CRC */
    ck_assert_int_eq(dfq_model_meta_read(buf, blen, &out), DFQ_ERR_CHECKSUM);
    ck_assert_int_eq(out.generation, -1);
    ck_assert_int_eq(out.observations, -1);
    dfq_free(buf);
    /* No META section: every field absent. */
    ck_assert_int_eq(dfq_model_pack(s, 1, &buf, &blen), DFQ_OK);
    ck_assert_int_eq(dfq_model_meta_read(buf, blen, &out), DFQ_OK);
    ck_assert_int_eq(out.generation, -1);
    ck_assert_int_eq(out.transitions, -1);
    dfq_free(buf);

    static const struct {
        const char *text, *key;
        long want;
    } cases[] = {
        {"generation=3\nobservations=8\n", "observations", 8},
        {"generation=3\nobservations=8", "observations", 8}, /* no final newline */
        {"xgeneration=5\ngeneration=6\n", "generation", 6},  /* only at a line's start */
        {"generations=5\n", "generation", -1},
        {"observations=12abc\n", "observations", -1},
        {"observations=-3\n", "observations", -1},
        {"observations=\n", "observations", -1},
        {"observations=99999999999999999999999\n", "observations", -1},
        {"a=1\n\n\nb=2\n", "b", 2},
        {"", "a", -1},
        {"transitions=4\ntransitions=5\n", "transitions", 4}, /* the first line counts */
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        ck_assert_msg(dfq_model_meta_value((const uint8_t *)cases[i].text, strlen(cases[i].text),
                                           cases[i].key) == cases[i].want,
                      "case %zu", i);
    /* The length bounds the scan: a value cut by len reads as its first digits. */
    const char *cut = "generation=12345";
    ck_assert_int_eq(dfq_model_meta_value((const uint8_t *)cut, 13, "generation"), 12);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("model");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, lange2010_file_round_trip_is_bit_exact);
    tcase_add_test(tc, every_truncation_is_reported);
    tcase_add_test(tc, every_flipped_byte_is_reported);
    tcase_add_test(tc, resealed_damage_is_malformed_or_wrong);
    tcase_add_test(tc, allocation_failures_leak_nothing);
    tcase_add_test(tc, sections_pack_and_unpack);
    tcase_add_test(tc, meta_written_and_read);
    suite_add_tcase(s, tc);
    return s;
}
