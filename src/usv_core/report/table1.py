"""S1: the planner benchmark's CSV (scripts/benchmark_planners.py) as the paper's Table 1.

`planner_table(csv_path) -> str` (Markdown): for the S1 suite's sample budgets (the paper's 2500
and 5000), per planner, the mean planning time, path cost (eq. 11-12) and path length over the
solved runs, the number of runs and how many were solved, next to the paper's values; then the
paper's claims at each budget recomputed from our means (proposed vs Kino-RRT*: length, cost,
time; vs RRT*-smart: length), and a short table of the other budget kinds the CSV holds (first
solution, wall-clock budgets, OMPL) so nothing in the file is silently dropped.
"""
from __future__ import annotations

import csv
import math
import statistics
from pathlib import Path

from usv_core.report.errors import ReportError

PROPOSED = "kino_rrt_star_smart"
ORDER = ("rrt_star", "rrt_star_smart", "kino_rrt_star", PROPOSED)
NAMES = {"rrt_star": "RRT*", "rrt_star_smart": "RRT*-smart", "kino_rrt_star": "Kino-RRT*",
         PROPOSED: "proposed (kinodynamic RRT*-smart)"}
PAPER = {  # samples -> planner -> (time s, cost, length m): the paper's Table 1 (MATLAB, i7-12700)
    2500: {"rrt_star_smart": (0.45, None, 608.73), "kino_rrt_star": (0.67, 748.65, 752.49),
           PROPOSED: (0.56, 534.57, 612.31)},
    5000: {"rrt_star_smart": (0.63, None, 572.46), "kino_rrt_star": (1.34, 647.55, 698.65),
           PROPOSED: (0.92, 455.93, 555.58)},
}
REQUIRED = ("planner", "budget_kind", "budget", "seed", "solved", "time_s", "length_m", "cost")


def read_rows(csv_path: str | Path) -> list[dict]:
    path = Path(csv_path)
    try:
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as exc:
        raise ReportError(f"cannot read the planner benchmark CSV {path}: {exc}") from None
    if not rows:
        raise ReportError(f"{path}: no rows")
    missing = [c for c in REQUIRED if c not in rows[0]]
    if missing:
        raise ReportError(f"{path}: missing column(s) {missing} (is it scripts/benchmark_planners.py's CSV?)")
    return rows


