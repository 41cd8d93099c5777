#!/usr/bin/env python3
"""S5 fault sensitivity: how far each controller strays, and how close it comes to the chart, for
several faults striking at the same place — without the ROS graph (core closed loop).

    python scripts/s5_fault_sensitivity.py RUN_DIR [--start 1400] [--duration 400] \
        [--faults "left proportional 0.5" "left limiting 20"] [--modes traditional rbf_ftc]

RUN_DIR: a recorded S5 run (scripts/run_scenario.sh s5 ...): its planned path, chart, fault
trigger (`y>=V` / `x>=V` from params.yaml's schedule) and the vessel state at --start s of sim
time (the initial state of every run here). Each (mode, fault) pair is simulated with
usv_core.control.closed_loop (TrackingController + PlantSimulator, the lock-step protocol
without messages; the fault reaches plant and controller at the same step) and printed as a row:
max |cross-track| after the fault, minimum hull clearance, contact events, and the progress
along the path after the fault (a vessel that cannot hold its course makes little). A fault is a
fault-schedule entry without its trigger, `<left|right> <proportional|limiting> <value>`; the
trigger is the recorded run's.
Note: a run starting mid-mission starts with an untrained RBF network (rbf modes learn online
from --start on); the traditional MPC has no state to lose.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from usv_core.control.closed_loop import run_closed_loop
from usv_core.control.controller import ControllerConfig, TrackingController
from usv_core.errors import ConfigError
from usv_core.fault_schedule import FaultInjectorConfig, parse_entry
from usv_core.metrics import path_errors
from usv_core.plant import PlantSimulator
from usv_core.report import ReportError
from usv_core.report.rundata import load_run
from usv_core.vessel import load_vessel_config


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="S5 fault sensitivity on the core closed loop")
    ap.add_argument("run", help="a recorded S5 run directory")
    ap.add_argument("--start", type=float, default=1400.0, help="sim time (s) of the recorded state to start from")
    ap.add_argument("--duration", type=float, default=400.0, help="sim seconds to simulate")
    ap.add_argument("--faults", nargs="+", default=["left proportional 0.5", "left proportional 0.25",
                                                    "left proportional 0", "left limiting 20"])
    ap.add_argument("--modes", nargs="+", default=["traditional", "rbf_ftc"])
    args = ap.parse_args(argv)
    vessel = load_vessel_config()
    try:
        run = load_run(args.run)
        path = run.reference_path()
        recorded = run.section("fault_injector")
        schedule = recorded.get("schedule") or []
        trigger = parse_entry(schedule[0], vessel.thrusters).trigger if schedule else None
        if run.chart is None or trigger is None or trigger.variable not in ("x", "y"):
            raise ReportError(f"{args.run} needs a /map and an x/y-triggered fault schedule")
        configs = [FaultInjectorConfig(schedule=(f"{text} {trigger}",),
                                       activation_delay=float(recorded.get("activation_delay", 0.5)))
                   for text in args.faults]
        for c in configs:
            c.validate().injector(vessel.thrusters)  # a bad fault text is refused before any run
    except (ReportError, ConfigError) as exc:
        print(f"s5_fault_sensitivity.py: {exc}", file=sys.stderr)
        return 2
    i0 = min(int(np.searchsorted(run.odom[:, 0], args.start)), len(run.odom) - 1)
    t0, x0 = float(run.odom[i0, 0]), run.odom[i0, 1:7]
    print(f"start t = {t0:.1f} s at ({x0[0]:.1f}, {x0[1]:.1f}) m; fault when {trigger} m; "
          f"{args.duration:g} s simulated; hull radius {vessel.hull.radius} m")
    print(f"{'mode':12s} {'fault':22s} {'onset t s':>9s} {'max|e_ct| after m':>17s} {'min clearance m':>15s} "
          f"{'contacts':>8s} {'progress after m':>16s} {'wall s':>6s}")
    for mode in args.modes:
        for text, config in zip(args.faults, configs):
            controller = TrackingController(vessel, ControllerConfig(mode=mode))
            controller.set_path(path)
            plant = PlantSimulator(vessel, x0, start_time=t0, occupancy=run.chart)
            wall = time.monotonic()
            log = run_closed_loop(controller, plant, args.duration, 0.1, config.injector(vessel.thrusters))
            wall = time.monotonic() - wall
            ct, _, progress = path_errors(log.state[:, :2], log.state[:, 2], path)
            after = log.t >= log.fault_time if log.fault_time is not None else np.zeros(len(log.t), bool)
            clearance = run.chart.clearance(log.state[:, :2]) - vessel.hull.radius
            onset = f"{log.fault_time:.1f}" if log.fault_time is not None else "-"
            worst = f"{np.abs(ct[after]).max():.2f}" if after.any() else "-"
            moved = f"{progress[-1] - progress[after][0]:.0f}" if after.any() else "-"
            print(f"{mode:12s} {text:22s} {onset:>9s} {worst:>17s} {clearance.min():15.2f} "
                  f"{plant.collision_count:8d} {moved:>16s} {wall:6.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
