/* dfq_error.h: the library's error codes and their messages, generated from one table.
 *
 * Every lib/ function that can fail returns 0 (DFQ_OK) or one of these negative codes;
 * dfq_strerror() gives a static English sentence for any code. The file functions of lib/
 * turn the operating system's reason for a failure into a code of its own
 * (dfq_error_from_errno: DFQ_ERR_NOT_FOUND, DFQ_ERR_PERMISSION, ...; their messages are the
 * C library's strerror() texts), DFQ_ERR_IO only for a reason without one.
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
    X(DFQ_ERR_NOT_FOUND, -17, "No such file or directory")                             \
    X(DFQ_ERR_PERMISSION, -18, "Permission denied")                                    \
    X(DFQ_ERR_NO_SPACE, -19, "No space left on device")                                \
    X(DFQ_ERR_IS_DIRECTORY, -20, "Is a directory")                                     \
    X(DFQ_ERR_NOT_DIRECTORY, -21, "Not a directory")                                   \
    X(DFQ_ERR_READ_ONLY, -22, "Read-only file system")                                 \
    X(DFQ_ERR_NOT_A_LOG, -30, "not an LCM event log: no intact event in the file")

enum dfq_error {
#define DFQ_ERROR_ENUM(name, value, message) name = value,
    DFQ_ERROR_TABLE(DFQ_ERROR_ENUM)
#undef DFQ_ERROR_ENUM
};

/* The message for an error code; "unknown error" for a value not in the table. Never NULL. */
const char *dfq_strerror(int code);

/* The code for the operating system's reason errno_value (ENOENT: DFQ_ERR_NOT_FOUND, EACCES
 * and EPERM: DFQ_ERR_PERMISSION, ENOSPC and EDQUOT: DFQ_ERR_NO_SPACE, EISDIR, ENOTDIR, EROFS,
 * ENOMEM: DFQ_ERR_NOMEM); DFQ_ERR_IO for any other. */
int dfq_error_from_errno(int errno_value);

/* The symbolic name of an error code ("DFQ_ERR_NOMEM"); "DFQ_ERR_UNKNOWN" if not in the table. */
const char *dfq_error_name(int code);

#endif
