/* bus_samples.c: the valid message of every channel (bus_samples.h). */
#include "bus_samples.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_channels.h"
#include "dfq_proto.h"
#include "dfq_task.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_drawn_t.h"
#include "lcmtypes/dfq_episode_control_t.h"
#include "lcmtypes/dfq_evaluation_t.h"
#include "lcmtypes/dfq_fleet_transition_t.h"
#include "lcmtypes/dfq_model_chunk_t.h"
#include "lcmtypes/dfq_model_request_t.h"
#include "lcmtypes/dfq_model_t.h"
#include "lcmtypes/dfq_observation_t.h"
#include "lcmtypes/dfq_robot_ack_t.h"
#include "lcmtypes/dfq_status_request_t.h"
#include "lcmtypes/dfq_status_t.h"
#include "lcmtypes/dfq_trainer_state_t.h"
#include "lcmtypes/dfq_transition_t.h"
#include "lcmtypes/dfq_update_t.h"

#define ENCODE(T, msg, s, name)                                                                                        \
    do {                                                                                                               \
        (s)->channel = (name);                                                                                         \
        (s)->size = T##_encoded_size(msg);                                                                             \
        (s)->bytes = malloc((size_t)(s)->size);                                                                        \
        if (!(s)->bytes || T##_encode((s)->bytes, 0, (s)->size, msg) != (s)->size) {                                   \
            fprintf(stderr, "bus_samples: cannot encode %s\n", (name));                                                \
            exit(1);                                                                                                   \
        }                                                                                                              \
    } while (0)

void bus_samples_make(bus_sample s[BUS_SAMPLES])
{
    static uint8_t px[900], data[100];
    static char who[] = "flood", detail[] = "idle";
    for (int i = 0; i < 900; i++)
        px[i] = (uint8_t)(i * 7);
    dfq_episode_control_t c = {1, 7, DFQ_EPISODE_CONTROL_T_START_AT, 1.5, 1.5, 0, 0};
    ENCODE(dfq_episode_control_t, &c, &s[0], DFQ_CHANNEL_EPISODE_CONTROL);
    dfq_action_t a = {1, 7, 3, 2};
    ENCODE(dfq_action_t, &a, &s[1], DFQ_CHANNEL_ACTION);
    dfq_status_request_t sr = {1, who, 99};
    ENCODE(dfq_status_request_t, &sr, &s[2], DFQ_CHANNEL_STATUS_REQUEST);
    dfq_observation_t o = {1, 7, 3, 1, -1.0, 0, 0, 30, 30, 900, px, 0.1, 5, 1, 1.5, 1.5};
    dfq_transition_t t = {1, 1000000, o, 2, -1.0, o, 0, 0};
    ENCODE(dfq_transition_t, &t, &s[3], DFQ_CHANNEL_TRANSITION);
    dfq_model_request_t mr = {1, 5, 0, 131072};
    ENCODE(dfq_model_request_t, &mr, &s[4], DFQ_CHANNEL_MODEL_REQUEST);
    ENCODE(dfq_observation_t, &o, &s[5], DFQ_CHANNEL_OBSERVATION);
    dfq_trainer_state_t ts;
    memset(&ts, 0, sizeof ts);
    ts.stored_seq = 5;
    ENCODE(dfq_trainer_state_t, &ts, &s[6], DFQ_CHANNEL_TRAINER_STATE);
    dfq_model_chunk_t mc = {1, 5, 100, 0x1234, 0, 100, data};
    ENCODE(dfq_model_chunk_t, &mc, &s[7], DFQ_CHANNEL_MODEL_CHUNK);
    dfq_model_t m = {1, 5, 10, 100, data, 0};
    ENCODE(dfq_model_t, &m, &s[8], DFQ_CHANNEL_MODEL);
    dfq_drawn_t d = {1, 3, 7, 2, 1, -1.0, 0, 0, 320, 240, 40, 1, 1.5, 1.5};
    ENCODE(dfq_drawn_t, &d, &s[9], DFQ_CHANNEL_DRAWN);
    dfq_status_t st;
    memset(&st, 0, sizeof st);
    st.daemon = who;
    st.detail = detail;
    ENCODE(dfq_status_t, &st, &s[10], DFQ_CHANNEL_STATUS);
    dfq_update_t u;
    memset(&u, 0, sizeof u);
    u.update = 1;
    ENCODE(dfq_update_t, &u, &s[11], DFQ_CHANNEL_UPDATE);
    int32_t steps[30] = {0};
    dfq_evaluation_t e = {1, 40, -5.5, 30, 12, 30, steps, 3, 2, 400, 399, 120};
    ENCODE(dfq_evaluation_t, &e, &s[12], DFQ_CHANNEL_EVALUATION);
    t.seq = 0; /* a robot's transition: the trainer numbers it */
    dfq_fleet_transition_t f = {1000000, DFQ_FLEET_TRANSITION_T_VERSION, who, 1, t};
    ENCODE(dfq_fleet_transition_t, &f, &s[13], DFQ_CHANNEL_FLEET_TRANSITION);
    static char *robots[] = {who};
    static int64_t stored[] = {3}, covered[] = {2};
    dfq_robot_ack_t ack = {1000000, DFQ_ROBOT_ACK_T_VERSION, 5, 1, robots, stored, covered};
    ENCODE(dfq_robot_ack_t, &ack, &s[14], DFQ_CHANNEL_ROBOT_ACK);
    static dfq_proto_task_message task; /* the maze's, as a world announces it */
    if (dfq_proto_task_describe(&task, dfq_task_maze(), 30, 30, who)) {
        fprintf(stderr, "bus_samples: cannot describe the maze's task\n");
        exit(1);
    }
    ENCODE(dfq_task2_t, &task.msg, &s[15], DFQ_CHANNEL_TASK);
}

void bus_samples_free(bus_sample s[BUS_SAMPLES])
{
    for (int i = 0; i < BUS_SAMPLES; i++) {
        free(s[i].bytes);
        s[i].bytes = NULL;
    }
}

const bus_sample *bus_sample_of(const bus_sample s[BUS_SAMPLES], const char *channel)
{
    for (int i = 0; i < BUS_SAMPLES; i++)
        if (!strcmp(s[i].channel, channel))
            return &s[i];
    return NULL;
}
