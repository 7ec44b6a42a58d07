/* test_crc32.c: dfq_crc32 against Python's zlib.crc32 (tests/reference/crc32_reference.py,
 * values in crc32_reference.txt): standard check vectors, chaining, a 1 MiB buffer. */
#include "dfq_check.h"
#include <stdint.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_crc32.h"

START_TEST(known_vectors)
{
    static const struct {
        const char *text;
        uint32_t crc;
    } cases[] = {
        {"", 0x00000000u},
        {"a", 0xe8b7be43u},
        {"abc", 0x352441c2u},
        {"123456789", 0xcbf43926u},
        {"The quick brown fox jumps over the lazy dog", 0x414fa339u},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        uint32_t got = dfq_crc32(0, cases[c].text, strlen(cases[c].text));
        ck_assert_msg(got == cases[c].crc, "\"%s\": got 0x%08x want 0x%08x", cases[c].text,
                      (unsigned)got, (unsigned)cases[c].crc);
    }
    unsigned char zeros[32], ones[32];
    memset(zeros, 0, sizeof zeros);
    memset(ones, 0xff, sizeof ones);
    ck_assert_uint_eq(dfq_crc32(0, zeros, sizeof zeros), 0x190a55adu);
    ck_assert_uint_eq(dfq_crc32(0, ones, sizeof ones), 0xff6cab0bu);
    ck_assert_uint_eq(dfq_crc32(0, NULL, 0), 0u);
    ck_assert_uint_eq(dfq_crc32(0x12345678u, NULL, 0), 0x12345678u);
}
END_TEST

START_TEST(chaining_and_large_buffer)
{
    const size_t n = (size_t)1 << 20;
    unsigned char *buf = dfq_alloc(n);
    ck_assert_ptr_nonnull(buf);
    for (size_t i = 0; i < n; i++)
        buf[i] = (unsigned char)((((uint64_t)i * 2654435761u) >> 13) & 0xffu);
    ck_assert_uint_eq(dfq_crc32(0, buf, 1000), 0x5b8f28ceu);
    ck_assert_uint_eq(dfq_crc32(0, buf, n), 0x4091419du);
    /* Any split point gives the same CRC. */
    const size_t splits[] = {0, 1, 7, 1000, 65537, n - 1, n};
    for (size_t s = 0; s < sizeof splits / sizeof splits[0]; s++) {
        uint32_t c = dfq_crc32(0, buf, splits[s]);
        c = dfq_crc32(c, buf + splits[s], n - splits[s]);
        ck_assert_uint_eq(c, 0x4091419du);
    }
    /* A single flipped bit changes the CRC. */
    buf[12345] ^= 0x10;
    ck_assert_uint_ne(dfq_crc32(0, buf, n), 0x4091419du);
    dfq_free(buf);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("crc32");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, known_vectors);
    tcase_add_test(tc, chaining_and_large_buffer);
    suite_add_tcase(s, tc);
    return s;
}
