#!/usr/bin/env python3
"""daemon_status.py: asks the DFQ daemons on an LCM bus for their status (a
dfq.status_request_t on DFQ_STATUS_REQUEST) and prints each answer (dfq.status_t on
DFQ_STATUS), one line per daemon, sorted by name.

    examples/daemon_status.py --lcm-url 'udpm://239.255.76.67:7667?ttl=0' [--daemon NAME] [--wait S]

Needs LCM's Python module `lcm` (tools/install-deps puts it in .venv/) and the generated
package `dfq` (PYTHONPATH=build/lcmtypes/python, or installed). Waits S seconds (default 1)
for the answers. Exit status: 0 if a daemon answered, 1 if none did or on failure, 2 on a
usage error.
"""
import argparse
import os
import struct
import sys
import time

import lcm
from dfq import channels, status_request_t, status_t


def format_status(s):
    line = ("%s: pid %d, up %.1f s, received %d, published %d, dropped %d malformed, "
            "%d oversized, %d out of sequence, %d unknown, episode %d step %d") % (
        s.daemon, s.pid, s.uptime_us / 1e6, s.received, s.published, s.dropped_malformed,
        s.dropped_oversized, s.dropped_out_of_sequence, s.unknown, s.episode, s.step)
    return line + (" (%s)" % s.detail if s.detail else "")


def ask(url, daemon, wait_s):
    """Publishes one request; returns the answers to it, by (daemon, pid), within wait_s."""
    bus = lcm.LCM(url) if url else lcm.LCM()
    request = status_request_t()
    request.utime = int(time.time() * 1e6)
    request.daemon = daemon
    request.request_id = os.getpid()  # non-zero, and tells our answers from others'
    answers = {}

    def on_status(channel, data):
        try:
            s = status_t.decode(data)
        except (ValueError, struct.error, UnicodeDecodeError):
            return  # untrusted bytes: not an answer
        if s.request_id == request.request_id:
            answers[(s.daemon, s.pid)] = s

    bus.subscribe(channels.STATUS, on_status)
    bus.publish(channels.STATUS_REQUEST, request.encode())
    end = time.monotonic() + wait_s
    while (left := end - time.monotonic()) > 0:
        bus.handle_timeout(max(1, int(left * 1000)))
    return [answers[k] for k in sorted(answers)]


def main():
    parser = argparse.ArgumentParser(description="Prints the status of the DFQ daemons on a bus.")
    parser.add_argument("--lcm-url", metavar="URL", default="",
                        help="LCM provider (default: $LCM_DEFAULT_URL or LCM's default)")
    parser.add_argument("--daemon", metavar="NAME", default="",
                        help="ask only this daemon (render, agent, trainer ...); default: all")
    parser.add_argument("--wait", metavar="S", type=float, default=1.0,
                        help="seconds to wait for the answers (default 1)")
    args = parser.parse_args()
    if not 0 < args.wait <= 60:
        parser.error("--wait must be in (0, 60]")
    try:
        answers = ask(args.lcm_url, args.daemon, args.wait)
    except (OSError, RuntimeError) as err:
        print("daemon_status.py: %s: %s" % (args.lcm_url or "LCM", err), file=sys.stderr)
        return 1
    for s in answers:
        print(format_status(s))
    if not answers:
        print("daemon_status.py: no daemon answered within %g s" % args.wait, file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
