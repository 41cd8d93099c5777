"""The report of a set of runs: figures, metrics JSON and a Markdown summary.

`write_report(run_dirs, out_dir)` loads every run (rundata), evaluates it (evaluation), groups
the runs by scenario, draws each scenario's figures (figures; in `out_dir/<scenario>/` when
there are several scenarios, else in `out_dir`) and writes `metrics.json` and `summary.md`.
Runs of one scenario that track a planned path are checked to have tracked the same path.
"""
from __future__ import annotations

import dataclasses
import json
import logging
import math
from pathlib import Path
from typing import Sequence

import numpy as np

from usv_core.report.errors import ReportError
from usv_core.report.evaluation import evaluate_run
from usv_core.report.figures import write_figures
from usv_core.report.rundata import RunData, display_name, load_run

LOG = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class Report:
    out_dir: Path
    metrics_json: Path
    summary_md: Path
    figures: dict[str, list[Path]]   # scenario -> PNG files
    metrics: list[dict]


def _fmt(value, spec: str = ".2f", none: str = "–") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return none
    if isinstance(value, bool):
        return "yes" if value else "no"
    return format(value, spec)


def same_plan(runs: Sequence[RunData]) -> bool | None:
    """True if every tracking run tracked the identical recorded path (None: fewer than two such runs)."""
    paths = [r.path_xy for r in runs if r.path_xy is not None and len(r.odom)]
    if len(paths) < 2:
        return None
    return all(p.shape == paths[0].shape and np.array_equal(p, paths[0]) for p in paths[1:])


def comparison(rows: Sequence[dict]) -> dict:
    """Each run against the traditional MPC's run of the same scenario (ratios and differences)."""
    base = next((r for r in rows if r.get("controller") == "traditional"), None)
    out = {}
    if base is None:
        return out
    for r in rows:
        if r is base or r.get("odometry_samples", 0) == 0:
            continue
        entry = {}
        for key in ("rms_ct_after_m", "max_ct_after_m", "rms_ct_before_settled_m"):
            a, b = r.get(key), base.get(key)
            entry[f"ratio_{key}"] = a / b if a is not None and b else None
        for key in ("min_clearance_m", "min_clearance_after_fault_m"):
            a, b = r.get(key), base.get(key)
            entry[f"diff_{key}"] = a - b if a is not None and b is not None else None
        out[r["label"]] = entry
    return out


def acceptance(rows: Sequence[dict]) -> str | None:
    """The issue's S5 acceptance in words, from the metrics (None when not a fault + goal scenario)."""
    base = next((r for r in rows if r.get("controller") == "traditional"), None)
    ftc = next((r for r in rows if r.get("controller") == "rbf_ftc"), None)
    if base is None or ftc is None or ftc.get("goal_reached") is None:
        return None
    ftc_ok = bool(ftc["goal_reached"]) and ftc.get("collisions") == 0
    base_fails = bool(base.get("collisions")) or bool(base.get("left_corridor"))
    lines = [
        f"- rbf_ftc: goal region {'reached' if ftc['goal_reached'] else 'NOT reached'}"
        f"{' after ' + _fmt(ftc.get('time_to_goal_s'), '.0f') + ' s' if ftc['goal_reached'] else ''}, "
        f"{ftc.get('collisions')} collision(s), minimum hull clearance {_fmt(ftc.get('min_clearance_m'))} m, "
        f"{'left' if ftc.get('left_corridor') else 'stayed in'} the ±{_fmt(ftc.get('corridor_half_width_m'), 'g')} m corridor.",
        f"- traditional: goal region {'reached' if base['goal_reached'] else 'NOT reached'}, "
        f"{base.get('collisions')} collision(s), minimum hull clearance {_fmt(base.get('min_clearance_m'))} m, "
        f"{'left' if base.get('left_corridor') else 'stayed in'} the corridor"
        f"{' for ' + _fmt(base.get('time_outside_corridor_s'), '.1f') + ' s' if base.get('left_corridor') else ''}.",
    ]
    if ftc_ok and base_fails:
        verdict = ("**Met**: rbf_ftc reaches the goal without a collision; the traditional MPC, under the "
                   "same fault, " + ("collides." if base.get("collisions") else "leaves the safety corridor."))
    elif ftc_ok:
        verdict = ("**Not met as stated**: rbf_ftc reaches the goal without a collision, but the traditional "
                   "MPC neither collides nor leaves the corridor under this fault; the difference is in the "
                   "tracking error and clearance (table above), not a collision.")
    else:
        verdict = "**Not met**: rbf_ftc did not reach the goal region without a collision."
    return "\n".join(lines + ["", verdict])


