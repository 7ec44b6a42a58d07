/* dfq_agent_options.c: dfq-agent's command line: its options, their defaults and --help. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_agent.h"
#include "dfq_channels.h"
#include "dfq_cli.h"

static void usage(FILE *f)
{
    fprintf(f,
            "usage: " PROGRAM " [options]\n"
            "The DFQ agent daemon (paper sections III-C step B and VI). Drives episodes in the world\n"
            "(" DFQ_CHANNEL_EPISODE_CONTROL ", " DFQ_CHANNEL_ACTION " -> " DFQ_CHANNEL_OBSERVATION
            "), publishes " DFQ_CHANNEL_TRANSITION " until the trainer acknowledges them\n"
            "(" DFQ_CHANNEL_TRAINER_STATE "), fetches models (" DFQ_CHANNEL_MODEL_REQUEST " -> " DFQ_CHANNEL_MODEL_CHUNK
            ", or whole on " DFQ_CHANNEL_MODEL "),\n"
            "evaluates after every episode (" DFQ_CHANNEL_EVALUATION ") and publishes " DFQ_CHANNEL_STATUS ".\n\n"
            "  --lcm-url URL          LCM provider (default: $LCM_DEFAULT_URL or LCM's default)\n"
            "  --episodes N           training episodes, then exit (default 1000; 0: no end)\n"
            "  --mode sync|async      sync: after each episode wait for the model covering it\n"
            "                         (reproducible; default); async: keep acting while it trains\n"
            "  --starts random|centres  episode starts: uniform in the free cells (default) or the 30\n"
            "                         cell centres in turn (the noise-free proof of concept)\n"
            "  --epsilon E            exploration (default 0.2, as dfq-experiment)\n"
            "  --eval world|local|none  evaluation after every episode: through the world (default),\n"
            "                         in process as dfq-experiment does (reference renderer), or none\n"
            "  --eval-lcm-url URL     evaluate in a world on another bus (default: the training world)\n"
            "  --noise SIGMA          image noise of --eval local (default 0.1)\n"
            "  --evaluate N           evaluation mode: no training, only N evaluations of the current\n"
            "                         model (--model or the trainer's), then exit\n"
            "  --model FILE           start with this policy file (encoder and Q-function, e.g. a\n"
            "                         run's models/policy-genG.dfq) instead of the random policy\n"
            "  --seed S               exploration and evaluation random numbers (default 1)\n"
            "  --topology T           the random encoder before the first model (default lange2010)\n"
            "  --threads N            encoder threads (default 1)\n"
            "  --curve FILE           write the learning curve as CSV (one line per evaluation)\n"
            "  --stop-at R            stop once an evaluation reaches R (e.g. -5.1)\n"
            "  --step-timeout S       seconds without an answer from the world before it is asked\n"
            "                         again (default 1)\n"
            "  --linger S             at the end, wait up to S seconds for the trainer to acknowledge the\n"
            "                         last transitions (default 30); exit status 3 if some are not\n"
            "  --spool FILE           append every numbered transition to FILE (synced) before it is\n"
            "                         sent; started again on FILE, send first what the trainer lacks\n"
            "                         (a spool belongs to one run, as the trainer's log does)\n"
            "  --resume               go on with the run of --curve FILE: the episode count from its\n"
            "                         last line, lines appended (after a crash of the agent)\n"
            "  --status-interval S    seconds between status heartbeats (default 1)\n"
            "  --quiet                no progress lines\n"
            "  --help                 this text\n");
}

int agent_parse(int argc, char **argv, agent_options *o)
{
    *o = (agent_options){.topology = "lange2010", .episodes = 1000, .seed = 1, .threads = 1, .epsilon = 0.2,
                   .noise = 0.1, .step_timeout = 1.0, .status_interval = 1.0, .stop_at = NAN, .linger = 30,
                   .sync = 1};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            exit(0);
        } else if (!strcmp(a, "--quiet")) {
            o->quiet = 1;
            continue;
        } else if (!strcmp(a, "--resume")) {
            o->resume = 1;
            continue;
        }
        if (strncmp(a, "--", 2) != 0) {
            fprintf(stderr, PROGRAM ": unexpected argument '%s' (try --help)\n", a);
            return 2;
        }
        if (!v) {
            fprintf(stderr, PROGRAM ": unknown option or missing value: %s (try --help)\n", a);
            return 2;
        }
        i++;
        int bad = 0;
        if (!strcmp(a, "--spool"))
            o->spool = v;
        else if (!strcmp(a, "--lcm-url"))
            o->url = v;
        else if (!strcmp(a, "--eval-lcm-url"))
            o->eval_url = v;
        else if (!strcmp(a, "--curve"))
            o->curve = v;
        else if (!strcmp(a, "--topology"))
            o->topology = v;
        else if (!strcmp(a, "--model"))
            o->model = v;
        else if (!strcmp(a, "--episodes"))
            bad = dfq_cli_long(v, 0, 100000000, &o->episodes);
        else if (!strcmp(a, "--evaluate"))
            bad = dfq_cli_long(v, 1, 100000000, &o->evaluations);
        else if (!strcmp(a, "--seed"))
            bad = dfq_cli_long(v, 0, 2147483647L, &o->seed);
        else if (!strcmp(a, "--threads"))
            bad = dfq_cli_long(v, 0, 256, &o->threads);
        else if (!strcmp(a, "--epsilon"))
            bad = dfq_cli_double(v, 0, 1, &o->epsilon);
        else if (!strcmp(a, "--noise"))
            bad = dfq_cli_double(v, 0, 10, &o->noise);
        else if (!strcmp(a, "--step-timeout"))
            bad = dfq_cli_double(v, 0.01, 3600, &o->step_timeout);
        else if (!strcmp(a, "--linger"))
            bad = dfq_cli_double(v, 0, 86400, &o->linger);
        else if (!strcmp(a, "--status-interval"))
            bad = dfq_cli_double(v, 0.001, 3600, &o->status_interval);
        else if (!strcmp(a, "--stop-at"))
            bad = dfq_cli_double(v, -100, 0, &o->stop_at);
        else if (!strcmp(a, "--mode")) {
            if (!strcmp(v, "sync"))
                o->sync = 1;
            else if (!strcmp(v, "async"))
                o->sync = 0;
            else
                bad = 1;
        } else if (!strcmp(a, "--starts")) {
            if (!strcmp(v, "random"))
                o->centre_starts = 0;
            else if (!strcmp(v, "centres"))
                o->centre_starts = 1;
            else
                bad = 1;
        } else if (!strcmp(a, "--eval")) {
            if (!strcmp(v, "world"))
                o->eval = EVAL_WORLD;
            else if (!strcmp(v, "local"))
                o->eval = EVAL_LOCAL;
            else if (!strcmp(v, "none"))
                o->eval = EVAL_NONE;
            else
                bad = 1;
        } else {
            fprintf(stderr, PROGRAM ": unknown option %s (try --help)\n", a);
            return 2;
        }
        if (bad)
            return dfq_cli_bad(PROGRAM, a, v);
    }
    if (o->resume && !o->curve) {
        fprintf(stderr, PROGRAM ": --resume needs --curve FILE (try --help)\n");
        return 2;
    }
    if (o->evaluations && o->eval == EVAL_NONE) {
        fprintf(stderr, PROGRAM ": --evaluate needs --eval world or local (try --help)\n");
        return 2;
    }
    return 0;
}
