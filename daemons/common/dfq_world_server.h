/* dfq_world_server.h: the request handling the two world servers share, dfq-render (which
 * renders observations) and dfq-screen (which draws them on a screen): an episode_control_t
 * or action_t from the bus is screened and counted (dfq_daemon_accept), decoded through the
 * views of daemons/protocol and judged against the world's rules and the server's current
 * episode; every refusal is counted and logged as malformed or out of sequence. */
#ifndef DFQ_WORLD_SERVER_H
#define DFQ_WORLD_SERVER_H

#include <stdint.h>

#include <lcm/lcm.h>

#include "dfq_daemon.h"
#include "dfq_world.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_episode_control_t.h"

/* The largest episode_control_t and action_t a world server decodes. */
#define DFQ_WORLD_SERVER_MAX_CONTROL_BYTES 256
#define DFQ_WORLD_SERVER_MAX_ACTION_BYTES 256

/* 1 (and *m) if rbuf is an episode start the server at episode `current` may begin: a known
 * mode, an episode number of 0 (the next) or above `current`, for START_AT a finite start
 * state in a free cell. 0 if it was dropped (and counted). */
int dfq_world_server_control(dfq_daemon_counters *c, const char *daemon, const lcm_recv_buf_t *rbuf,
                             const char *channel, int64_t current, dfq_episode_control_t *m);

/* 1 (and *m) if rbuf is an action_t with an action in 0..3; 0 if it was dropped (counted). */
int dfq_world_server_action(dfq_daemon_counters *c, const char *daemon, const lcm_recv_buf_t *rbuf,
                            const char *channel, dfq_action_t *m);

/* 1 if action m answers the current step of the running episode ep (number `episode`) and
 * the episode has not ended; else 0, counted and logged as out of sequence. */
int dfq_world_server_in_sequence(dfq_daemon_counters *c, const char *daemon, const char *channel,
                                 const dfq_action_t *m, int running, int64_t episode, const dfq_world_episode *ep);

#endif
