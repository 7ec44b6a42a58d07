/* bus_wait.h: the tests' clock and their waits on an LCM bus, one home for the clients of
 * the daemon tests (daemon_peer.c, camera_client.c, test_render_daemon.c) and the bus tools
 * of the test scripts (dfq_flood.c, dfq_probe.c): monotonic time in microseconds, handling
 * the bus until a counter its handlers raise passes a value, and handling it for a while (to
 * see what comes, or that nothing does). */
#ifndef BUS_WAIT_H
#define BUS_WAIT_H

#include <stdint.h>

#include <lcm/lcm.h>

/* CLOCK_MONOTONIC in microseconds. */
int64_t bus_wait_clock_us(void);
/* Handles lcm's messages until *counter > before: 0, or -1 after timeout_ms. */
int bus_wait_count(lcm_t *lcm, const int *counter, int before, int timeout_ms);
/* Handles lcm's messages for ms milliseconds. */
void bus_wait_drain(lcm_t *lcm, int ms);

#endif
