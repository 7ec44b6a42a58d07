/* camera_client.c: the LCM test client of the camera tests (camera_client.h). */
#include "camera_client.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dfq_channels.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_episode_control_t.h"
#include "lcmtypes/dfq_status_request_t.h"

/* Both handlers decode through the views of daemons/protocol: the floods and the probe of
 * test_screen_camera reach this client too. */
static void on_obs(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    cc_client *c = user;
    dfq_proto_obs m;
    if (dfq_proto_parse_observation(rbuf->data, rbuf->data_size, &m) != 0)
        return;
    if (c->n_obs < CC_MAX_OBS && m.num_pixels > 0 && m.num_pixels <= CC_MAX_PIXELS) {
        cc_obs *o = &c->obs[c->n_obs];
        *o = (cc_obs){m.utime, m.episode, m.step, m.width, m.height, m.last_action, m.reward, m.true_x, m.true_y,
                      m.noise_sigma, m.terminal, m.timeout, m.has_true_state, malloc((size_t)m.num_pixels)};
        if (o->pixels)
            memcpy(o->pixels, m.pixels, (size_t)m.num_pixels);
        c->obs_recv_us[c->n_obs] = bus_wait_clock_us();
    }
    c->n_obs++;
}

static void on_status(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    cc_client *c = user;
    dfq_proto_status m;
    if (dfq_proto_parse_status(rbuf->data, rbuf->data_size, &m) != 0)
        return;
    for (int k = 0; k < 2; k++)
        if (strcmp(m.daemon, k == CC_SCREEN ? "screen" : "camera") == 0) {
            c->last[k] = m;
            c->last[k].daemon = c->last[k].detail = NULL; /* they point into LCM's buffer */
            c->n_of[k]++;
        }
    if (strcmp(m.daemon, "camera") == 0) {
        snprintf(c->detail, sizeof c->detail, "%s", m.detail);
        c->published = m.published;
        if (strstr(c->detail, "source lost"))
            c->n_status_lost++;
        c->n_status++;
    }
}

void cc_connect(cc_client *c)
{
    memset(c, 0, sizeof *c);
    c->lcm = lcm_create(NULL);
    if (!c->lcm)
        return;
    lcm_subscription_t *s = lcm_subscribe(c->lcm, DFQ_CHANNEL_OBSERVATION, on_obs, c);
    lcm_subscription_set_queue_capacity(s, 1000);
    lcm_subscribe(c->lcm, DFQ_CHANNEL_STATUS, on_status, c);
}

void cc_close(cc_client *c)
{
    if (c->lcm)
        lcm_destroy(c->lcm);
    for (int k = 0; k < CC_MAX_OBS && k < c->n_obs; k++)
        free(c->obs[k].pixels);
    memset(c, 0, sizeof *c);
}

int cc_wait(cc_client *c, const int *counter, int before, int timeout_ms)
{
    return bus_wait_count(c->lcm, counter, before, timeout_ms);
}

void cc_drain(cc_client *c, int ms)
{
    bus_wait_drain(c->lcm, ms);
}

const cc_obs *cc_last(const cc_client *c)
{
    int k = c->n_obs < CC_MAX_OBS ? c->n_obs : CC_MAX_OBS;
    return k ? &c->obs[k - 1] : NULL;
}

void cc_start_at(cc_client *c, double x, double y)
{
    dfq_episode_control_t m = {0, 0, DFQ_EPISODE_CONTROL_T_START_AT, x, y, 0, 0};
    dfq_episode_control_t_publish(c->lcm, DFQ_CHANNEL_EPISODE_CONTROL, &m);
}

void cc_act_for(cc_client *c, int64_t episode, int32_t step, int action)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    dfq_action_t a = {(int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000, episode, step, (int8_t)action};
    dfq_action_t_publish(c->lcm, DFQ_CHANNEL_ACTION, &a);
}

void cc_act(cc_client *c, int action)
{
    const cc_obs *o = cc_last(c);
    cc_act_for(c, o ? o->episode : 0, o ? o->step : 0, action);
}

int cc_ask_status(cc_client *c, int64_t id, int timeout_ms)
{
    static char every[] = "";
    dfq_status_request_t r = {0, every, id};
    int64_t end = bus_wait_clock_us() + (int64_t)timeout_ms * 1000, next = 0;
    while (c->last[CC_SCREEN].request_id != id || c->last[CC_CAMERA].request_id != id) {
        int64_t now = bus_wait_clock_us();
        if (now >= end)
            return -1;
        if (now >= next) {
            dfq_status_request_t_publish(c->lcm, DFQ_CHANNEL_STATUS_REQUEST, &r);
            next = now + 300000;
        }
        lcm_handle_timeout(c->lcm, 20);
    }
    return 0;
}

void cc_read_file(const char *path, char *buf, size_t size)
{
    buf[0] = 0;
    FILE *f = fopen(path, "r");
    if (!f)
        return;
    size_t n = fread(buf, 1, size - 1, f);
    buf[n] = 0;
    fclose(f);
}
