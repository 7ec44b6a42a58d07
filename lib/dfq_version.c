/* dfq_version.c: the version of the linked library (dfq_version.h). */
#include "dfq_version.h"

const char *dfq_version(void)
{
    return DFQ_VERSION;
}
