/* bus_wait.c: the tests' clock and waits on an LCM bus (bus_wait.h). */
#include "bus_wait.h"

#include <time.h>

int64_t bus_wait_clock_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

int bus_wait_count(lcm_t *lcm, const int *counter, int before, int timeout_ms)
{
    int64_t end = bus_wait_clock_us() + (int64_t)timeout_ms * 1000;
    while (*counter <= before) {
        int64_t left = end - bus_wait_clock_us();
        if (left <= 0)
            return -1;
        lcm_handle_timeout(lcm, (int)(left / 1000) + 1);
    }
    return 0;
}

void bus_wait_drain(lcm_t *lcm, int ms)
{
    int64_t end = bus_wait_clock_us() + (int64_t)ms * 1000;
    while (bus_wait_clock_us() < end)
        lcm_handle_timeout(lcm, 10);
}
