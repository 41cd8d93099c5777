#!/usr/bin/env python3
"""The report of recorded runs: PNG figures (paper Figs. 7-15), metrics.json and summary.md.

    python scripts/report.py RUN_DIR [RUN_DIR ...] [--out DIR] [--no-figures]
    python scripts/report.py --planner-csv runs/benchmarks/planners_*.csv [--out DIR]   # S1: Table 1

RUN_DIR: directories written by scripts/run_scenario.sh (run.yaml, params.yaml, bag/...). Runs of
one scenario (e.g. s5 traditional and s5 rbf_ftc) share every figure's axes. Default --out: the
single run's `report/` folder, or `runs/report-<YYYYmmdd-HHMMSS>/` for several runs.
The work is done by usv_core.report (rundata, evaluation, figures, summary, table1).
Exit code 0, or 1 with a message naming the file when a run or CSV cannot be read.
"""
from __future__ import annotations

import argparse
import datetime
import logging
import sys
from pathlib import Path

from usv_core.errors import UsvError
from usv_core.report.summary import write_report
from usv_core.report.table1 import planner_table

REPO = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Figures, metrics and a summary of recorded runs")
    ap.add_argument("runs", nargs="*", type=Path, help="run directories of scripts/run_scenario.sh")
    ap.add_argument("--out", type=Path, help="output directory (created)")
    ap.add_argument("--planner-csv", type=Path, help="S1: the planner benchmark CSV -> table1.md")
    ap.add_argument("--no-figures", action="store_true", help="metrics and summary only")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="report.py: %(message)s")
    if not args.runs and not args.planner_csv:
        ap.error("give run directories and/or --planner-csv")
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = args.out or (args.runs[0] / "report" if len(args.runs) == 1 else REPO / "runs" / f"report-{stamp}")
    try:
        if args.planner_csv:
            out.mkdir(parents=True, exist_ok=True)
            table = out / "table1.md"
            table.write_text(planner_table(args.planner_csv))
            print(f"report.py: Table 1 -> {table}")
        if args.runs:
            report = write_report(args.runs, out, figures=not args.no_figures)
            n = sum(len(v) for v in report.figures.values())
            print(f"report.py: {len(args.runs)} run(s) -> {report.summary_md}, {report.metrics_json}, {n} figure(s)")
    except UsvError as exc:  # ReportError, or a bad recorded path / map (all name the problem)
        print(f"report.py: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
