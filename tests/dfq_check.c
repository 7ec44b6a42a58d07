/* dfq_check.c: main() for every Check test binary: run the file's suite, exit non-zero on failure. */
#include <stdlib.h>

#include "dfq_check.h"

int main(void)
{
    SRunner *runner = srunner_create(dfq_test_suite());
    srunner_run_all(runner, CK_NORMAL);
    int failed = srunner_ntests_failed(runner);
    srunner_free(runner);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
