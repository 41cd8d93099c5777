#!/usr/bin/env python3
"""Run a scenario file in the core loop (TrackingController + PlantSimulator + FaultInjector, the
lock-step protocol without ROS): the graph's spec, in one process, much faster.

    python scripts/run_core.py s3 rbf_ftc [--duration 200] [--fault-source estimated] [--out run.npz]

<scenario>: config/<scenario>.yaml or a path to a scenario file with a line reference (a
path-following scenario needs its plan: use scripts/run_scenario.sh). --fault-source estimated
gives the controller the fault estimator's faults instead of the injector's. --out writes t,
state, command, delivered (numpy .npz) and the fault onset; the script prints the wall time, the
real-time factor and the estimator's announcements.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from usv_core.control.controller import MODES
from usv_core.errors import UsvError
from usv_core.scenario_file import FAULT_SOURCES, ScenarioFile, run_core

ROOT = Path(__file__).resolve().parents[1]


def scenario_path(name: str) -> Path:
    path = Path(name)
    return path if path.suffix in (".yaml", ".yml") else ROOT / "config" / f"{name}.yaml"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("mode", choices=MODES)
    ap.add_argument("--duration", type=float, default=None, help="s of sim time (default: the scenario's)")
    ap.add_argument("--fault-source", choices=FAULT_SOURCES, default="announced",
                    help="the controller's faults: the injector's (announced) or the estimator's")
    ap.add_argument("--out", type=Path, default=None, help="write the log as .npz")
    args = ap.parse_args(argv)
    try:
        spec = ScenarioFile.load(scenario_path(args.scenario))
        wall = time.perf_counter()
        log = run_core(spec, args.mode, args.duration, fault_source=args.fault_source)
        wall = time.perf_counter() - wall
    except UsvError as exc:
        print(f"run_core.py: {exc}", file=sys.stderr)
        return 2
    sim = len(log.t) * (log.t[1] - log.t[0]) if len(log.t) > 1 else 0.0
    if args.out is not None:
        np.savez(args.out, t=log.t, state=log.state, command=log.command, delivered=log.delivered,
                 fault_time=np.nan if log.fault_time is None else log.fault_time)
    onset = "none" if log.fault_time is None else f"{log.fault_time:.1f} s"
    print(f"run_core.py: {spec.name} {args.mode}: {sim:.1f} s of sim time in {wall:.2f} s wall "
          f"({sim / wall:.0f}x real time), fault from {onset}")
    for ns, state in log.estimates[1:]:
        print(f"run_core.py: estimate from t = {ns * 1e-9:.2f} s: {state.describe()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
