/* camera_client.h: what the camera tests share: an LCM client that collects observations and
 * the screen's and the camera's status and plays the agent (episode starts, actions); their
 * daemons are started with child.h. */
#ifndef CAMERA_CLIENT_H
#define CAMERA_CLIENT_H

#include <stdint.h>

#include <lcm/lcm.h>

#include "bus_wait.h"
#include "dfq_proto.h"

#define CC_MAX_OBS 512
#define CC_MAX_PIXELS (320 * 240)

typedef struct cc_obs {
    int64_t utime, episode;
    int32_t step, width, height;
    int8_t last_action;
    double reward, true_x, true_y, noise_sigma;
    int terminal, timeout, has_true_state;
    uint8_t *pixels; /* width * height, owned */
} cc_obs;

typedef struct cc_client {
    lcm_t *lcm;
    int n_obs;                 /* observations received so far */
    cc_obs obs[CC_MAX_OBS];    /* the first CC_MAX_OBS of them */
    int64_t obs_recv_us[CC_MAX_OBS];
    int n_status;              /* camera status messages */
    char detail[512];          /* the last camera status detail */
    int64_t published;         /* ... its published counter */
    int n_status_lost;         /* camera statuses that reported the source lost */
    dfq_proto_status last[2];  /* the last status of dfq-screen, dfq-camera (no strings) */
    int n_of[2];               /* ... and how many came */
} cc_client;

enum { CC_SCREEN = 0, CC_CAMERA = 1 };

void cc_connect(cc_client *c);
void cc_close(cc_client *c);
/* Handles messages until *counter exceeds `before` or timeout_ms passes: 0 or -1. */
int cc_wait(cc_client *c, const int *counter, int before, int timeout_ms);
/* Handles messages for ms milliseconds. */
void cc_drain(cc_client *c, int ms);
/* Last observation received. */
const cc_obs *cc_last(const cc_client *c);
/* Sends an episode start at (x, y) / an action for the last observation. */
void cc_start_at(cc_client *c, double x, double y);
void cc_act(cc_client *c, int action);
/* Sends an action for (episode, step). */
void cc_act_for(cc_client *c, int64_t episode, int32_t step, int action);
/* Asks every daemon for its status (request id `id`, non-zero) until dfq-screen and
 * dfq-camera answered it (c->last): 0, or -1 after timeout_ms. */
int cc_ask_status(cc_client *c, int64_t id, int timeout_ms);
/* Reads the whole file (for stderr checks) into buf (NUL-terminated). */
void cc_read_file(const char *path, char *buf, size_t size);

#endif
