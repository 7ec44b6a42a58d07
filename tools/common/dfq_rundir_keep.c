/* dfq_rundir_keep.c: an output file that already holds something is refused, never
 * overwritten (dfq_rundir.h: dfq_rundir_refuse_existing). */
#include "dfq_rundir.h"

#include <stdio.h>
#include <sys/stat.h>

int dfq_rundir_refuse_existing(const char *program, const char *path, const char *hint)
{
    struct stat st;
    if (stat(path, &st) != 0 || !S_ISREG(st.st_mode) || st.st_size == 0)
        return 0;
    fprintf(stderr, "%s: %s exists already (%lld bytes): %s\n", program, path, (long long)st.st_size, hint);
    return 2;
}