COLUMNS = (  # key, header, format
    ("fault", "fault", "s"), ("fault_time_s", "onset t (s)", ".1f"),
    ("rms_ct_before_settled_m", "RMS e_ct before (m)", ".3f"), ("max_ct_before_settled_m", "max e_ct before (m)", ".3f"),
    ("rms_ct_after_m", "RMS e_ct after (m)", ".3f"), ("max_ct_after_m", "max e_ct after (m)", ".3f"),
    ("max_yaw_after_rad", "max yaw dev. after (rad)", ".3f"),
    ("collisions", "collisions", "d"), ("min_clearance_m", "min clearance (m)", ".2f"),
    ("min_clearance_after_fault_m", "min clearance after fault (m)", ".2f"),
    ("time_outside_corridor_s", "outside corridor (s)", ".1f"),
    ("time_to_goal_s", "time to goal (s)", ".1f"), ("final_goal_distance_m", "final goal dist. (m)", ".1f"),
    ("solve_time_mean_ms", "solve mean (ms)", ".2f"), ("solve_time_p50_ms", "solve p50 (ms)", ".2f"),
    ("solve_time_p95_ms", "solve p95 (ms)", ".2f"), ("solve_time_max_ms", "solve max (ms)", ".1f"),
    ("fallback_steps", "fallbacks", "d"),
    ("fault_source", "fault source", "s"), ("est_detection_delay_s", "detection delay (s)", ".2f"),
    ("est_isolation_correct", "thruster isolated right", "s"), ("est_kind_10s", "estimated kind at 10 s", "s"),
    ("est_lambda_error_10s", "lambda_hat error at 10 s", ".3f"),
    ("est_tmax_error_10s", "T_max_hat error at 10 s (N)", ".1f"),
    ("est_false_alarms", "false alarms", "d"),
)


def metrics_table(rows: Sequence[dict]) -> str:
    """Markdown table, one column per run (the runs side by side read better than 18 columns)."""
    tracked = [r for r in rows if r.get("odometry_samples")]
    head = "| metric | " + " | ".join(r["label"] for r in tracked) + " |"
    sep = "|---|" + "---|" * len(tracked)
    body = []
    for key, header, spec in COLUMNS:
        if all(r.get(key) is None for r in tracked):
            continue
        body.append(f"| {header} | " + " | ".join(_fmt(r.get(key), spec) for r in tracked) + " |")
    return "\n".join([head, sep, *body])


PLAN_COLUMNS = (("planner", "planner", "s"), ("seed", "seed", "d"), ("path_length_m", "path length (m)", ".1f"),
                ("path_cost", "path cost", ".1f"), ("planning_time_s", "planning time (s)", ".3f"),
                ("iterations", "iterations", "d"), ("tpbvp_calls", "TPBVP calls", "d"))


def plan_table(rows: Sequence[dict]) -> str:
    """Markdown table of the plans of planning-only runs (S2), one row per run."""
    planned = [r for r in rows if r.get("plan") and not r.get("odometry_samples")]
    if not planned:
        return ""
    head = "| " + " | ".join(h for _, h, _ in PLAN_COLUMNS) + " |"
    sep = "|" + "---|" * len(PLAN_COLUMNS)
    body = ["| " + " | ".join(_fmt(r["plan"].get(k), spec) if spec != "s" else str(r["plan"].get(k))
                              for k, _, spec in PLAN_COLUMNS) + " |" for r in planned]
    return "\n".join([head, sep, *body])


