/* bus_samples.h: one valid encoding of the message type of every channel (dfq_channels.h),
 * for the test senders that forge bad messages out of good ones (dfq-flood, dfq-probe). */
#ifndef BUS_SAMPLES_H
#define BUS_SAMPLES_H

#include <stdint.h>

typedef struct bus_sample {
    const char *channel;
    uint8_t *bytes; /* owned */
    int size;
} bus_sample;

#define BUS_SAMPLES 16

/* Encodes the samples (observations of 30 x 30 pixels, as dfq-render's; DFQ_TASK's the
 * maze's task2_t of world "flood", dfq_proto_task_describe); exits 1 if out of memory. */
void bus_samples_make(bus_sample s[BUS_SAMPLES]);
void bus_samples_free(bus_sample s[BUS_SAMPLES]);
/* The sample of channel, or NULL. */
const bus_sample *bus_sample_of(const bus_sample s[BUS_SAMPLES], const char *channel);

#endif
