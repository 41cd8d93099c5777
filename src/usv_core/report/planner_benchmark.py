"""The planner benchmark's statistics (scripts/benchmark_planners.py): from its runs (CSV rows),
per map set, termination rule and budget, each planner's solved fraction (Wilson 95 %), time,
cost, length and excess over the geodesic optimum L*; the paired ratios proposed / baseline
(ratio of means with the paired-bootstrap 95 % interval of usv_core.campaign.stats, and the
median of the per-map ratios); and the paper's Table 1 claims with the pre-registered verdict.

Runs are paired by map (and planner seed) over the maps where both planners solved. Map sets: S1's
`constrained` (the clutter, corridor and maze families pooled), each family, `open` (the
benchmark:<seed> maps), and S2's harbour.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

from usv_core.campaign.stats import Interval, paired_ratio, proportion, summary
from usv_core.report.table1 import PAPER

PROPOSED = "kino_rrt_star_smart"
OMPL = ("ompl_rrtstar", "ompl_informed_rrtstar", "ompl_control_rrt")
ORDER = ("rrt_star", "rrt_star_smart", "kino_rrt_star", PROPOSED) + OMPL
NAMES = {"rrt_star": "RRT\\*", "rrt_star_smart": "RRT\\*-smart", "kino_rrt_star": "Kino-RRT\\*",
         PROPOSED: "**proposed**", "ompl_rrtstar": "OMPL RRTstar",
         "ompl_informed_rrtstar": "OMPL InformedRRTstar", "ompl_control_rrt": "OMPL control RRT"}
KIND_TITLES = {"first": "first solution (Alg. 1 \"Break\"), K = iteration cap",
               "samples": "anytime, all K samples used",
               "seconds": "wall-clock budgets"}
CONSTRAINED = ("clutter", "corridor", "maze")
#: metric -> CSV column
METRICS = {"length": "length_m", "cost": "cost", "time": "time_s", "excess": "excess"}
#: (baseline, metric) -> the paper's ratio proposed / baseline at K = 5000 (Table 1)
PAPER_CLAIMS = {(ref, metric): PAPER[5000][PROPOSED][i] / PAPER[5000][ref][i]
                for ref, metric, i in (("kino_rrt_star", "length", 2), ("kino_rrt_star", "cost", 1),
                                       ("kino_rrt_star", "time", 0), ("rrt_star_smart", "length", 2))}
_NUMERIC = ("budget", "time_s", "length_m", "cost", "tpbvp_calls", "iterations", "lstar_m",
            "lstar_error_m", "line_m", "excess", "seed")


# --- rows ---------------------------------------------------------------------------------------------
def read_runs(paths) -> list[dict]:
    """The rows of one or more benchmark CSVs, numbers as floats and `solved` as bool."""
    rows = []
    for path in paths:
        with Path(path).open(newline="") as fh:
            rows += [normalise(r) for r in csv.DictReader(fh)]
    return rows


def normalise(row: dict) -> dict:
    out = dict(row)
    for key in _NUMERIC:
        if key in out:
            try:
                out[key] = float(out[key])
            except (TypeError, ValueError):
                out[key] = math.nan
    if isinstance(out.get("solved"), str):
        out["solved"] = out["solved"].strip().lower() in ("true", "1")
    return out


def map_sets(rows: list[dict]) -> dict[str, list[dict]]:
    """Set name -> its rows, in report order."""
    sets: dict[str, list[dict]] = {}
    s1 = [r for r in rows if r["suite"] == "S1"]
    if any(r["family"] in CONSTRAINED for r in s1):
        sets["S1 constrained (clutter + corridor + maze)"] = [r for r in s1 if r["family"] in CONSTRAINED]
        for fam in CONSTRAINED:
            if any(r["family"] == fam for r in s1):
                sets[f"S1 {fam}"] = [r for r in s1 if r["family"] == fam]
    if any(r["family"] == "open" for r in s1):
        sets["S1 open"] = [r for r in s1 if r["family"] == "open"]
    if any(r["suite"] == "S2" for r in rows):
        sets["S2 harbour"] = [r for r in rows if r["suite"] == "S2"]
    return sets


def cells(rows: list[dict]) -> list[tuple[str, float]]:
    """(budget kind, budget) present, in report order."""
    kinds = {k: i for i, k in enumerate(KIND_TITLES)}
    return sorted({(r["budget_kind"], r["budget"]) for r in rows}, key=lambda c: (kinds[c[0]], c[1]))


def select(rows, kind: str, budget: float, planner: str) -> list[dict]:
    return [r for r in rows if r["budget_kind"] == kind and r["budget"] == budget and r["planner"] == planner]


def paired(a_rows: list[dict], b_rows: list[dict], metric: str) -> tuple[Interval, float]:
    """Ratio of means a / b of `metric` over the pairs both solved, with its paired-bootstrap 95 %
    interval, and the median of the per-pair ratios. Runs pair by map and, with several runs on a
    map, in the order of their planner seeds (OMPL's runs all carry OMPL's one global seed)."""
    column = METRICS[metric]

    def by_map(rows):
        out: dict = {}
        for r in sorted(rows, key=lambda r: r["seed"]):
            out.setdefault(r["map"], []).append(r)
        return out
    a_by, b_by = by_map(a_rows), by_map(b_rows)
    pairs = [(x[column], y[column]) for m in a_by if m in b_by for x, y in zip(a_by[m], b_by[m])
             if x["solved"] and y["solved"]]
    if not pairs:
        return Interval(math.nan, math.nan, math.nan, 0), math.nan
    a, b = zip(*pairs)
    return paired_ratio(a, b)


def verdict(ratio: Interval, paper: float) -> str:
    """The pre-registered decision from the 95 % interval of the ratio of means."""
    if ratio.n == 0 or not (math.isfinite(ratio.low) and math.isfinite(ratio.high)):
        return "not evaluable"
    if ratio.low > 1.0:
        return "does not hold (reversed)"
    if ratio.high >= 1.0:
        return "not shown (interval contains 1)"
    size = ("as claimed" if ratio.low <= paper <= ratio.high
            else "larger than claimed" if ratio.high < paper else "smaller than claimed")
    return f"direction holds, size {size}"


# --- Markdown -----------------------------------------------------------------------------------------
def _f(x, digits=2) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _ratio(iv: Interval, median: float) -> str:
    if iv.n == 0:
        return "–"
    return f"{_f(iv.estimate, 3)} [{_f(iv.low, 3)}, {_f(iv.high, 3)}] ({_f(median, 3)})"


def _pct(iv: Interval) -> str:
    if iv.n == 0:
        return "–"
    return (f"{100 * (iv.estimate - 1):+.1f} % [{100 * (iv.low - 1):+.1f}, {100 * (iv.high - 1):+.1f}]"
            if math.isfinite(iv.low) else f"{100 * (iv.estimate - 1):+.1f} %")


def maps_table(rows: list[dict]) -> list[str]:
    by_map = {}
    for r in rows:
        by_map.setdefault(r["map"], r)
    lines = ["| map | family | L\\* m | ± m | L\\* / straight line |", "|---|---|---|---|---|"]
    for m, r in by_map.items():
        lines.append(f"| `{m}` | {r['family']} | {_f(r['lstar_m'], 1)} | {_f(r['lstar_error_m'], 2)} | "
                     f"{_f(r['lstar_m'] / r['line_m'], 3) if r.get('line_m') else '–'} |")
    return lines


def planner_table(rows: list[dict], kind: str, budget: float) -> list[str]:
    unit = "budget s" if kind == "seconds" else "K"
    lines = [f"| {unit} | planner | solved [95 % CI] | time s | cost | length m | excess over L\\* % | "
             "TPBVPs | cut by the time guard |", "|---|---|---|---|---|---|---|---|---|"]
    for planner in ORDER:
        rs = select(rows, kind, budget, planner)
        if not rs:
            continue
        ok = [r for r in rs if r["solved"]]
        p = proportion(len(ok), len(rs))

        def med_mean(col, scale=1.0, digits=2, runs=ok):
            s = summary(r[col] * scale for r in runs)
            return f"{_f(s.median, digits)} ({_f(s.mean, digits)})"
        cut = sum(r.get("termination") == "DEADLINE" for r in rs) if kind != "seconds" else 0
        lines.append(f"| {budget:g} | {NAMES[planner]} | {len(ok)}/{len(rs)} [{_f(p.low)}, {_f(p.high)}] | "
                     f"{med_mean('time_s', runs=rs)} | {med_mean('cost', digits=1)} | "
                     f"{med_mean('length_m', digits=1)} | {med_mean('excess', 100.0, 1)} | "
                     f"{med_mean('tpbvp_calls', digits=0, runs=rs)} | {cut} |")
    return lines


def ratio_table(rows: list[dict], kind: str, budget: float) -> list[str]:
    mine = select(rows, kind, budget, PROPOSED)
    if not mine:
        return []
    lines = ["| comparison | pairs | length | cost | time | excess over L\\* |", "|---|---|---|---|---|---|"]
    refs = OMPL if kind == "seconds" else ("kino_rrt_star", "rrt_star_smart", "rrt_star")
    for ref in refs:
        # a wall-clock budget is also compared with the reference's longer ones (OMPL's control RRT)
        budgets = (sorted({r["budget"] for r in rows if r["planner"] == ref and r["budget_kind"] == kind})
                   if kind == "seconds" else [budget])
        for ref_budget in budgets:
            theirs = select(rows, kind, ref_budget, ref)
            res = {m: paired(mine, theirs, m) for m in METRICS}
            label = f"proposed / {NAMES[ref]}" + (f" @ {ref_budget:g} s" if kind == "seconds" else "")
            lines.append(f"| {label} | {res['length'][0].n} | " + " | ".join(_ratio(*res[m]) for m in METRICS) + " |")
    return lines


def claims_table(sets: dict[str, list[dict]]) -> list[str]:
    """The claims at the paper's K = 5000 on the pooled sets (the families' ratios are in their
    own sections)."""
    lines = ["| map set | termination, K | claim | paper | ours: ratio of means [95 % CI] (median) | "
             "change | pairs | verdict |", "|---|---|---|---|---|---|---|---|"]
    for name, rows in sets.items():
        if name.split()[1] in CONSTRAINED:
            continue
        for kind, budget in cells(rows):
            if kind == "seconds" or budget != 5000:
                continue
            mine = select(rows, kind, budget, PROPOSED)
            for (ref, metric), paper in PAPER_CLAIMS.items():
                theirs = select(rows, kind, budget, ref)
                if not (mine and theirs):
                    continue
                iv, med = paired(mine, theirs, metric)
                lines.append(f"| {name} | {kind}, {budget:g} | {metric} vs {NAMES[ref]} | {paper:.3f} | "
                             f"{_ratio(iv, med)} | {_pct(iv)} | {iv.n} | {verdict(iv, paper)} |")
    return lines


def report(rows: list[dict], header: list[str]) -> list[str]:
    """The whole Markdown report of the module docstring (header lines first)."""
    sets = map_sets(rows)
    out = list(header) + ["", "Cells: median (mean); cost, length and excess over the solved runs, time "
                          "and TPBVPs over all runs. Ratios proposed / baseline: ratio of means "
                          "[paired-bootstrap 95 % interval] (median of the per-map ratios), over the "
                          "maps both solved. Excess = length / L\\* - 1.", "",
                          "## Maps", ""] + maps_table(rows) + ["", "## The paper's claims (Table 1, K = 5000)",
                                                                 ""] + claims_table(sets) + [""]
    for name, set_rows in sets.items():
        for kind, budget in cells(set_rows):
            out += [f"## {name}: {KIND_TITLES[kind]}, {budget:g}", ""] + planner_table(set_rows, kind, budget)
            ratios = ratio_table(set_rows, kind, budget)
            out += ([""] + ratios if ratios else []) + [""]
    return out
