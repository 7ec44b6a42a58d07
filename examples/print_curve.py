#!/usr/bin/env python3
"""print_curve.py: prints a DFQ run's learning curve, one line per greedy evaluation
(dfq.evaluation_t on channel DFQ_EVALUATION), from a live run or from an LCM log file.

    examples/print_curve.py --log runs/RUN/bus.lcmlog
    examples/print_curve.py --lcm-url 'udpm://239.255.76.67:7667?ttl=0' [--count N]

Needs LCM's Python module `lcm` (tools/install-deps puts it in .venv/) and the generated
package `dfq` (PYTHONPATH=build/lcmtypes/python, or installed). Live, it runs until Ctrl-C
or until N evaluations are printed. Messages that do not decode are counted, not printed,
and the count goes to standard error at the end. Exit status: 0, 1 on failure, 2 on a
usage error.
"""
import argparse
import struct
import sys

import lcm
from dfq import channels, evaluation_t


def format_evaluation(e):
    return "episode %d: reward %.4f, %d of %d starts reached the goal, %d optimal, generation %d" % (
        e.episode, e.mean_reward, e.successes, e.num_starts, e.optimal, e.generation)


class CurvePrinter:
    """Decodes evaluation messages (untrusted bytes), prints the good ones, counts the rest."""

    def __init__(self, count):
        self.count = count
        self.printed = 0
        self.dropped = 0

    def handle(self, data):
        try:
            e = evaluation_t.decode(data)
        except (ValueError, struct.error):
            self.dropped += 1
            return
        print(format_evaluation(e), flush=True)
        self.printed += 1

    def done(self):
        return self.count is not None and self.printed >= self.count


def read_log(path, printer):
    with open(path, "rb") as f:  # the operating system's reason if it cannot be read
        empty = f.read(1) == b""
    log = lcm.EventLog(path, "r")
    events = 0
    try:
        for event in log:
            events += 1
            if event.channel == channels.EVALUATION:
                printer.handle(event.data)
                if printer.done():
                    break
    finally:
        log.close()
    if events == 0 and not empty:
        raise ValueError("not an LCM log file")


def listen(url, printer):
    bus = lcm.LCM(url)
    bus.subscribe(channels.EVALUATION, lambda channel, data: printer.handle(data))
    try:
        while not printer.done():
            bus.handle_timeout(200)
    except KeyboardInterrupt:
        pass


def main():
    parser = argparse.ArgumentParser(description="Prints the learning curve of a DFQ run.")
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--log", metavar="FILE", help="an LCM log file (e.g. a run's bus.lcmlog)")
    source.add_argument("--lcm-url", metavar="URL", help="listen to a live run on this LCM URL")
    parser.add_argument("--count", type=int, metavar="N", help="stop after N evaluations")
    args = parser.parse_args()
    if args.count is not None and args.count < 1:
        parser.error("--count must be at least 1")
    printer = CurvePrinter(args.count)
    try:
        if args.log is not None:
            read_log(args.log, printer)
        else:
            listen(args.lcm_url, printer)
    except (IOError, OSError, RuntimeError, ValueError) as err:
        where = args.log if args.log is not None else args.lcm_url
        print("print_curve.py: %s: %s" % (where, getattr(err, "strerror", None) or err),
              file=sys.stderr)
        return 1
    if printer.dropped:
        print("print_curve.py: %d messages on %s did not decode as evaluation_t"
              % (printer.dropped, channels.EVALUATION), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
