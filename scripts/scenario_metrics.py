#!/usr/bin/env python3
"""Tracking metrics of recorded scenario runs (S3/S4/S5), read from their bags with rosbags.

    python scripts/scenario_metrics.py RUN_DIR [RUN_DIR ...] [--json FILE]

RUN_DIR is what scripts/run_scenario.sh made (run.yaml, params.yaml, bag/). The metrics are the
report's (usv_core.report: load_run + evaluate_run; scripts/report.py writes them with figures):
RMS and max cross-track error before the fault (the whole segment, and "settled" from the
scenario's settle_time), after the fault, the RMS / max yaw deviation from the path after the
fault and the course change after it, plus the lock-step bookkeeping (odometry samples,
commands, fallbacks, solve time). This script prints them as one table per scenario and, with
several runs of one scenario, the ratios to the traditional controller's run.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from usv_core.report import ReportError
from usv_core.report.evaluation import evaluate_run
from usv_core.report.rundata import load_run


def run_metrics(run_dir: Path) -> dict:
    """evaluate_run's metrics of one run, plus where the vessel ended (x, m)."""
    run = load_run(run_dir)
    if len(run.odom) == 0:
        raise ReportError(f"{run_dir}: the bag has no /usv/odom")
    return {**evaluate_run(run), "final_x_m": float(run.odom[-1, 1])}


def _ratio(r: dict, base: dict, key: str) -> float:
    return r[key] / base[key] if r.get(key) is not None and base.get(key) else math.nan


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
    try:
        results = [run_metrics(d) for d in args.runs]
    except ReportError as exc:
        print(f"scenario_metrics.py: {exc}", file=sys.stderr)
        return 2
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
                after = _ratio(r, base, "rms_ct_after_m")
                before = _ratio(r, base, "rms_ct_before_m")
                settled = _ratio(r, base, "rms_ct_before_settled_m")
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
