/* dfq_agent_options.c: dfq-agent's command line as data: its option table (dfq_options.h),
 * the DFQ loop's --topology from the shared loop table, the checks across options. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_agent.h"
#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_loop_options.h"
#include "dfq_options.h"

static const dfq_opt_choice modes[] = {{"sync", 1}, {"async", 0}, {NULL, 0}};
static const dfq_opt_choice starts[] = {{"random", 0}, {"centres", 1}, {NULL, 0}};
static const dfq_opt_choice evals[] = {{"world", EVAL_WORLD}, {"local", EVAL_LOCAL}, {"none", EVAL_NONE}, {NULL, 0}};

/* --stop-at R: a reward in [-100, 0], or "none" (NaN: never stop early). */
static int parse_stop_at(const char *text, void *field)
{
    if (!strcmp(text, "none")) {
        *(double *)field = NAN;
        return 0;
    }
    return dfq_cli_double(text, -100, 0, field) ? -1 : 0;
}

static int format_stop_at(const void *field, char *buf, size_t size)
{
    double v = *(const double *)field;
    int n = isnan(v) ? snprintf(buf, size, "none") : snprintf(buf, size, "%.17g", v);
    return n < 0 || (size_t)n >= size ? -1 : 0;
}

#define O agent_options
static const dfq_opt agent_opts[] = {
    DFQ_OPT_STRING_ENTRY(O, url, "lcm-url", "URL", "LCM provider (default: $LCM_DEFAULT_URL or LCM's default)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, episodes, "episodes", 0, 100000000, "N",
                      "training episodes, then exit (0: no end)"),
    DFQ_OPT_CHOICE_ENTRY(O, sync, "mode", modes, "sync|async",
                         "sync: after each episode wait for the model covering it\n"
                         "(reproducible); async: keep acting while it trains"),
    DFQ_OPT_CHOICE_ENTRY(O, centre_starts, "starts", starts, "random|centres",
                         "episode starts: uniform in the free cells or the 30\n"
                         "cell centres in turn (the noise-free proof of concept)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, epsilon, "epsilon", 0, 1, "E", "exploration (as dfq-experiment)"),
    DFQ_OPT_CHOICE_ENTRY(O, eval, "eval", evals, "world|local|none",
                         "evaluation after the episodes: through the world, in\n"
                         "process as dfq-experiment does (reference renderer), or none"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, eval_every, "eval-every", 1, 100000000, "N",
                      "evaluate after every N-th training episode and after the last\n"
                      "(--episodes); the episodes between print their progress line\n"
                      "only (curve.csv has a line per evaluation)"),
    DFQ_OPT_STRING_ENTRY(O, eval_url, "eval-lcm-url", "URL",
                         "evaluate in a world on another bus (default: the training world)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, noise, "noise", 0, 10, "SIGMA", "image noise of --eval local"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, evaluations, "evaluate", 0, 100000000, "N",
                      "evaluation mode: no training, only N evaluations of the\n"
                      "current model (--model or the trainer's), then exit (0: off)"),
    DFQ_OPT_STRING_ENTRY(O, model, "model", "FILE",
                         "start with this policy file (encoder and Q-function, e.g. a\n"
                         "run's models/policy-genG.dfq) instead of the random policy"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, seed, "seed", 0, 2147483647, "S", "exploration and evaluation random numbers"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, threads, "threads", 0, 256, "N", "encoder threads"),
    DFQ_OPT_STRING_ENTRY(O, curve, "curve", "FILE",
                         "write the learning curve as CSV (one line per evaluation); a FILE\n"
                         "that holds one already is refused unless --resume"),
    DFQ_OPT_CUSTOM_ENTRY(O, stop_at, "stop-at", parse_stop_at, format_stop_at, "R",
                         "stop once an evaluation reaches R (e.g. -5.1; none: never)"),
    DFQ_OPT_STRING_ENTRY(O, world, "world", "NAME",
                         "take the task (" DFQ_CHANNEL_TASK ") only from the world of this identity\n"
                         "(render, camera, ...; default: the first world that announces one)"),
    DFQ_OPT_FLAG_ENTRY(O, fleet, "fleet",
                       "a robot of a fleet, its identity --world NAME: transitions as\n"
                       DFQ_CHANNEL_FLEET_TRANSITION " with the robot's own numbers, acknowledged per\n"
                       "robot (" DFQ_CHANNEL_ROBOT_ACK ")"),
    DFQ_OPT_STRING_ENTRY(O, trainer_url, "trainer-lcm-url", "URL",
                         "the trainer on another bus than the training world (transitions,\n"
                         "acknowledgements, models, evaluations, status; default: --lcm-url)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, task_timeout, "task-timeout", 0.01, 3600, "S",
                      "seconds to wait for a world's task before giving up"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, step_timeout, "step-timeout", 0.01, 3600, "S",
                      "seconds without an answer from the world before it is asked again"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, linger, "linger", 0, 86400, "S",
                      "at the end, wait up to S seconds for the trainer to acknowledge\n"
                      "the last transitions; exit status 3 if some are not"),
    DFQ_OPT_STRING_ENTRY(O, spool, "spool", "FILE",
                         "append every numbered transition to FILE (synced) before it is\n"
                         "sent; started again on FILE, send first what the trainer lacks\n"
                         "(a spool belongs to one run, as the trainer's log does)"),
    DFQ_OPT_FLAG_ENTRY(O, resume, "resume",
                       "go on with the run of --curve FILE: the episode count from its\n"
                       "last line, lines appended (after a crash of the agent)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, status_interval, "status-interval", 0.001, 3600, "S",
                      "seconds between status heartbeats"),
    DFQ_OPT_FLAG_ENTRY(O, quiet, "quiet", "no progress lines"),
};
#undef O

/* The parser: the values of --config files point into its copies until agent_options_free. */
static dfq_opts parser;
static dfq_opt_group groups[2];

int agent_parse(int argc, char **argv, agent_options *o)
{
    *o = (agent_options){.episodes = 1000, .eval_every = 1, .seed = 1, .threads = 1, .epsilon = 0.2, .noise = 0.1,
                         .step_timeout = 1.0, .task_timeout = 10.0, .status_interval = 1.0, .stop_at = NAN, .linger = 30, .sync = 1};
    dfq_loop_config_default(&o->loop);
    const dfq_opt *topology = dfq_loop_option("topology") /* the agent's one loop option */;
    groups[0] = (dfq_opt_group){NULL, agent_opts, DFQ_OPT_COUNT(agent_opts), o};
    groups[1] = (dfq_opt_group){"The random encoder before the first model (DFQ loop)", topology,
                                topology ? 1 : 0, &o->loop};
    parser = (dfq_opts){
        .program = PROGRAM,
        .usage = "[options]",
        .about = "The DFQ agent daemon (paper sections III-C step B and VI). Takes its task from the\n"
                 "world (" DFQ_CHANNEL_TASK "), drives episodes in it (" DFQ_CHANNEL_EPISODE_CONTROL ", " DFQ_CHANNEL_ACTION
                 " ->\n" DFQ_CHANNEL_OBSERVATION "), publishes " DFQ_CHANNEL_TRANSITION " until the trainer acknowledges them (" DFQ_CHANNEL_TRAINER_STATE "), fetches models\n"
                 "(" DFQ_CHANNEL_MODEL_REQUEST " -> " DFQ_CHANNEL_MODEL_CHUNK ", or whole on " DFQ_CHANNEL_MODEL
                 "), evaluates after every episode (--eval-every)\n"
                 "(" DFQ_CHANNEL_EVALUATION ") and publishes " DFQ_CHANNEL_STATUS ". A policy whose encoder takes twice the\n"
                 "task's image (--topology W x 2H, the trainer's --frames 2) acts on the pair (previous,\n"
                 "current) of the episode's images stacked, its first image paired with itself.",
        .groups = groups,
        .ngroups = sizeof groups / sizeof groups[0],
        .checks_after = &o->check_only,
    };
    int rc = dfq_opts_parse(&parser, argc, argv, NULL);
    if (rc != DFQ_OPTS_OK) {
        agent_options_free();
        return rc == DFQ_OPTS_HELP ? -1 : dfq_opts_exit_status(rc);
    }
    o->topology = o->loop.topology;
    if (o->resume && !o->curve) {
        fprintf(stderr, PROGRAM ": --resume needs --curve FILE (try --help)\n");
        agent_options_free();
        return 2;
    }
    const char *why = o->fleet ? dfq_proto_robot_name_check(o->world) : NULL;
    if (o->fleet && !o->world)
        why = "needs --world NAME, the robot's identity";
    if (why) {
        fprintf(stderr, PROGRAM ": --fleet: %s (try --help)\n", why);
        agent_options_free();
        return 2;
    }
    if (o->evaluations && o->eval == EVAL_NONE) {
        fprintf(stderr, PROGRAM ": --evaluate needs --eval world or local (try --help)\n");
        agent_options_free();
        return 2;
    }
    return 0;
}

void agent_options_free(void)
{
    dfq_opts_free(&parser);
}
