/* dfq_error.h: the library's error codes and their messages, generated from one table.
 *
 * Every lib/ function that can fail returns 0 (DFQ_OK) or one of these negative codes;
 * dfq_strerror() gives a static English sentence for any code.
 */
#ifndef DFQ_ERROR_H
#define DFQ_ERROR_H

/* X(name, value, message): the single source of codes and strings. */
#define DFQ_ERROR_TABLE(X)                                                              \
    X(DFQ_OK, 0, "success")                                                             \
    X(DFQ_ERR_NOMEM, -1, "out of memory")                                               \
    X(DFQ_ERR_INVALID, -2, "invalid argument")                                          \
    X(DFQ_ERR_IO, -3, "input/output error")                                             \
    X(DFQ_ERR_TRUNCATED, -4, "data truncated: the file or buffer ends too early")       \
    X(DFQ_ERR_BAD_MAGIC, -5, "not a DFQ model file (bad magic number)")                 \
    X(DFQ_ERR_VERSION, -6, "unsupported model file format version")                     \
    X(DFQ_ERR_CHECKSUM, -7, "checksum mismatch: the data is corrupt")                   \
    X(DFQ_ERR_TOPOLOGY, -8, "network topology does not match the expected one")         \
    X(DFQ_ERR_MALFORMED, -9, "malformed data: a field holds an impossible value")       \
    X(DFQ_ERR_SIZE, -10, "size mismatch between arguments")                             \
    X(DFQ_ERR_THREAD, -11, "could not start a worker thread")                           \
    X(DFQ_ERR_STATE, -12, "operation not valid in the object's current state")          \
    X(DFQ_ERR_NOT_CONVERGED, -13, "iteration cap reached before convergence")          \
    X(DFQ_ERR_EMPTY, -14, "no data: the operation needs at least one sample")          \
    X(DFQ_ERR_RENDER, -15, "off-screen rendering (OSMesa/OpenGL) failed")              \
    X(DFQ_ERR_LCM, -16, "LCM communication failed")                                    \
    X(DFQ_ERR_NOT_A_LOG, -30, "not an LCM event log: no intact event in the file")

enum dfq_error {
#define DFQ_ERROR_ENUM(name, value, message) name = value,
    DFQ_ERROR_TABLE(DFQ_ERROR_ENUM)
#undef DFQ_ERROR_ENUM
};

/* The message for an error code; "unknown error" for a value not in the table. Never NULL. */
const char *dfq_strerror(int code);

/* The symbolic name of an error code ("DFQ_ERR_NOMEM"); "DFQ_ERR_UNKNOWN" if not in the table. */
const char *dfq_error_name(int code);

#endif
