/* dfq_error.c: messages and names for the codes of dfq_error.h, expanded from its table. */
#include "dfq_error.h"

#include <errno.h>

const char *dfq_strerror(int code)
{
    switch (code) {
#define DFQ_ERROR_MESSAGE(name, value, message) \
    case value:                                 \
        return message;
        DFQ_ERROR_TABLE(DFQ_ERROR_MESSAGE)
#undef DFQ_ERROR_MESSAGE
    }
    return "unknown error";
}

const char *dfq_error_name(int code)
{
    switch (code) {
#define DFQ_ERROR_NAME(name, value, message) \
    case value:                              \
        return #name;
        DFQ_ERROR_TABLE(DFQ_ERROR_NAME)
#undef DFQ_ERROR_NAME
    }
    return "DFQ_ERR_UNKNOWN";
}

int dfq_error_from_errno(int errno_value)
{
    switch (errno_value) {
    case ENOENT:
        return DFQ_ERR_NOT_FOUND;
    case EACCES:
    case EPERM:
        return DFQ_ERR_PERMISSION;
    case ENOSPC:
#ifdef EDQUOT
    case EDQUOT:
#endif
        return DFQ_ERR_NO_SPACE;
    case EISDIR:
        return DFQ_ERR_IS_DIRECTORY;
    case ENOTDIR:
        return DFQ_ERR_NOT_DIRECTORY;
    case EROFS:
        return DFQ_ERR_READ_ONLY;
    case ENOMEM:
        return DFQ_ERR_NOMEM;
    }
    return DFQ_ERR_IO;
}
