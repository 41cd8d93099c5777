#!/usr/bin/env python3
"""Benchmark: cost of the steering / TPBVP solver (usv_core.planning.steering), the planners' hot
path. Prints microseconds per call and per boundary-value problem for batch sizes as the planners
use them (1: Kino-RRT*'s extend; ~10-50: its choose_parent / rewire batches and Algorithm 3's
candidate batches), for free-heading (turn + straight) and full-state (CSC) problems, plus the
collision-point generation of solved edges and the share of feasible problems.

    source scripts/env.sh && python scripts/benchmark_steering.py [--repeats 300] [--seed 0]

Problems: start at the origin with a random heading and a speed in {0, 0.5, 1} m/s, target
12-60 m away in a random direction (the planners' edge lengths), random arrival heading for the
full-state case. Timings depend on the machine's load: re-run on a quiet machine.
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # house rule; no ROS used here

import numpy as np  # noqa: E402

from usv_core.planning.kinodynamic_model import KinodynamicLimits  # noqa: E402
from usv_core.planning.steering import SteeringFunction  # noqa: E402
from usv_core.vessel import load_vessel_config  # noqa: E402


def problems(rng, n):
    starts = np.column_stack((np.zeros(n), np.zeros(n), rng.uniform(-math.pi, math.pi, n),
                              rng.choice([0.0, 0.5, 1.0], n)))
    r = rng.uniform(12.0, 60.0, n)
    b = rng.uniform(-math.pi, math.pi, n)
    return starts, np.column_stack((r * np.cos(b), r * np.sin(b))), rng.uniform(-math.pi, math.pi, n)


def timed(fn, repeats):
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    limits = KinodynamicLimits.from_planning(load_vessel_config().planning)
    steering = SteeringFunction(limits)
    rng = np.random.default_rng(args.seed)
    print(f"steering benchmark (seed {args.seed}, median of {args.repeats} calls; machine load disturbs timings)")
    print(f"{'batch':>6} | {'free: us/call':>13} {'us/TPBVP':>9} {'feasible':>8} | {'CSC: us/call':>12} "
          f"{'us/TPBVP':>9} {'feasible':>8} | {'points: us/call':>15}")
    for n in (1, 10, 50, 200):
        starts, targets, theta1 = problems(rng, n)
        free = timed(lambda: steering.connect(starts, targets), args.repeats)
        full = timed(lambda: steering.connect(starts, targets, target_theta=theta1, target_speed=1.0,
                                              exact_speed=True), args.repeats)
        e_free = steering.connect(starts, targets)
        e_full = steering.connect(starts, targets, target_theta=theta1, target_speed=1.0, exact_speed=True)
        pts = timed(lambda: steering.edge_points(e_free, 0.5), args.repeats)
        print(f"{n:>6} | {free * 1e6:>13.1f} {free * 1e6 / n:>9.1f} {e_free.ok.mean():>8.2f} | "
              f"{full * 1e6:>12.1f} {full * 1e6 / n:>9.1f} {e_full.ok.mean():>8.2f} | {pts * 1e6:>15.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
