#!/usr/bin/env python3
"""Tracking metrics of recorded scenario runs (S3/S4/S5), read from their bags with rosbags.

    python scripts/scenario_metrics.py RUN_DIR [RUN_DIR ...] [--json FILE]

RUN_DIR is what scripts/run_scenario.sh made: run.yaml (scenario, controller), params.yaml (the
parameter file of the run) and bag/. From the bag: /usv/odom (the vessel's pose at each sim time),
/usv/fault (the fault onset = the stamp of the first non-empty FaultStatus), /controller/status
(solve times, fallbacks), /usv/thrust_cmd and /usv/thrust_actual; the reference is the
controller's straight line from params.yaml or the recorded /usv/reference_path.

Per run: RMS and max cross-track error before the fault (the whole segment, and "settled" from
the scenario's settle_time), after the fault, the RMS / max yaw deviation from the path after the
fault and the course change after it (usv_core.metrics), plus the lock-step bookkeeping (odometry
samples, commands, fallbacks, solve time). With several runs of one scenario, the ratios to the
traditional controller's run are printed too.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import yaml

from usv_core.control.reference import PolylinePath, StraightLine
from usv_core.metrics import tracking_metrics
from usv_core.recording.reader import BagReader


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def load_run(run_dir: Path) -> dict:
    manifest = yaml.safe_load((run_dir / "run.yaml").read_text())
    params = yaml.safe_load((run_dir / "params.yaml").read_text())
    scenario = (params.get("scenario") or {}).get("ros__parameters") or {}
    ctrl = (params.get("controller") or {}).get("ros__parameters") or {}
    ref = ctrl.get("reference") or {}
    odom, faults, status, cmds, actual, paths = [], [], [], [], [], []
    with BagReader(run_dir / "bag") as bag:
        wanted = [t for t in ("/usv/odom", "/usv/fault", "/controller/status", "/usv/thrust_cmd",
                              "/usv/thrust_actual", "/usv/reference_path") if t in bag.topics()]
        for topic, _, msg in bag.decoded(wanted):
            if topic == "/usv/odom":
                p, q, tw = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
                odom.append((_ns(msg.header.stamp), p.x, p.y, _yaw(q), tw.linear.x, tw.linear.y, tw.angular.z))
            elif topic == "/usv/fault":
                faults.append((_ns(msg.header.stamp), len(msg.faults)))
            elif topic == "/controller/status":
                status.append((_ns(msg.header.stamp), msg.solve_time, msg.fallback, msg.ok))
            elif topic == "/usv/thrust_cmd":
                cmds.append((_ns(msg.header.stamp), msg.left, msg.right))
            elif topic == "/usv/thrust_actual":
                actual.append((_ns(msg.header.stamp), msg.left, msg.right))
            elif topic == "/usv/reference_path":
                paths.append([(ps.pose.position.x, ps.pose.position.y) for ps in msg.poses])
    if not odom:
        raise SystemExit(f"{run_dir}: the bag has no /usv/odom")
    if ref.get("source", "path") == "line":
        path = StraightLine(ref.get("line_origin", [0.0, 0.0]), float(ref.get("line_heading", 0.0)))
    elif paths:
        path = PolylinePath(paths[-1])
    else:
        raise SystemExit(f"{run_dir}: path reference but no /usv/reference_path in the bag")
    return {"dir": run_dir, "manifest": manifest, "scenario": scenario, "path": path,
            "odom": np.array(odom, dtype=float), "faults": faults, "status": status,
            "cmds": cmds, "actual": actual}


def run_metrics(run: dict) -> dict:
    odom = run["odom"]
    # one sample per sim time (the plant republishes its first odometry until the first command)
    _, first = np.unique(odom[:, 0], return_index=True)
    odom = odom[np.sort(first)]
    t = odom[:, 0] * 1e-9
    onset = next((s * 1e-9 for s, n in run["faults"] if n > 0), None)
    settle = float(run["scenario"].get("settle_time", 0.0))
    whole = tracking_metrics(t, odom[:, 1:3], odom[:, 3], run["path"], onset)
    settled = tracking_metrics(t, odom[:, 1:3], odom[:, 3], run["path"], onset, before_start=settle)
    solve = np.array([s[1] for s in run["status"]]) * 1e3 if run["status"] else np.zeros(1)
    fallbacks = sum(1 for s in run["status"] if s[2] != 0)
    cmd_stamps = [c[0] for c in run["cmds"]]
    odom_stamps = set(odom[:, 0].astype(np.int64).tolist())
    fault_x = None
    if onset is not None:
        fault_x = float(odom[np.searchsorted(t, onset - 1e-9), 1])
    return {
        "run": str(run["dir"]), "scenario": run["manifest"].get("scenario"),
        "controller": run["manifest"].get("controller"),
        "first_sample_s": float(t[0]), "sim_time_s": float(t[-1] - t[0]), "odometry_samples": int(len(t)),
        "commands": len(cmd_stamps),
        "odometry_without_command": int(len(odom_stamps - set(cmd_stamps))),
        "fallback_steps": int(fallbacks),
        "solve_time_p50_ms": float(np.percentile(solve, 50)), "solve_time_p99_ms": float(np.percentile(solve, 99)),
        "fault_time_s": onset, "fault_x_m": fault_x, "settle_time_s": settle,
        "rms_ct_before_m": whole.rms_ct_before, "max_ct_before_m": whole.max_ct_before,
        "rms_ct_before_settled_m": settled.rms_ct_before, "max_ct_before_settled_m": settled.max_ct_before,
        "rms_ct_after_m": whole.rms_ct_after, "max_ct_after_m": whole.max_ct_after,
        "rms_yaw_after_rad": whole.rms_yaw_after, "max_yaw_after_rad": whole.max_yaw_after,
        "yaw_change_after_rad": whole.yaw_deviation_after, "final_ct_m": whole.final_ct,
        "final_x_m": float(odom[-1, 1]),
    }


COLUMNS = [  # key, header, width, format
    ("controller", "controller", 11, "s"), ("sim_time_s", "sim s", 6, ".1f"),
    ("fault_time_s", "fault t", 7, ".1f"), ("fault_x_m", "fault x", 7, ".1f"),
    ("rms_ct_before_m", "RMS ct<", 7, ".3f"), ("max_ct_before_m", "max ct<", 7, ".3f"),
    ("rms_ct_before_settled_m", "RMS ct<s", 8, ".3f"), ("rms_ct_after_m", "RMS ct>", 7, ".3f"),
    ("max_ct_after_m", "max ct>", 7, ".3f"), ("rms_yaw_after_rad", "RMS yaw>", 8, ".3f"),
    ("max_yaw_after_rad", "max yaw>", 8, ".3f"), ("yaw_change_after_rad", "dpsi>", 6, ".3f"),
    ("fallback_steps", "fallbk", 6, "d"), ("solve_time_p50_ms", "p50 ms", 6, ".2f"),
    ("solve_time_p99_ms", "p99 ms", 6, ".2f")]


def _cell(value, width: int, spec: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return f"{'-':>{width}}"
    return f"{value:>{width}{spec}}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Tracking metrics of recorded scenario runs")
    ap.add_argument("runs", nargs="+", type=Path, help="run directories of scripts/run_scenario.sh")
    ap.add_argument("--json", type=Path, help="also write the metrics here")
    args = ap.parse_args(argv)
    results = [run_metrics(load_run(d)) for d in args.runs]
    by_scenario: dict[str, list[dict]] = {}
    for r in results:
        by_scenario.setdefault(r["scenario"], []).append(r)
    print("units: m, rad, s; '<' before the fault (whole; 's' = from settle_time), '>' after it")
    for scenario, rows in by_scenario.items():
        print(f"\n{scenario}:")
        print(" ".join(f"{h:>{w}s}" for _, h, w, _ in COLUMNS))
        for r in rows:
            print(" ".join(_cell(r[k], w, f) for k, _, w, f in COLUMNS) + f"   {r['run']}")
        base = next((r for r in rows if r["controller"] == "traditional"), None)
        if base is not None:
            for r in rows:
                if r is base:
                    continue
                after = r["rms_ct_after_m"] / base["rms_ct_after_m"] if base["rms_ct_after_m"] else math.nan
                before = r["rms_ct_before_m"] / base["rms_ct_before_m"] if base["rms_ct_before_m"] else math.nan
                settled = (r["rms_ct_before_settled_m"] / base["rms_ct_before_settled_m"]
                           if base["rms_ct_before_settled_m"] else math.nan)
                r["ratio_rms_ct_after_vs_traditional"] = after
                r["ratio_rms_ct_before_vs_traditional"] = before
                r["ratio_rms_ct_before_settled_vs_traditional"] = settled
                print(f"  {r['controller']} / traditional: RMS cross-track after the fault {after:.2f}x, "
                      f"before it {before:.3f}x (settled {settled:.3f}x)")
        for r in rows:
            if r["first_sample_s"] > 0.15:
                print(f"  WARNING: {r['controller']}: the bag starts at t = {r['first_sample_s']:.1f} s "
                      "(the start of the run was not recorded)")
            if r["odometry_without_command"]:
                print(f"  note: {r['controller']}: {r['odometry_without_command']} odometry samples without a "
                      "recorded command")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
