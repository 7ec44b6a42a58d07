/* dfq_error.c: messages and names for the codes of dfq_error.h, expanded from its table. */
#include "dfq_error.h"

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
