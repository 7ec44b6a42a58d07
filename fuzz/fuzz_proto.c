/* fuzz_proto.c: libFuzzer target for the decoding and validation of every message any daemon
 * accepts (daemons/protocol/dfq_proto.h): the allocation-free views of observation_t,
 * transition_t (with dfq_proto_transition_check and the episode boundaries), model_t,
 * model_chunk_t, evaluation_t, status_request_t, trainer_state_t, model_request_t, update_t,
 * action_t, episode_control_t, drawn_t, status_t, task_t and task2_t (with
 * dfq_proto_task_check and the success rule), and a fleet's fleet_transition_t and
 * robot_ack_t (with dfq_proto_robot_ack_check).
 *
 * Input: u8 selector, then the message. selector % 16 picks the type (14: fleet_transition_t,
 * 15: robot_ack_t), except that 32 (bit 5 with the low four bits 0) picks task2_t, the type
 * 16; bit 4 set writes the type's fingerprint over the message's first 8 bytes (so mutations
 * reach the fields).
 *
 * Checks: 0 or DFQ_ERR_MALFORMED; every view's pointers lie inside the message, with the
 * lengths it claims; strings end with their NUL inside the message; a transition that passes
 * the check has images of the stated size, an action in 0..15 and a finite reward; a chunk
 * lies inside its model; evaluation steps read in range; a task that passes its check has
 * actions, an image size and start states in range; a view that accepts re-encodes
 * (lcm-gen's encoder) to exactly the bytes it read.
 */
#include <math.h>

#include "dfq_error.h"
#include "dfq_proto.h"
#include "fuzz_common.h"
#include "lcmtypes/dfq_evaluation_t.h"
#include "lcmtypes/dfq_fleet_transition_t.h"
#include "lcmtypes/dfq_model_chunk_t.h"
#include "lcmtypes/dfq_model_request_t.h"
#include "lcmtypes/dfq_model_t.h"
#include "lcmtypes/dfq_observation_t.h"
#include "lcmtypes/dfq_robot_ack_t.h"
#include "lcmtypes/dfq_status_request_t.h"
#include "lcmtypes/dfq_status_t.h"
#include "lcmtypes/dfq_task2_t.h"
#include "lcmtypes/dfq_task_t.h"
#include "lcmtypes/dfq_trainer_state_t.h"
#include "lcmtypes/dfq_transition_t.h"
#include "lcmtypes/dfq_update_t.h"

static const uint8_t *lo_, *hi_; /* the message being parsed */

static void inside(const uint8_t *p, size_t n)
{
    FUZZ_CHECK(n == 0 || (p && p >= lo_ && p + n <= hi_));
    if (p)
        fuzz_touch(p, n);
}

static void check_obs(const dfq_proto_obs *o)
{
    FUZZ_CHECK(o->num_pixels >= 0);
    inside(o->pixels, (size_t)o->num_pixels);
}

/* A string a view returned: inside the message, its NUL included. */
static void check_string(const char *s)
{
    FUZZ_CHECK(s != NULL);
    inside((const uint8_t *)s, strlen(s) + 1);
}

/* A fixed-size message msg of type T that parse accepted from n bytes: the type's encoded
 * size is n, and its encoding parses back to the same fields. */
