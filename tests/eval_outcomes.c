/* eval_outcomes.c: the evaluations of an LCM log (a run's bus.lcmlog) for the tests: every
 * evaluation_t on DFQ_EVALUATION read through the daemons' view, one line each:
 *
 *   EPISODE SUCCESSES AT_CAP NUM_STARTS
 *
 * AT_CAP the starts whose episode ran the whole step cap CAP (the slot car's survivors).
 * Exit 0, 1 if the log cannot be read or an evaluation does not decode, 2 on a usage error.
 *
 *   eval_outcomes LOG CAP */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_channels.h"
#include "dfq_error.h"
#include "dfq_eventlog.h"
#include "dfq_proto.h"

static int on_event(void *user, const dfq_eventlog_event *ev)
{
    const int *cap = user;
    if (strcmp(ev->channel, DFQ_CHANNEL_EVALUATION) != 0)
        return 0;
    dfq_proto_evaluation e;
    if (dfq_proto_parse_evaluation(ev->data, ev->size, &e) != 0)
        return DFQ_ERR_MALFORMED;
    int at_cap = 0;
    for (int32_t i = 0; i < e.num_starts; i++)
        at_cap += dfq_proto_evaluation_steps(&e, i) == *cap;
    printf("%lld %d %d %d\n", (long long)e.episode, e.successes, at_cap, e.num_starts);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc != 3 || atoi(argv[2]) < 1) {
        fprintf(stderr, "usage: eval_outcomes LOG CAP\n");
        return 2;
    }
    int cap = atoi(argv[2]);
    int rc = dfq_eventlog_scan(argv[1], on_event, &cap, NULL);
    if (rc) {
        fprintf(stderr, "eval_outcomes: %s: %s\n", argv[1], dfq_strerror(rc));
        return 1;
    }
    return 0;
}
