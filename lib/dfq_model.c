/* dfq_model.c: packing, checking and unpacking model files (layout in dfq_model.h). */
#include "dfq_model.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dfq_alloc.h"
#include "dfq_crc32.h"
#include "dfq_error.h"

static const uint8_t model_magic[8] = {'D', 'F', 'Q', 'M', 'O', 'D', 'E', 'L'};
#define HEADER_BYTES 24u
#define SECTION_HEADER_BYTES 16u
#define TRAILER_BYTES 4u

static void put_u32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static void put_u64(uint8_t *p, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t get_u64(const uint8_t *p)
{
    return (uint64_t)get_u32(p) | (uint64_t)get_u32(p + 4) << 32;
}

int dfq_model_pack(const dfq_model_section *sections, int n, uint8_t **out, size_t *out_len)
{
    *out = NULL;
    *out_len = 0;
    if (n < 0 || n > DFQ_MODEL_MAX_SECTIONS || (n > 0 && !sections))
        return DFQ_ERR_INVALID;
    size_t total = HEADER_BYTES + TRAILER_BYTES;
    for (int i = 0; i < n; i++) {
        if (!sections[i].data && sections[i].size)
            return DFQ_ERR_INVALID;
        if (sections[i].size > SIZE_MAX / 2 - total - SECTION_HEADER_BYTES)
            return DFQ_ERR_INVALID;
        total += SECTION_HEADER_BYTES + sections[i].size;
    }
    uint8_t *buf = dfq_alloc(total);
    if (!buf)
        return DFQ_ERR_NOMEM;
    memcpy(buf, model_magic, sizeof model_magic);
    put_u32(buf + 8, DFQ_MODEL_VERSION);
    put_u32(buf + 12, (uint32_t)n);
    put_u64(buf + 16, total);
    size_t at = HEADER_BYTES;
    for (int i = 0; i < n; i++) {
        put_u32(buf + at, sections[i].kind);
        put_u32(buf + at + 4, 0);
        put_u64(buf + at + 8, sections[i].size);
        if (sections[i].size)
            memcpy(buf + at + SECTION_HEADER_BYTES, sections[i].data, sections[i].size);
        at += SECTION_HEADER_BYTES + sections[i].size;
    }
    put_u32(buf + at, dfq_crc32(0, buf, at));
    *out = buf;
    *out_len = total;
    return DFQ_OK;
}

int dfq_model_unpack(const uint8_t *buf, size_t len, dfq_model_section *sections, int max, int *n)
{
    *n = 0;
    if (!buf && len)
        return DFQ_ERR_INVALID;
    if (len < sizeof model_magic)
        return DFQ_ERR_TRUNCATED;
    if (memcmp(buf, model_magic, sizeof model_magic) != 0)
        return DFQ_ERR_BAD_MAGIC;
    if (len < HEADER_BYTES + TRAILER_BYTES)
        return DFQ_ERR_TRUNCATED;
    if (get_u32(buf + 8) != DFQ_MODEL_VERSION)
        return DFQ_ERR_VERSION;
    uint64_t total = get_u64(buf + 16);
    if (total > len)
        return DFQ_ERR_TRUNCATED;
    if (total < len || total < HEADER_BYTES + TRAILER_BYTES)
        return DFQ_ERR_MALFORMED;
    size_t body = len - TRAILER_BYTES;
    if (dfq_crc32(0, buf, body) != get_u32(buf + body))
        return DFQ_ERR_CHECKSUM;
    uint32_t count = get_u32(buf + 12);
    if (count > DFQ_MODEL_MAX_SECTIONS || (int)count > max)
        return DFQ_ERR_MALFORMED;
    size_t at = HEADER_BYTES;
    for (uint32_t i = 0; i < count; i++) {
        if (body - at < SECTION_HEADER_BYTES)
            return DFQ_ERR_MALFORMED;
        uint64_t size = get_u64(buf + at + 8);
        if (get_u32(buf + at + 4) != 0 || size > body - at - SECTION_HEADER_BYTES)
            return DFQ_ERR_MALFORMED;
        sections[i].kind = get_u32(buf + at);
        sections[i].data = buf + at + SECTION_HEADER_BYTES;
        sections[i].size = (size_t)size;
        at += SECTION_HEADER_BYTES + (size_t)size;
    }
    if (at != body)
        return DFQ_ERR_MALFORMED;
    *n = (int)count;
    return DFQ_OK;
}

const dfq_model_section *dfq_model_find(const dfq_model_section *sections, int n, uint32_t kind)
{
    for (int i = 0; i < n; i++)
        if (sections[i].kind == kind)
            return &sections[i];
    return NULL;
}

int dfq_model_meta_format(const dfq_model_meta *meta, char *text, size_t cap)
{
    if (!meta || !text || meta->generation < 0 || meta->observations < 0 || meta->transitions < 0)
        return DFQ_ERR_INVALID;
    int n = snprintf(text, cap, "generation=%ld\nobservations=%ld\ntransitions=%ld\n",
                     meta->generation, meta->observations, meta->transitions);
    if (n < 0 || (size_t)n >= cap)
        return DFQ_ERR_SIZE;
    return n;
}

long dfq_model_meta_value(const uint8_t *data, size_t len, const char *key)
{
    if (!data || !key)
        return -1;
    const size_t klen = strlen(key);
    for (size_t line = 0; line < len;) {
        size_t end = line;
        while (end < len && data[end] != '\n')
            end++;
        if (end - line > klen && memcmp(data + line, key, klen) == 0 && data[line + klen] == '=') {
            size_t i = line + klen + 1;
            long v = 0;
            if (i == end)
                return -1;
            for (; i < end; i++) {
                if (data[i] < '0' || data[i] > '9' || v > (LONG_MAX - 9) / 10)
                    return -1;
                v = v * 10 + (data[i] - '0');
            }
            return v;
        }
        line = end + 1;
    }
    return -1;
}

int dfq_model_meta_read(const uint8_t *buf, size_t len, dfq_model_meta *meta)
{
    meta->generation = meta->observations = meta->transitions = -1;
    dfq_model_section s[DFQ_MODEL_MAX_SECTIONS];
    int n = 0, rc = dfq_model_unpack(buf, len, s, DFQ_MODEL_MAX_SECTIONS, &n);
    const dfq_model_section *m = rc ? NULL : dfq_model_find(s, n, DFQ_MODEL_META);
    if (m) {
        meta->generation = dfq_model_meta_value(m->data, m->size, "generation");
        meta->observations = dfq_model_meta_value(m->data, m->size, "observations");
        meta->transitions = dfq_model_meta_value(m->data, m->size, "transitions");
    }
    return rc;
}

#define LAYER_FIELDS 6

int dfq_model_net_encode(const dfq_net *net, uint8_t **out, size_t *out_len)
{
    *out = NULL;
    *out_len = 0;
    if (!net)
        return DFQ_ERR_INVALID;
    size_t len = 4 + (size_t)net->n_layers * LAYER_FIELDS * 4 + 8 + net->n_params * 4;
    uint8_t *buf = dfq_alloc(len), *p = buf;
    if (!buf)
        return DFQ_ERR_NOMEM;
    put_u32(p, (uint32_t)net->n_layers);
    p += 4;
    for (int l = 0; l < net->n_layers; l++) {
        const dfq_layer_spec *s = &net->layers[l].spec;
        const int fields[LAYER_FIELDS] = {s->kind, s->in_w, s->in_h, s->out_w, s->out_h, s->window};
        for (int f = 0; f < LAYER_FIELDS; f++, p += 4)
            put_u32(p, (uint32_t)fields[f]);
    }
    put_u64(p, net->n_params);
    p += 8;
    for (size_t k = 0; k < net->n_params; k++, p += 4) {
        uint32_t bits;
        memcpy(&bits, &net->params[k], 4);
        put_u32(p, bits);
    }
    *out = buf;
    *out_len = len;
    return DFQ_OK;
}

int dfq_model_net_decode(const uint8_t *data, size_t len, const dfq_net *expect, dfq_net **out)
{
    *out = NULL;
    if (!data || len < 4)
        return DFQ_ERR_MALFORMED;
    uint32_t n_layers = get_u32(data);
    if (n_layers < 1 || n_layers > 1024 || (len - 4) / (LAYER_FIELDS * 4) < n_layers)
        return DFQ_ERR_MALFORMED;
    dfq_layer_spec *specs = dfq_alloc(n_layers * sizeof *specs);
    if (!specs)
        return DFQ_ERR_NOMEM;
    const uint8_t *p = data + 4;
    for (uint32_t l = 0; l < n_layers; l++) {
        int f[LAYER_FIELDS];
        for (int i = 0; i < LAYER_FIELDS; i++, p += 4)
            f[i] = (int)get_u32(p);
        specs[l] = (dfq_layer_spec){f[0], f[1], f[2], f[3], f[4], f[5]};
    }
    /* Allocate nothing the bytes cannot back: every parameter the specs declare must be
     * there (4 bytes each), and units and connections stay within the bounds of
     * dfq_model.h, all checked before the network and its tables are built. */
    size_t rest = len - (size_t)(p - data), params = 0, conns = 0, units = 0;
    int ok = 1;
    for (uint32_t l = 0; l < n_layers && ok; l++) {
        size_t k = 0, c = 0;
        ok = dfq_layer_spec_size(&specs[l], &k, &c) == DFQ_OK;
        size_t n_in = (size_t)specs[l].in_w * (size_t)specs[l].in_h;
        size_t n_out = (size_t)specs[l].out_w * (size_t)specs[l].out_h;
        if (l == 0)
            units = n_in;
        /* each term is below 2^32 (dfq_layer.h), so the sums of 1024 layers cannot wrap */
        params += k;
        conns += c;
        units += n_out;
    }
    if (!ok || rest < 8 || (rest - 8) % 4 || (rest - 8) / 4 != params || get_u64(p) != params ||
        units > DFQ_MODEL_NET_FREE_UNITS + len / 4 ||
        conns > DFQ_MODEL_NET_FREE_CONNECTIONS + 16 * (uint64_t)len) {
        dfq_free(specs);
        return DFQ_ERR_MALFORMED;
    }
    dfq_net *net = NULL;
    int rc = dfq_net_create(&net, specs, (int)n_layers);
    dfq_free(specs);
    if (rc == DFQ_ERR_NOMEM)
        return rc;
    if (rc)
        return DFQ_ERR_MALFORMED;
    if (params != net->n_params) { /* dfq_layer_spec_size and dfq_net_create agree */
        dfq_net_destroy(net);
        return DFQ_ERR_MALFORMED;
    }
    if (expect && !dfq_net_same_topology(expect, net)) {
        dfq_net_destroy(net);
        return DFQ_ERR_TOPOLOGY;
    }
    p += 8;
    for (size_t k = 0; k < net->n_params; k++, p += 4) {
        uint32_t bits = get_u32(p);
        memcpy(&net->params[k], &bits, 4);
    }
    *out = net;
    return DFQ_OK;
}

int dfq_model_save_net_buffer(const dfq_net *net, uint8_t **out, size_t *out_len)
{
    *out = NULL;
    *out_len = 0;
    uint8_t *payload = NULL;
    size_t payload_len = 0;
    int rc = dfq_model_net_encode(net, &payload, &payload_len);
    if (rc)
        return rc;
    dfq_model_section section = {DFQ_MODEL_NET, payload, payload_len};
    rc = dfq_model_pack(&section, 1, out, out_len);
    dfq_free(payload);
    return rc;
}

int dfq_model_load_net_buffer(const uint8_t *buf, size_t len, const dfq_net *expect, dfq_net **out)
{
    *out = NULL;
    dfq_model_section sections[DFQ_MODEL_MAX_SECTIONS];
    int n = 0;
    int rc = dfq_model_unpack(buf, len, sections, DFQ_MODEL_MAX_SECTIONS, &n);
    if (rc)
        return rc;
    const dfq_model_section *net = dfq_model_find(sections, n, DFQ_MODEL_NET);
    if (!net)
        return DFQ_ERR_MALFORMED;
    return dfq_model_net_decode(net->data, net->size, expect, out);
}

/* Writes all of buf to fd: 0 or the errno of the failure (ENOSPC for a write of nothing). */
static int write_all(int fd, const uint8_t *buf, size_t len)
{
    size_t done = 0;
    while (done < len) {
        ssize_t w = write(fd, buf + done, len - done);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0)
            return w < 0 ? errno : ENOSPC;
        done += (size_t)w;
    }
    return 0;
}

