/* make_portable_codes.c: writes tests/data/portable-codes.txt, what a policy model file makes
 * of the fixed images of portable_fixture.c, for test_portable.c to compare against on other
 * targets. Run on x86-64: make_portable_codes tests/data/portable-policy.dfq > FILE
 * (docs/embedded.md). Exit 2 on usage errors, 1 on failures. */
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_kernel.h"
#include "dfq_model.h"
#include "dfq_world.h"
#include "portable_fixture.h"

int main(int argc, char **argv)
{
    if (argc != 2 || argv[1][0] == '-') { /* no options: -h, --help or any other shows the usage */
        fprintf(argc == 2 ? stdout : stderr, "usage: make_portable_codes MODEL.dfq > CODES.txt\n");
        return argc == 2 ? 0 : 2;
    }
    uint8_t *buf = NULL;
    size_t len = 0;
    dfq_policy *p = NULL;
    int generation = -1;
    errno = 0;
    int rc = dfq_model_read_file(argv[1], &buf, &len);
    if (rc) {
        fprintf(stderr, "make_portable_codes: %s: %s\n", argv[1], errno ? strerror(errno) : dfq_strerror(rc));
        return 1;
    }
    rc = dfq_policy_from_model(&p, buf, len, DFQ_WORLD_ACTIONS, 1, &generation);
    dfq_free(buf);
    if (rc) {
        fprintf(stderr, "make_portable_codes: %s: %s\n", argv[1], dfq_strerror(rc));
        return 1;
    }
    printf("# portable-codes.txt: what portable-policy.dfq makes of the fixed images of\n"
           "# tests/portable_fixture.c, written by make_portable_codes (docs/embedded.md)\n"
           "# with the %s kernels.\n",
           dfq_kernel_isa_name(dfq_kernel_isa_best()));
    printf("generation %d\n# image x y sigma crc32 action value code...\n", generation);
    for (int i = 0; i < PORTABLE_IMAGES && !rc; i++) {
        portable_result r;
        rc = portable_result_of(p, i, &r);
        if (rc)
            break;
        printf("image %d %.17g %.17g %.17g 0x%08x %d %.17g", i, r.x, r.y, r.sigma, (unsigned)r.crc,
               r.action, r.value);
        for (size_t j = 0; j < dfq_policy_code_size(p); j++)
            printf(" %.9g", (double)r.code[j]);
        printf("\n");
    }
    dfq_policy_destroy(p);
    if (rc) {
        fprintf(stderr, "make_portable_codes: %s\n", dfq_strerror(rc));
        return 1;
    }
    return 0;
}