def markdown(scenario_rows: dict[str, list[dict]], figures: dict[str, list[Path]], notes: dict[str, list[str]],
             out_dir: Path) -> str:
    parts = ["# Run report", ""]
    parts.append("Metrics from the recorded bags (`scripts/report.py`). e_ct = cross-track error to the "
                 "tracked path; *before* = from the scenario's settle time to the fault onset, *after* = from "
                 "the onset to the end. Clearance = the plant's hull-circle clearance to `/map` (hull radius "
                 "from vessel.yaml). Corridor = |e_ct| within the hull safety margin, inside which the hull "
                 "keeps clear of everything the plan avoided. Solve times are wall-clock on the machine that "
                 "ran the scenario.")
    for scenario, rows in scenario_rows.items():
        parts += ["", f"## {scenario}", ""]
        desc = next((r.get("description") for r in rows if r.get("description")), None)
        if desc:
            parts += [desc, ""]
        for r in rows:
            parts.append(f"- `{r['label']}`: {display_name(r['label'])} — run `{r['run']}`")
        if any(r.get("odometry_samples") for r in rows):
            parts += ["", metrics_table(rows), ""]
        table = plan_table(rows)
        if table:
            parts += ["", table, ""]
        verdict = acceptance(rows)
        if verdict:
            parts += ["### Acceptance", "", verdict, ""]
        for note in notes.get(scenario, []):
            parts.append(f"- {note}")
        if figures.get(scenario):
            parts += ["", "### Figures", ""]
            for f in figures[scenario]:
                rel = f.relative_to(out_dir) if f.is_relative_to(out_dir) else f
                parts.append(f"![{f.stem}]({rel.as_posix()})")
    return "\n".join(parts) + "\n"


def write_report(run_dirs: Sequence[str | Path], out_dir: str | Path, figures: bool = True) -> Report:
    """Figures, metrics.json and summary.md of the runs into out_dir (created; files replaced)."""
    if not run_dirs:
        raise ReportError("no run directories given")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = [load_run(d) for d in run_dirs]
    by_scenario: dict[str, list[RunData]] = {}
    for run in runs:
        by_scenario.setdefault(run.scenario, []).append(run)
    rows_by: dict[str, list[dict]] = {}
    notes: dict[str, list[str]] = {}
    fig_files: dict[str, list[Path]] = {}
    for scenario, group in by_scenario.items():
        rows = []
        for run in group:
            row = evaluate_run(run)
            row["description"] = run.section("scenario").get("description")
            if run.plan:
                row["plan"] = {k: run.plan.get(k) for k, _, _ in PLAN_COLUMNS}
            rows.append(row)
        rows_by[scenario] = rows
        n = notes.setdefault(scenario, [])
        same = same_plan(group)
        if same is not None:
            n.append("every run tracked the identical planned path (same seed, same planner): "
                     + ("yes" if same else "**NO** — the comparison is between different paths"))
        plan = next((r.plan for r in group if r.plan and len(r.odom)), None)
        if plan:
            n.append(f"plan: {plan.get('planner')} seed {plan.get('seed')}, {_fmt(plan.get('path_length_m'), '.1f')} m, "
                     f"cost {_fmt(plan.get('path_cost'), '.1f')}, {_fmt(plan.get('planning_time_s'), '.2f')} s, "
                     f"{plan.get('iterations')} iterations")
        for r in rows:
            if r.get("first_sample_s") and r["first_sample_s"] > 0.15:
                n.append(f"WARNING: {r['label']}: the bag starts at t = {r['first_sample_s']:.1f} s")
            if r.get("collision_checked") and (r.get("collision_check_from_s") or 0.0) > (r.get("first_sample_s") or 0.0) + 0.15:
                n.append(f"WARNING: {r['label']}: collision checking starts at t = {r['collision_check_from_s']:.1f} s "
                         "(the plant had no /map before): contacts before it are not counted")
            if r.get("commands_missing_from_bag"):
                n.append(f"{r['label']}: {r['commands_missing_from_bag']} control period(s) with no command in the "
                         f"bag although the plant did not record zero thrust for them: messages the recorder lost "
                         f"(a plant timeout would be in the plant's log); stamps {r['stamps_without_command_s'][:5]} s")
            if r.get("zero_thrust_steps_without_command"):
                n.append(f"{r['label']}: {r['zero_thrust_steps_without_command']} step(s) without a command: the plant "
                         "applied zero thrust (command timeout; see its log)")
        if figures:
            where = out if len(by_scenario) == 1 else out / scenario
            vessel = group[0].vessel()
            fig_files[scenario] = write_figures(group, where, vessel.thrusters.arm,
                                                corridor=vessel.hull.safety_margin)
    all_rows = [r for rows in rows_by.values() for r in rows]
    metrics = {"runs": all_rows, "comparison": {s: comparison(rows) for s, rows in rows_by.items()},
               "notes": notes}
    metrics_json = out / "metrics.json"
    metrics_json.write_text(json.dumps(metrics, indent=2))
    summary_md = out / "summary.md"
    summary_md.write_text(markdown(rows_by, fig_files, notes, out))
    LOG.info("report of %d run(s) written to %s", len(runs), out)
    return Report(out, metrics_json, summary_md, fig_files, all_rows)
