#!/usr/bin/env python3
"""Progress of a running lock-step graph, from /clock: sim time / duration, real-time factor, ETA.

    python scripts/lib/progress.py --duration S [--label TEXT]

Started by scripts/run_scenario.sh beside the graph (same ROS_DOMAIN_ID, localhost discovery).
On a terminal the line is rewritten in place (\\r) twice a second; otherwise a plain line is
printed every 10 % of the duration or every 30 s, whichever comes first. Ends at the duration,
on SIGINT / SIGTERM, or when its parent (the scenario script) is gone.

Cheap by construction: a `usv_common.sampled_clock.ClockReader` (a hidden node whose depth-1
/clock subscription is never spun) gives the latest sample twice a second, so no Python runs per
/clock message.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import time

from usv_common import transport

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # (the caller's ROS_DOMAIN_ID: its graph's)
transport.select_profile()  # loopback transports, as the graph it watches

POLL_S = 0.5       # s wall between looks at /clock
PLAIN_EVERY_S = 30.0  # s wall between plain lines at most


def format_line(label: str, t: float, duration: float, rtf: float | None) -> str:
    pct = 100.0 * t / duration if duration > 0 else 0.0
    line = f"{label}sim {t:7.1f} / {duration:.1f} s ({pct:3.0f} %)"
    if rtf:
        eta = max(duration - t, 0.0) / rtf
        line += f", {rtf:5.1f}x real time, ETA {eta:4.0f} s"
    return line


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, required=True, help="sim seconds the run lasts")
    ap.add_argument("--label", default="", help="prefix, e.g. 'controller 1/2 (traditional): '")
    args = ap.parse_args(argv)
    import rclpy

    from usv_common.sampled_clock import ClockReader

    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    parent = os.getppid()
    tty = sys.stdout.isatty()
    rclpy.init()
    reader = ClockReader("_run_progress")
    start = None          # (wall s, sim s) of the first sim time seen
    last_plain = (0.0, -1.0)  # (wall s, progress fraction) of the last plain line
    t = 0.0
    try:
        while os.getppid() == parent:
            time.sleep(POLL_S)
            stamp = reader.latest()
            if stamp is None:
                continue
            t = stamp.nanoseconds * 1e-9
            now = time.monotonic()
            if start is None:
                start = (now, t)
                continue
            rtf = (t - start[1]) / (now - start[0]) if now > start[0] and t > start[1] else None
            line = format_line(args.label, t, args.duration, rtf)
            if tty:
                print("\r" + line + "   ", end="", flush=True)
            elif (t / args.duration >= last_plain[1] + 0.1 or now - last_plain[0] >= PLAIN_EVERY_S):
                print(line, flush=True)
                last_plain = (now, t / args.duration)
            if t >= args.duration:
                break
    except (KeyboardInterrupt, SystemExit):
        pass
    finally:
        if tty and start is not None:
            print(flush=True)
        reader.destroy()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