#define ROUND_TRIP(T, parse, msg, n)                                                         \
    do {                                                                                     \
        uint8_t out_[512];                                                                   \
        int n_ = T##_encoded_size(msg);                                                      \
        FUZZ_CHECK(n_ == (int)(n) && T##_encode(out_, 0, (int)sizeof out_, msg) == n_);      \
        T again_;                                                                            \
        FUZZ_CHECK(parse(out_, (size_t)n_, &again_) == 0);                                   \
        FUZZ_CHECK(memcmp(&again_, msg, sizeof again_) == 0);                                \
    } while (0)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    unsigned sel = data[0] % 16, reseal = data[0] & 16;
    if (sel == 0 && (data[0] & 32))
        sel = 16; /* task2_t */
    size_t n = size - 1;
    uint8_t *m = fuzz_copy(data + 1, n);
    if (!m)
        return 0;
    const int64_t hashes[17] = {__dfq_observation_t_get_hash(), __dfq_transition_t_get_hash(),
                                __dfq_model_t_get_hash(), __dfq_model_chunk_t_get_hash(),
                                __dfq_evaluation_t_get_hash(), __dfq_status_request_t_get_hash(),
                                __dfq_trainer_state_t_get_hash(), __dfq_model_request_t_get_hash(),
                                __dfq_update_t_get_hash(), __dfq_action_t_get_hash(),
                                __dfq_episode_control_t_get_hash(), __dfq_drawn_t_get_hash(),
                                __dfq_status_t_get_hash(), __dfq_task_t_get_hash(),
                                __dfq_fleet_transition_t_get_hash(), __dfq_robot_ack_t_get_hash(),
                                __dfq_task2_t_get_hash()};
    if (reseal && n >= 8)
        for (int i = 0; i < 8; i++)
            m[i] = (uint8_t)((uint64_t)hashes[sel] >> (56 - 8 * i));
    lo_ = m;
    hi_ = m + n;
    int rc;
    switch (sel) {
    case 0: {
        dfq_proto_obs o;
        rc = dfq_proto_parse_observation(m, n, &o);
        if (rc == 0)
            check_obs(&o);
        break;
    }
    case 1:
    case 14: { /* a transition_t or a fleet_transition_t: the one view reads both */
        dfq_proto_transition t;
        rc = dfq_proto_parse_transition(m, n, &t);
        if (rc == 0) {
            check_obs(&t.obs);
            check_obs(&t.next);
            size_t px = t.obs.num_pixels > 0 ? (size_t)t.obs.num_pixels : 900;
            if (dfq_proto_transition_check(&t, px) == NULL) {
                FUZZ_CHECK(t.robot ? t.robot_seq >= 1 && t.seq >= 0 : t.seq >= 1);
                FUZZ_CHECK(t.action >= 0 && t.action <= 15 && isfinite(t.reward));
                FUZZ_CHECK(!t.robot || !dfq_proto_robot_name_check(t.robot));
                FUZZ_CHECK((size_t)t.obs.num_pixels == px && (size_t)t.next.num_pixels == px);
                FUZZ_CHECK((int64_t)t.obs.width * t.obs.height == t.obs.num_pixels);
            }
            if (t.robot) { /* the numbers lie where the view says, inside the message */
                check_string(t.robot);
                FUZZ_CHECK(t.seq_offset + 8 <= n && t.robot_seq_offset + 8 <= n);
            }
            dfq_proto_bounds b;
            dfq_proto_bounds_init(&b);
            int closes = -1;
            int ends = dfq_proto_bounds_feed(&b, &t, &closes);
            FUZZ_CHECK(closes == 0 && (ends == 0 || ends == 1) && b.last_seq == t.seq);
        }
        break;
    }
    case 2: {
        dfq_proto_model v;
        rc = dfq_proto_parse_model(m, n, &v);
        if (rc == 0) {
            FUZZ_CHECK(v.size >= 0 && v.size <= DFQ_MODEL_T_MAX_SIZE);
            inside(v.data, (size_t)v.size);
        }
        break;
    }
    case 3: {
        dfq_proto_chunk k;
        rc = dfq_proto_parse_chunk(m, n, &k);
        if (rc == 0) {
            FUZZ_CHECK(k.size >= 1 && k.size <= DFQ_MODEL_CHUNK_T_MAX_DATA && k.offset >= 0);
            FUZZ_CHECK((int64_t)k.offset + k.size <= k.model_size &&
                       k.model_size <= DFQ_MODEL_CHUNK_T_MAX_MODEL);
            inside(k.data, (size_t)k.size);
        }
        break;
    }
    case 4: {
        dfq_proto_evaluation e;
        rc = dfq_proto_parse_evaluation(m, n, &e);
        if (rc == 0) {
            FUZZ_CHECK(e.num_starts >= 0 && e.num_starts <= 1024);
            inside(e.steps_be, 4 * (size_t)e.num_starts);
            for (int32_t i = -1; i <= e.num_starts; i++)
                (void)dfq_proto_evaluation_steps(&e, i);
        }
        break;
    }
    case 5: {
        dfq_proto_status_request r;
        rc = dfq_proto_parse_status_request(m, n, &r);
        if (rc == 0) {
            check_string(r.daemon);
            FUZZ_CHECK(28 + strlen(r.daemon) + 1 <= n);
        } else {
            FUZZ_CHECK(r.daemon == NULL);
        }
        break;
    }
    case 6: {
        dfq_trainer_state_t v;
        if ((rc = dfq_proto_parse_trainer_state(m, n, &v)) == 0)
            ROUND_TRIP(dfq_trainer_state_t, dfq_proto_parse_trainer_state, &v, n);
        break;
    }
    case 7: {
        dfq_model_request_t v;
        if ((rc = dfq_proto_parse_model_request(m, n, &v)) == 0)
            ROUND_TRIP(dfq_model_request_t, dfq_proto_parse_model_request, &v, n);
        break;
    }
    case 8: {
        dfq_update_t v;
        if ((rc = dfq_proto_parse_update(m, n, &v)) == 0)
            ROUND_TRIP(dfq_update_t, dfq_proto_parse_update, &v, n);
        break;
    }
    case 9: {
        dfq_action_t v;
        if ((rc = dfq_proto_parse_action(m, n, &v)) == 0)
            ROUND_TRIP(dfq_action_t, dfq_proto_parse_action, &v, n);
        break;
    }
    case 10: {
        dfq_episode_control_t v;
        if ((rc = dfq_proto_parse_control(m, n, &v)) == 0)
            ROUND_TRIP(dfq_episode_control_t, dfq_proto_parse_control, &v, n);
        break;
    }
    case 11: {
        dfq_drawn_t v;
        if ((rc = dfq_proto_parse_drawn(m, n, &v)) == 0)
            ROUND_TRIP(dfq_drawn_t, dfq_proto_parse_drawn, &v, n);
        break;
    }
    case 13: /* task_t */
    case 16: { /* task2_t: the same view */
        dfq_proto_task v;
        rc = dfq_proto_parse_task(m, n, &v);
        if (rc == 0) {
            check_string(v.world);
            check_string(v.name);
            for (int32_t i = 0; i < v.num_actions; i++)
                check_string(v.action_names[i]);
            for (int32_t i = 0; i < v.state_dim; i++)
                check_string(v.state_names[i]);
            const char *why = dfq_proto_task_check(&v);
            if (!why) { /* a task the agent would serve: every value in its range */
                FUZZ_CHECK(v.num_actions >= 1 && v.num_actions <= 16);
                FUZZ_CHECK((int64_t)v.width * v.height <= DFQ_OBSERVATION_T_MAX_PIXELS);
                for (int32_t i = 0; i < v.num_listed; i++)
                    FUZZ_CHECK(isfinite(dfq_proto_task_eval_x(&v, i)));
                FUZZ_CHECK(v.success >= DFQ_TASK2_T_SUCCESS_TERMINAL && v.success <= DFQ_TASK2_T_SUCCESS_RETURN);
                FUZZ_CHECK(v.type_version == DFQ_TASK2_T_VERSION || v.success == DFQ_TASK2_T_SUCCESS_TERMINAL);
                FUZZ_CHECK(dfq_proto_task_success(&v, 1, 0, 0) == (v.success == DFQ_TASK2_T_SUCCESS_TERMINAL ||
                                                                   (v.success == DFQ_TASK2_T_SUCCESS_RETURN &&
                                                                    v.success_return <= 0)));
            }
            char text[64]; /* every rule, a known or an unknown one, in words */
            dfq_proto_task_success_text(&v, text, sizeof text);
            FUZZ_CHECK(text[0] != 0);
            FUZZ_CHECK(dfq_proto_task_same(&v, &v));
            FUZZ_CHECK(dfq_proto_task_same_task(&v, &v)); /* reads only inside the message */
        }
        break;
    }
    case 15: {
        dfq_proto_robot_ack v;
        rc = dfq_proto_parse_robot_ack(m, n, &v);
        if (rc == 0) {
            FUZZ_CHECK(v.num_robots >= 0 && v.num_robots <= DFQ_ROBOT_ACK_T_MAX_ROBOTS);
            for (int32_t i = 0; i < v.num_robots; i++)
                check_string(v.robots[i]);
            inside(v.stored_be, 8 * (size_t)v.num_robots);
            inside(v.model_seq_be, 8 * (size_t)v.num_robots);
            if (!dfq_proto_robot_ack_check(&v)) /* every robot found where it is listed */
                for (int32_t i = 0; i < v.num_robots; i++)
                    FUZZ_CHECK(dfq_proto_robot_ack_find(&v, v.robots[i]) == i &&
                               dfq_proto_robot_ack_model_seq(&v, i) <= dfq_proto_robot_ack_stored(&v, i));
        } else {
            FUZZ_CHECK(v.num_robots == 0);
        }
        break;
    }
    default: {
        dfq_proto_status v;
        rc = dfq_proto_parse_status(m, n, &v);
        if (rc == 0) {
            check_string(v.daemon);
            check_string(v.detail);
        } else {
            FUZZ_CHECK(v.daemon == NULL && v.detail == NULL);
        }
        break;
    }
    }
    FUZZ_CHECK(rc == 0 || rc == DFQ_ERR_MALFORMED);
    free(m);
    return 0;
}
