"""The report of recorded runs: bags -> arrays -> metrics, figures, summaries.

* rundata.py  — `load_run(RUN_DIR)`: a run directory of scripts/run_scenario.sh (run.yaml,
  params.yaml, plan.yaml, bag/) read into numpy arrays per topic (rosbags, no rclpy);
* evaluation.py — `evaluate_run(run)`: tracking metrics (usv_core.metrics) before / after the
  fault, collisions, clearance, the safety corridor, time to goal, solve-time statistics;
* figures.py  — the paper's Figs. 7-15 as PNG files, several runs on the same axes;
* summary.py  — the metrics JSON and the Markdown summary of a set of runs;
* table1.py   — the S1 planner benchmark CSV as the paper's Table 1 (Markdown);
* planner_benchmark.py — the planner benchmark's report: excess over L*, paired-bootstrap
  intervals of the ratios, the paper's claims with their verdict (scripts/benchmark_planners.py).

`scripts/report.py` only parses arguments and calls `write_report` / `planner_table`.
"""
from usv_core.report.errors import ReportError  # noqa: F401
