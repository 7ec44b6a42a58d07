/* dfq_channels.h: the LCM channel names of the system, defined once. One message type per
 * channel (the type is named beside each); every daemon and tool uses these macros. The one
 * exception: DFQ_TASK carries dfq_task2_t, and the dfq_task_t of older worlds and logs is read
 * there too (told apart by their fingerprints; docs/protocol.md "Versions").
 * DFQ_LOG_SEAL is never on the bus: it follows every event in our logs (dfq_eventlog.h). */
#ifndef DFQ_CHANNELS_H
#define DFQ_CHANNELS_H

#define DFQ_CHANNEL_OBSERVATION "DFQ_OBSERVATION"         /* dfq_observation_t */
#define DFQ_CHANNEL_ACTION "DFQ_ACTION"                   /* dfq_action_t */
#define DFQ_CHANNEL_EPISODE_CONTROL "DFQ_EPISODE_CONTROL" /* dfq_episode_control_t */
#define DFQ_CHANNEL_TRANSITION "DFQ_TRANSITION"           /* dfq_transition_t */
#define DFQ_CHANNEL_MODEL "DFQ_MODEL"                     /* dfq_model_t */
#define DFQ_CHANNEL_STATUS "DFQ_STATUS"                   /* dfq_status_t */
#define DFQ_CHANNEL_STATUS_REQUEST "DFQ_STATUS_REQUEST"   /* dfq_status_request_t */
#define DFQ_CHANNEL_DRAWN "DFQ_DRAWN"                     /* dfq_drawn_t */
#define DFQ_CHANNEL_TRAINER_STATE "DFQ_TRAINER_STATE"     /* dfq_trainer_state_t */
#define DFQ_CHANNEL_MODEL_REQUEST "DFQ_MODEL_REQUEST"     /* dfq_model_request_t */
#define DFQ_CHANNEL_MODEL_CHUNK "DFQ_MODEL_CHUNK"         /* dfq_model_chunk_t */
#define DFQ_CHANNEL_UPDATE "DFQ_UPDATE"                   /* dfq_update_t */
#define DFQ_CHANNEL_EVALUATION "DFQ_EVALUATION"           /* dfq_evaluation_t */
#define DFQ_CHANNEL_TASK "DFQ_TASK"                       /* dfq_task2_t */
#define DFQ_CHANNEL_FLEET_TRANSITION "DFQ_FLEET_TRANSITION" /* dfq_fleet_transition_t */
#define DFQ_CHANNEL_ROBOT_ACK "DFQ_ROBOT_ACK"             /* dfq_robot_ack_t */
#define DFQ_CHANNEL_LOG_SEAL "DFQ_LOG_SEAL"               /* dfq_log_seal_t */

#endif
