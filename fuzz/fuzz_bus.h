/* fuzz_bus.h: the input of the targets that call a daemon's own LCM handlers (fuzz_render,
 * fuzz_camera): a sequence of messages, each a u8 selector, a u16 big-endian length and that
 * many bytes. selector % n picks one of the target's n channels; bits 2-3 pick a fingerprint
 * to write over the message's first 8 bytes: 1 the channel's own type (so mutations reach the
 * fields), 2 the next channel's (a wrong-type message), 0 and 3 none. */
#ifndef DFQ_FUZZ_BUS_H
#define DFQ_FUZZ_BUS_H

#include <lcm/lcm.h>

#include "dfq_daemon.h"
#include "fuzz_common.h"

typedef struct fuzz_bus_msg {
    unsigned sel;         /* the selector byte */
    int channel;          /* sel % n */
    uint8_t *bytes;       /* a private copy; free it */
    lcm_recv_buf_t rbuf;  /* as LCM hands it to a handler */
} fuzz_bus_msg;

/* The message at *at (advanced past it) into m, with hashes[i] the fingerprint of channel
 * i's type. 1, or 0 at the end of the input or out of memory. */
static inline int fuzz_bus_next(const uint8_t *data, size_t size, size_t *at, int n, const int64_t *hashes,
                                lcm_t *lcm, fuzz_bus_msg *m)
{
    if (*at + 3 > size)
        return 0;
    m->sel = data[*at];
    size_t len = (size_t)data[*at + 1] << 8 | data[*at + 2];
    *at += 3;
    if (len > size - *at)
        len = size - *at;
    m->channel = (int)(m->sel % (unsigned)n);
    int fp = (int)(m->sel >> 2) & 3;
    m->bytes = fuzz_copy(data + *at, len);
    *at += len;
    if (!m->bytes)
        return 0;
    if (len >= 8 && (fp == 1 || fp == 2)) {
        uint64_t h = (uint64_t)hashes[fp == 1 ? m->channel : (m->channel + 1) % n];
        for (int i = 0; i < 8; i++)
            m->bytes[i] = (uint8_t)(h >> (56 - 8 * i));
    }
    memset(&m->rbuf, 0, sizeof m->rbuf);
    m->rbuf.data = m->bytes;
    m->rbuf.data_size = (uint32_t)len;
    m->rbuf.recv_utime = dfq_daemon_utime_now();
    m->rbuf.lcm = lcm;
    return 1;
}

#endif
