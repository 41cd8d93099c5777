#!/usr/bin/env python3
"""Statistics and figures of a campaign's results store.

    python scripts/campaign_report.py runs/campaigns/<name> [--reference traditional] [--out DIR]

Writes DIR/report.md (default: the campaign directory) and DIR/<metric>.png: per cell and level of
the paired factor, n, mean / median / p95 of every metric of the spec; the paired ratio of each
level to the reference level (mean ratio with its paired-bootstrap 95 % interval, and the median
of the per-replicate ratios), per cell and pooled over every cell (and, with `--pool-by FACTOR`,
over the cells of each level of that factor); P(collision), P(leaving the corridor), P(goal
reached) and P(thrust reversal) (also by side: on a faulted / a healthy thruster) with Wilson 95 % intervals where the runs checked them, per cell
and pooled, and their paired discordant counts against the reference with the exact McNemar p; box plots per metric, and per
metric the paired ratios with their intervals (DIR/ratios_<metric>.png).
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import yaml

from usv_core.campaign.spec import CampaignError, spec_from_dict
from usv_core.campaign.stats import by_cell, discordant, metric_of, paired_ratio, proportion, summary
from usv_core.campaign.store import ResultStore

ROOT = Path(__file__).resolve().parents[1]


def fmt(v, digits=3) -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{digits}g}"


def interval(iv) -> str:
    if not math.isfinite(iv.estimate):
        return "–"
    if not (math.isfinite(iv.low) and math.isfinite(iv.high)):
        return f"{iv.estimate:.3g}"
    return f"{iv.estimate:.3g} [{iv.low:.3g}, {iv.high:.3g}]"


def cell_label(spec, cell_values: dict) -> str:
    return ", ".join(f"{k} {cell_values[k]}" for k in cell_values) or "all"


def report(directory: Path, reference: str | None, out: Path, first: int | None = None,
           pool_by: str | None = None) -> str:
    store = ResultStore(directory / "results.sqlite")
    rows = store.rows()
    if first is not None:
        if first < 1:
            raise CampaignError(f"--first must be >= 1, got {first}")
        rows = [r for r in rows if r["replicate"] < first]
    campaign = store._db.execute("SELECT name, spec FROM campaign").fetchone()  # noqa: SLF001
    store.close()
    if campaign is None:
        raise CampaignError(f"{directory}: no campaign recorded in results.sqlite")
    import json
    text = json.loads(campaign[1])["text"]
    spec = spec_from_dict(yaml.safe_load(text)["campaign"], campaign[0], ROOT)
    levels = list(spec.factor(spec.paired).levels) if spec.factor(spec.paired) else [None]
    if pool_by is not None:
        f = spec.factor(pool_by)
        if f is None or not f.crossed or pool_by == spec.paired:
            crossed = [g.name for g in spec.factors if g.crossed and g.name != spec.paired]
            raise CampaignError(f"--pool-by {pool_by}: not a crossed factor of the cells "
                                f"(they are {crossed})")
    reference = reference or levels[0]
    cells = spec.cells()
    grouped = by_cell(rows, spec.paired)
    failed = [r for r in rows if r["status"] != "ok"]
    lines = [f"# Campaign {spec.name}", "", spec.description, "",
             f"{len(rows)} runs stored ({len(rows) - len(failed)} ok, {len(failed)} failed) of "
             f"{len(spec.expand())}; {len(cells)} cells x {spec.replicates} replicates, paired over "
             f"{spec.paired} {levels}; master seed {spec.master_seed}; {spec.execution} execution; base "
             f"{spec.base.name}, " + (f"{spec.duration:g} s of sim time per run." if spec.duration else "the scenario's duration."), ""]
    commits = sorted({r["git_commit"] for r in rows})
    lines += [f"Commits: {', '.join(commits)}. Reference level of the ratios: {reference}.", ""]
    if first is not None:
        lines += [f"Only replicates 0-{first - 1} of every cell (--first {first}).", ""]
    # distributions
    lines += ["## Metrics per cell and level (mean / median / p95, n)", ""]
    header = "| cell | " + spec.paired + " | " + " | ".join(spec.metrics) + " |"
    lines += [header, "|" + "---|" * (2 + len(spec.metrics))]
    for c, cell in enumerate(cells):
        for level in levels:
            reps = grouped.get((c,), {}).get(level, {})
            cols = []
            for m in spec.metrics:
                s = summary(metric_of(v, m) for v in reps.values())
                cols.append(f"{fmt(s.mean)} / {fmt(s.median)} / {fmt(s.p95)} ({s.n})")
            lines.append(f"| {cell_label(spec, cell)} | {level} | " + " | ".join(cols) + " |")
    # paired ratios
    others = [lv for lv in levels if lv != reference]
    if others:
        lines += ["", f"## Paired ratios to {reference}: mean ratio [95 % bootstrap interval] (n); "
                  "median of per-replicate ratios", ""]
        lines += ["| cell | metric | " + " | ".join(str(o) for o in others) + " |",
                  "|" + "---|" * (2 + len(others))]
        groups = [("all cells", None)] + ([(f"{pool_by} {lv}", lv) for lv in spec.factor(pool_by).levels]
                                          if pool_by else [])
        pooled = {(g, m, o): ([], []) for g, _ in groups for m in spec.metrics for o in others}
        ratios = {(m, o): [] for m in spec.metrics for o in others}   # (cell label, interval)
        for c, cell in enumerate(cells):
            ref = grouped.get((c,), {}).get(reference, {})
            for m in spec.metrics:
                cols = []
                for o in others:
                    lv = grouped.get((c,), {}).get(o, {})
                    common = sorted(set(ref) & set(lv))
                    a = [metric_of(lv[r], m) for r in common]
                    b = [metric_of(ref[r], m) for r in common]
                    for g, level in groups:
                        if level is None or cell[pool_by] == level:
                            pooled[(g, m, o)][0].extend(a)
                            pooled[(g, m, o)][1].extend(b)
                    iv, med = paired_ratio(a, b, seed=spec.master_seed + c)
                    ratios[(m, o)].append((cell_label(spec, cell), iv))
                    cols.append(f"{interval(iv)} ({iv.n}); {fmt(med)}")
                lines.append(f"| {cell_label(spec, cell)} | {m} | " + " | ".join(cols) + " |")
        for g, _ in groups:
            for m in spec.metrics:
                cols = []
                for o in others:
                    iv, med = paired_ratio(*pooled[(g, m, o)], seed=spec.master_seed)
                    ratios[(m, o)].append((g, iv))
                    cols.append(f"**{interval(iv)}** ({iv.n}); {fmt(med)}")
                lines.append(f"| **{g}** | {m} | " + " | ".join(cols) + " |")
    # proportions
    props = [("collisions", lambda v: (v.get("collisions") or 0) > 0, "P(collision)"),
             *((key, lambda v, key=key: bool(v.get(key)), title) for key, title in (
                 ("left_corridor", "P(leaving the corridor)"),
                 ("goal_reached", "P(goal reached)"),
                 ("thrust_reversal_after_fault", "P(thrust reversal after the fault)"),
                 ("reversal_faulted_after_fault", "P(reversal on a faulted thruster)"),
                 ("reversal_healthy_after_fault", "P(reversal on a healthy thruster)")))]
    present = [(k, f, t) for k, f, t in props if any(r["metrics"].get(k) is not None for r in rows)]
    if present:
        lines += ["", "## Proportions [Wilson 95 % interval] (n)", "",
                  "| cell | " + spec.paired + " | " + " | ".join(t for _, _, t in present) + " |",
                  "|" + "---|" * (2 + len(present))]
        for c, cell in enumerate(cells):
            for level in levels:
                runs = grouped.get((c,), {}).get(level, {}).values()
                lines.append(f"| {cell_label(spec, cell)} | {level} | " + proportion_cols(runs, present) + " |")
        for level in levels:
            runs = [v for c in range(len(cells)) for v in grouped.get((c,), {}).get(level, {}).values()]
            lines.append(f"| **all cells** | {level} | " + proportion_cols(runs, present) + " |")
        if others:
            lines += discordant_lines(cells, grouped, reference, others, present)
    if failed:
        lines += ["", "## Failed runs", ""] + [f"- {r['run_id']}: {r['error'][:300]}" for r in failed[:50]]
    lines += ["", "## Figures", ""]
    for m in spec.metrics:
        for png in (boxplot(out, spec, cells, levels, grouped, m),
                    ratio_plot(out, spec, m, reference, {o: ratios[(m, o)] for o in others}) if others else None):
            if png is not None:
                lines.append(f"![{png.stem}]({png.name})")
    return "\n".join(lines) + "\n"


def proportion_cols(runs, present) -> str:
    """One table row's cells: each outcome's proportion over the runs that judged it, with its
    Wilson interval and n."""
    cols = []
    for key, test, _ in present:
        judged = [v for v in runs if v.get(key) is not None]
        cols.append(interval(proportion(sum(1 for v in judged if test(v)), len(judged))) + f" ({len(judged)})")
    return " | ".join(cols)


def discordant_lines(cells, grouped, reference, others, present) -> list[str]:
    """Each proportion's paired discordant counts of every level against the reference, pooled
    over the cells (the replicates where both ran and both have the outcome)."""
    lines = ["", f"## Paired discordant counts against {reference}, all cells (exact McNemar p)", "",
             "| outcome | level | level only | " + f"{reference} only | both | neither | p |", "|" + "---|" * 7]
    for key, test, title in present:
        for o in others:
            pairs = []
            for c in range(len(cells)):
                mine, ref = grouped.get((c,), {}).get(o, {}), grouped.get((c,), {}).get(reference, {})
                pairs += [(test(mine[r]), test(ref[r])) for r in sorted(set(mine) & set(ref))
                          if mine[r].get(key) is not None and ref[r].get(key) is not None]
            d = discordant(pairs)
            lines.append(f"| {title} | {o} | {d.only_a} | {d.only_b} | {d.both} | {d.neither} | {d.p_value:.3g} |")
    return lines


def ratio_plot(out: Path, spec, metric: str, reference: str, ratios: dict) -> Path | None:
    """The paired ratios of `metric` to the reference level, per cell and pooled: each level's
    ratio of means with its 95 % interval, on a log axis where every ratio is positive (1 = as the
    reference)."""
    from matplotlib.figure import Figure
    labels = [label for label, _ in next(iter(ratios.values()))]
    if not any(math.isfinite(iv.estimate) for series in ratios.values() for _, iv in series):
        return None
    fig = Figure(figsize=(7.5, 0.9 + 0.32 * len(labels)))
    ax = fig.subplots()
    offsets = [0.25 * ((len(ratios) - 1) / 2 - k) for k in range(len(ratios))]  # the first level on top
    for (level, series), dy in zip(ratios.items(), offsets):
        y = [len(labels) - 1 - i + dy for i in range(len(series))]
        est = [iv.estimate for _, iv in series]
        # (a BCa interval of a discrete metric may not contain its estimate: no bar on that side)
        low = [max(0.0, iv.estimate - iv.low) if math.isfinite(iv.low) else 0.0 for _, iv in series]
        high = [max(0.0, iv.high - iv.estimate) if math.isfinite(iv.high) else 0.0 for _, iv in series]
        ax.errorbar(est, y, xerr=[low, high], fmt="o", markersize=3.5, capsize=2, label=str(level))
    ax.axvline(1.0, color="0.5", linewidth=0.8)
    if all(iv.estimate > 0 for series in ratios.values() for _, iv in series if math.isfinite(iv.estimate)):
        ax.set_xscale("log")  # else (a ratio <= 0, e.g. of a negative clearance) linear
    ax.set_yticks(range(len(labels)), labels[::-1], fontsize=7)
    ax.set_xlabel(f"{metric}: ratio of means to {reference}\n(95 % paired-bootstrap interval)")
    ax.set_title(f"{spec.name}: {metric}, paired ratios to {reference}", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    path = out / f"ratios_{metric}.png"
    fig.savefig(path, dpi=110)
    return path


def boxplot(out: Path, spec, cells, levels, grouped, metric: str) -> Path | None:
    from matplotlib.figure import Figure
    data, labels = [], []
    for c, cell in enumerate(cells):
        for level in levels:
            values = [metric_of(v, metric) for v in grouped.get((c,), {}).get(level, {}).values()]
            values = [v for v in values if v is not None and math.isfinite(v)]
            data.append(values)
            labels.append(f"{cell_label(spec, cell)}\n{level}")
    if not any(data):
        return None
    fig = Figure(figsize=(max(6.0, 0.55 * len(data)), 4.5))
    ax = fig.subplots()
    ax.boxplot([d if d else [math.nan] for d in data], showfliers=True)
    ax.set_xticks(range(1, len(labels) + 1), labels, rotation=70, fontsize=6)
    ax.set_ylabel(metric)
    ax.set_title(f"{spec.name}: {metric} per cell and {spec.paired}")
    fig.tight_layout()
    path = out / f"{metric}.png"
    fig.savefig(path, dpi=110)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign", type=Path, help="the campaign directory (results.sqlite in it)")
    ap.add_argument("--reference", default=None, help="reference level of the paired factor (default: its first)")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--first", type=int, default=None, metavar="K",
                    help="only the first K replicates of every cell (an interim report with balanced cells)")
    ap.add_argument("--pool-by", default=None, metavar="FACTOR",
                    help="also pool the ratios over the cells of each level of this crossed factor")
    args = ap.parse_args(argv)
    out = args.out or args.campaign
    out.mkdir(parents=True, exist_ok=True)
    try:
        md = report(args.campaign, args.reference, out, args.first, args.pool_by)
    except CampaignError as exc:
        print(f"campaign_report: {exc}", file=sys.stderr)
        return 2
    (out / "report.md").write_text(md)
    print(f"campaign_report: {out / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