def _num(value: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _solved(row: dict) -> bool:
    return str(row["solved"]).strip().lower() in ("true", "1", "yes")


def _mean(values) -> float:
    vals = [v for v in values if math.isfinite(v)]
    return statistics.fmean(vals) if vals else math.nan


def _fmt(v: float, spec: str) -> str:
    return format(v, spec) if v is not None and math.isfinite(v) else "–"


def aggregate(rows: list[dict], suite: str = "S1") -> dict[tuple[str, str, str], dict]:
    """(budget_kind, budget, planner) -> {n, solved, time, cost, length} (means over solved runs)."""
    groups: dict[tuple[str, str, str], list[dict]] = {}
    for r in rows:
        if "suite" in r and r["suite"] != suite:
            continue
        groups.setdefault((r["budget_kind"], r["budget"], r["planner"]), []).append(r)
    out = {}
    for key, rs in groups.items():
        ok = [r for r in rs if _solved(r)]
        out[key] = {"n": len(rs), "solved": len(ok), "time": _mean(_num(r["time_s"]) for r in ok),
                    "cost": _mean(_num(r["cost"]) for r in ok), "length": _mean(_num(r["length_m"]) for r in ok),
                    "maps": len({r.get("map") for r in rs})}
    return out


def paired_means(rows: list[dict], suite: str, budget: str, a: str, b: str, column: str):
    """Means of `column` for planners a and b over the (map, seed) runs both solved; (mean a, mean b, n)."""
    values: dict[str, dict] = {a: {}, b: {}}
    for r in rows:
        if ("suite" in r and r["suite"] != suite) or r["budget_kind"] != "samples" or r["budget"] != budget:
            continue
        if r["planner"] in values and _solved(r):
            values[r["planner"]][(r.get("map"), r["seed"])] = _num(r[column])
    common = sorted(set(values[a]) & set(values[b]))
    if not common:
        return math.nan, math.nan, 0
    return (_mean(values[a][k] for k in common), _mean(values[b][k] for k in common), len(common))


def _pct(ours: float, ref: float) -> str:
    if not (math.isfinite(ours) and math.isfinite(ref)) or ref == 0:
        return "–"
    return f"{100.0 * (ours - ref) / ref:+.2f} %"


def planner_table(csv_path: str | Path, suite: str = "S1") -> str:
    """The Markdown of the module docstring."""
    rows = read_rows(csv_path)
    agg = aggregate(rows, suite)
    if not agg:
        raise ReportError(f"{csv_path}: no rows of suite {suite}")
    lines = [f"# Table 1 — planner comparison ({suite}, from `{Path(csv_path).name}`)", "",
             "Means over the solved runs (maps x seeds as in the CSV); the paper's values (MATLAB 2019a, "
             "i7-12700, mean of 10 runs) beside ours. Times are wall-clock on the machine that ran the "
             "benchmark; the geometric planners' cost is eq. 11-12 evaluated on their polyline "
             "(the paper gives none).", "",
             "| samples | algorithm | runs (solved) | time (s) | path cost | path length (m) | paper time (s) | paper cost | paper length (m) |",
             "|---|---|---|---|---|---|---|---|---|"]
    budgets = sorted({b for (k, b, _) in agg if k == "samples"}, key=_num)
    for b in budgets:
        for planner in ORDER:
            a = agg.get(("samples", b, planner))
            if a is None:
                continue
            paper = PAPER.get(int(_num(b)), {}).get(planner, (None, None, None))
            lines.append(f"| {b} | {NAMES[planner]} | {a['n']} ({a['solved']}) | {_fmt(a['time'], '.3f')} | "
                         f"{_fmt(a['cost'], '.2f')} | {_fmt(a['length'], '.2f')} | "
                         + " | ".join(_fmt(v, ".2f") if v is not None else "–" for v in paper) + " |")
    lines += ["", "Claims (proposed vs the baselines), ours and the paper's; ours are paired: means over "
              "the runs (same map, same seed) that both planners solved:", "",
              "| samples | comparison | ours | paired runs | paper |", "|---|---|---|---|---|"]
    for b in budgets:
        p = agg.get(("samples", b, PROPOSED))
        if p is None:
            continue
        pp = PAPER.get(int(_num(b)), {})
        for ref, metric, col in (("kino_rrt_star", "path length", "length"), ("kino_rrt_star", "path cost", "cost"),
                                 ("kino_rrt_star", "running time", "time"), ("rrt_star_smart", "path length", "length")):
            if agg.get(("samples", b, ref)) is None:
                continue
            column = {"time": "time_s", "cost": "cost", "length": "length_m"}[col]
            ours, theirs, n = paired_means(rows, suite, b, PROPOSED, ref, column)
            idx = {"time": 0, "cost": 1, "length": 2}[col]
            paper_val = (_pct(pp[PROPOSED][idx], pp[ref][idx])
                         if PROPOSED in pp and ref in pp and pp[ref][idx] is not None else "–")
            lines.append(f"| {b} | {metric} vs {NAMES[ref]} | {_pct(ours, theirs)} | {n} | {paper_val} |")
    others = sorted((k for k in agg if k[0] != "samples"), key=lambda k: (k[0], _num(k[1]), k[2]))
    if others:
        lines += ["", "Other budgets in the CSV (first = stop at the first solution within K samples; "
                  "seconds = wall-clock budget):", "",
                  "| budget | planner | runs (solved) | time (s) | path cost | path length (m) |",
                  "|---|---|---|---|---|---|"]
        for kind, b, planner in others:
            a = agg[(kind, b, planner)]
            lines.append(f"| {kind} {b} | {NAMES.get(planner, planner)} | {a['n']} ({a['solved']}) | "
                         f"{_fmt(a['time'], '.3f')} | {_fmt(a['cost'], '.2f')} | {_fmt(a['length'], '.2f')} |")
    return "\n".join(lines) + "\n"
