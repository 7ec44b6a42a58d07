/* dfq_model.h: the versioned, checksummed binary model file, in a file or a memory buffer.
 *
 * Layout (all integers little-endian, floats IEEE-754 binary32 little-endian):
 *   offset 0   8 bytes  magic "DFQMODEL"
 *          8   u32      format version (DFQ_MODEL_VERSION)
 *         12   u32      number of sections
 *         16   u64      total length of the file in bytes, trailer included
 *         24   sections, each: u32 kind, u32 reserved (0), u64 payload length, payload
 *    end - 4   u32      CRC-32 (IEEE, as zlib) of every byte before it
 * Section kinds: DFQ_MODEL_NET (a network), DFQ_MODEL_QFUNCTION (a fitted Q-function,
 * dfq_fqi.h), DFQ_MODEL_META (text, key=value lines: dfq_model_meta). A network payload is
 *   u32 n_layers; per layer 6 x i32: kind, in_w, in_h, out_w, out_h, window;
 *   u64 n_params; n_params x f32: the parameters in canonical order (dfq_layer.h),
 *   layer after layer, each layer's weights then its biases.
 * A reader rejects, each with its own code: a buffer shorter than the header or than the total
 * length (DFQ_ERR_TRUNCATED), a wrong magic (DFQ_ERR_BAD_MAGIC), another version
 * (DFQ_ERR_VERSION), a CRC mismatch (DFQ_ERR_CHECKSUM), impossible fields (DFQ_ERR_MALFORMED),
 * a network other than the expected one (DFQ_ERR_TOPOLOGY). On error nothing stays allocated.
 * A network payload of len bytes must back what it declares before anything is built: all
 * its parameters present, at most DFQ_MODEL_NET_FREE_UNITS + len / 4 units (the inputs of
 * the first layer and the outputs of every layer) and DFQ_MODEL_NET_FREE_CONNECTIONS +
 * 16 len connections (shared weights give a convolution many connections per parameter);
 * else DFQ_ERR_MALFORMED. So a few bytes cannot make a loader, or an engine or encoder made
 * from what it loaded, allocate gigabytes. The lange2010 net (5 706 units, 329 212
 * connections in 1.3 MB) is far inside these bounds.
 */
#ifndef DFQ_MODEL_H
#define DFQ_MODEL_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_net.h"

#define DFQ_MODEL_VERSION 1u
#define DFQ_MODEL_MAX_SECTIONS 16
#define DFQ_MODEL_NET_FREE_UNITS 65536u          /* units any network payload may have */
#define DFQ_MODEL_NET_FREE_CONNECTIONS 4194304u  /* connections any network payload may have */

enum dfq_model_kind { DFQ_MODEL_NET = 1, DFQ_MODEL_QFUNCTION = 2, DFQ_MODEL_META = 3 };

typedef struct dfq_model_section {
    uint32_t kind;
    const uint8_t *data; /* payload */
    size_t size;
} dfq_model_section;

/* Packs n sections into a new buffer *out (free with dfq_free) of *out_len bytes. */
int dfq_model_pack(const dfq_model_section *sections, int n, uint8_t **out, size_t *out_len);
/* Checks a packed buffer and lists its sections (pointing into buf) in sections[max]. */
int dfq_model_unpack(const uint8_t *buf, size_t len, dfq_model_section *sections, int max, int *n);
/* The first section of a kind, or NULL. */
const dfq_model_section *dfq_model_find(const dfq_model_section *sections, int n, uint32_t kind);

/* The META section: text lines "key=value\n" with non-negative decimal values. The DFQ loop
 * writes the three below (dfq_loop_model); every reader of a model's META goes through
 * dfq_model_meta_read or dfq_model_meta_value. A field of -1 is absent. */
typedef struct dfq_model_meta {
    long generation;   /* the autoencoder generation of the model */
    long observations; /* observations stored when it was made */
    long transitions;  /* transitions stored when it was made */
} dfq_model_meta;

#define DFQ_MODEL_META_MAX 256 /* bytes dfq_model_meta_format may need, NUL included */

/* Writes "generation=G\nobservations=N\ntransitions=T\n" into text[cap] (NUL-terminated)
 * and returns its length (without the NUL); DFQ_ERR_INVALID for a negative field,
 * DFQ_ERR_SIZE if cap is too small. */
int dfq_model_meta_format(const dfq_model_meta *meta, char *text, size_t cap);
/* The value of `key` in META text data[len] (not NUL-terminated; untrusted): the digits after
 * "key=" at the start of a line, up to the line's end; -1 if no line has the key or its
 * value is not a plain decimal number below LONG_MAX (the first such line counts). */
long dfq_model_meta_value(const uint8_t *data, size_t len, const char *key);
/* The META fields of a packed model buffer[len] (each -1 when absent, all -1 without a META
 * section). Returns 0 or dfq_model_unpack's error, with every field -1. */
int dfq_model_meta_read(const uint8_t *buf, size_t len, dfq_model_meta *meta);

/* A network section's payload: encode into a new buffer; decode into a new network. With
 * `expect` not NULL, a network of another topology is DFQ_ERR_TOPOLOGY. */
int dfq_model_net_encode(const dfq_net *net, uint8_t **out, size_t *out_len);
int dfq_model_net_decode(const uint8_t *data, size_t len, const dfq_net *expect, dfq_net **out);

/* A model file holding one network (a section DFQ_MODEL_NET), as a buffer or a file. */
int dfq_model_save_net_buffer(const dfq_net *net, uint8_t **out, size_t *out_len);
int dfq_model_load_net_buffer(const uint8_t *buf, size_t len, const dfq_net *expect, dfq_net **out);
int dfq_model_save_net(const dfq_net *net, const char *path);
int dfq_model_load_net(const char *path, const dfq_net *expect, dfq_net **out);

/* Writes len bytes to path atomically: into "path.tmp", flushed to disk (fsync), then renamed
 * over path, so a reader sees the old file or the new one, never half of one. Fails with the
 * code of the operating system's reason (dfq_error_from_errno: DFQ_ERR_NOT_FOUND,
 * DFQ_ERR_PERMISSION, DFQ_ERR_NO_SPACE, DFQ_ERR_READ_ONLY, ...; DFQ_ERR_IO for another). */
int dfq_model_write_file(const char *path, const uint8_t *buf, size_t len);
/* Reads a whole regular file into a new buffer (free with dfq_free). Fails with the code of
 * the operating system's reason as dfq_model_write_file, DFQ_ERR_IS_DIRECTORY for a folder,
 * DFQ_ERR_MALFORMED for another kind of file (a device, a pipe), DFQ_ERR_TRUNCATED if it
 * shrank while being read, or DFQ_ERR_NOMEM. */
int dfq_model_read_file(const char *path, uint8_t **out, size_t *out_len);

#endif
