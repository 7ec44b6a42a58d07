/* daemon_peer.h: the test's side of the bus to one daemon under test (dfq-trainer or
 * dfq-agent), shared by test_trainer_inputs.c and test_agent_inputs.c: an LCM handle that
 * follows the daemon's status_t, fresh status on request, waiting and draining, spawning and
 * stopping the daemon (killed by the fixture kill_daemon if a check fails), and the forged
 * messages both tests send (a poisoned status_request_t, the maze's task); checks of the
 * daemons' command lines. */
#ifndef DAEMON_PEER_H
#define DAEMON_PEER_H

#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#include <lcm/lcm.h>

#include "dfq_world.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_model_request_t.h"
#include "lcmtypes/dfq_status_t.h"
#include "lcmtypes/dfq_task2_t.h"
#include "lcmtypes/dfq_trainer_state_t.h"

/* What the test has heard on the bus, and plays back (the fields below `daemon` are filled by
 * the handlers each test subscribes). */
typedef struct bus {
    lcm_t *lcm;
    const char *daemon; /* whose status we follow */
    int n_status;
    dfq_status_t st;
    char detail[256];
    int64_t next_request;
    /* the trainer's acknowledgements */
    int n_states;
    dfq_trainer_state_t ts;
    /* the fake world */
    int auto_serve;
    dfq_world_episode ep;
    int64_t episode;
    int n_controls, n_actions;
    dfq_action_t action; /* the last one */
    /* what the agent publishes */
    int64_t n_transitions, max_seq, contig; /* contig: 1..contig all seen (as a trainer acknowledges) */
    uint8_t seen[1 << 16];
    int auto_ack;          /* acknowledge 1..contig as the trainer would */
    dfq_trainer_state_t ack;
    int n_requests;
    dfq_model_request_t request;
    /* a model served in chunks on request, as the trainer does */
    const uint8_t *serve;
    size_t serve_len;
    int64_t serve_id;
} bus;

extern pid_t running; /* the daemon under test, killed by the fixture if a check fails */

/* Waits until *counter > before while handling the bus: 0, or -1 after timeout_ms. */
int wait_count(bus *b, const int *counter, int before, int timeout_ms);
/* Handles the bus for ms milliseconds. */
void drain(bus *b, int ms);
/* Asks the daemon for its status and waits for the answer to that request (into b->st). */
void fresh_status(bus *b);
/* The one bus of the test, following the status of `daemon` ("trainer", "agent"). */
bus *open_bus(const char *daemon);
/* The fixture's teardown: kills the daemon still running. */
void kill_daemon(void);
/* A status_request_t whose string length is negative. */
void publish_poisoned_status_request(bus *b);
/* Closes the bus, sends the daemon SIGTERM and checks that it exits with status 0. */
void stop(bus *b, pid_t pid, const char *name);
/* Starts bin with argv (it dies with the test): its pid, also in `running`. */
pid_t spawn(const char *bin, char *const argv[]);
/* The fake world's task: the maze in width x height images from world `world`, changed by
 * `forge` (may be NULL) before it is published. */
void publish_task(bus *b, const char *world, int width, int height, void (*forge)(dfq_task2_t *));
/* Runs `bin args` (args: words separated by spaces) and checks that it exits 2. */
void check_usage_error(const char *bin, const char *args);
/* Checks that `bin --help` mentions `word`. */
void check_help_mentions(const char *bin, const char *word);

#endif
