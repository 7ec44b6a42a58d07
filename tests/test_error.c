/* test_error.c: every error code has a distinct message and name; unknown codes are handled;
 * the operating system's reasons map to codes with strerror's text (the allocator's tests are
 * in test_alloc.c). */
#include "dfq_check.h"
#include <errno.h>
#include <string.h>

#include "dfq_error.h"

static const int all_codes[] = {
#define CODE(name, value, message) name,
    DFQ_ERROR_TABLE(CODE)
#undef CODE
};

START_TEST(messages_are_distinct)
{
    size_t n = sizeof all_codes / sizeof all_codes[0];
    ck_assert_uint_ge(n, 10);
    for (size_t i = 0; i < n; i++) {
        ck_assert_int_le(all_codes[i], 0);
        ck_assert_str_ne(dfq_strerror(all_codes[i]), "unknown error");
        for (size_t j = 0; j < i; j++) {
            ck_assert_int_ne(all_codes[i], all_codes[j]);
            ck_assert_str_ne(dfq_strerror(all_codes[i]), dfq_strerror(all_codes[j]));
        }
    }
    ck_assert_str_eq(dfq_strerror(DFQ_ERR_NOMEM), "out of memory");
    ck_assert_str_eq(dfq_error_name(DFQ_ERR_CHECKSUM), "DFQ_ERR_CHECKSUM");
    ck_assert_str_eq(dfq_strerror(-12345), "unknown error");
    ck_assert_str_eq(dfq_error_name(42), "DFQ_ERR_UNKNOWN");
}
END_TEST

START_TEST(operating_system_reasons_keep_their_text)
{
    static const int reasons[] = {ENOENT, EACCES, ENOSPC, EISDIR, ENOTDIR, EROFS};
    for (size_t i = 0; i < sizeof reasons / sizeof reasons[0]; i++)
        ck_assert_str_eq(dfq_strerror(dfq_error_from_errno(reasons[i])), strerror(reasons[i]));
    ck_assert_int_eq(dfq_error_from_errno(EPERM), DFQ_ERR_PERMISSION);
    ck_assert_int_eq(dfq_error_from_errno(EDQUOT), DFQ_ERR_NO_SPACE);
    ck_assert_int_eq(dfq_error_from_errno(ENOMEM), DFQ_ERR_NOMEM);
    ck_assert_int_eq(dfq_error_from_errno(EIO), DFQ_ERR_IO);
    ck_assert_int_eq(dfq_error_from_errno(0), DFQ_ERR_IO);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("error");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, messages_are_distinct);
    tcase_add_test(tc, operating_system_reasons_keep_their_text);
    tcase_set_timeout(tc, 120);
    suite_add_tcase(s, tc);
    return s;
}