int dfq_model_write_file(const char *path, const uint8_t *buf, size_t len)
{
    if (!path || (!buf && len))
        return DFQ_ERR_INVALID;
    size_t n = strlen(path);
    char *tmp = dfq_alloc(n + 5);
    if (!tmp)
        return DFQ_ERR_NOMEM;
    memcpy(tmp, path, n);
    memcpy(tmp + n, ".tmp", 5);
    int err = 0;
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0)
        err = errno;
    else {
        err = write_all(fd, buf, len);
        if (!err && fsync(fd) != 0)
            err = errno;
        if (close(fd) != 0 && !err)
            err = errno;
        if (!err && rename(tmp, path) != 0)
            err = errno;
        if (err)
            unlink(tmp);
    }
    dfq_free(tmp);
    if (err)
        errno = err; /* also for a caller that reports errno itself */
    return err ? dfq_error_from_errno(err) : DFQ_OK;
}

int dfq_model_read_file(const char *path, uint8_t **out, size_t *out_len)
{
    *out = NULL;
    *out_len = 0;
    if (!path)
        return DFQ_ERR_INVALID;
    int fd = open(path, O_RDONLY);
    if (fd < 0)
        return dfq_error_from_errno(errno);
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        int rc = fstat(fd, &st) != 0 ? dfq_error_from_errno(errno)
                 : S_ISDIR(st.st_mode) ? DFQ_ERR_IS_DIRECTORY : DFQ_ERR_MALFORMED;
        close(fd);
        return rc;
    }
    size_t size = (size_t)st.st_size;
    uint8_t *buf = dfq_alloc(size ? size : 1);
    if (!buf) {
        close(fd);
        return DFQ_ERR_NOMEM;
    }
    size_t done = 0;
    int err = 0;
    while (done < size) {
        ssize_t r = read(fd, buf + done, size - done);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0) {
            err = r < 0 ? errno : 0;
            break;
        }
        done += (size_t)r;
    }
    close(fd);
    if (done != size) {
        dfq_free(buf);
        return err ? dfq_error_from_errno(err) : DFQ_ERR_TRUNCATED;
    }
    *out = buf;
    *out_len = done;
    return DFQ_OK;
}

int dfq_model_save_net(const dfq_net *net, const char *path)
{
    uint8_t *buf = NULL;
    size_t len = 0;
    int rc = dfq_model_save_net_buffer(net, &buf, &len);
    if (!rc)
        rc = dfq_model_write_file(path, buf, len);
    dfq_free(buf);
    return rc;
}

int dfq_model_load_net(const char *path, const dfq_net *expect, dfq_net **out)
{
    *out = NULL;
    uint8_t *buf = NULL;
    size_t len = 0;
    int rc = dfq_model_read_file(path, &buf, &len);
    if (!rc)
        rc = dfq_model_load_net_buffer(buf, len, expect, out);
    dfq_free(buf);
    return rc;
}
