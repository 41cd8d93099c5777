#!/usr/bin/env python3
"""The fault estimator's acceptance figures from its campaigns' stores (docs/fault_estimation.md).

    python scripts/estimator_acceptance.py --faults runs/campaigns/estimator_faults \\
        [--tracking runs/campaigns/estimator_tracking] [--healthy runs/campaigns/estimator_healthy] [--out DIR]

Per fault cell (the estimated runs of --faults): detection, its delay (p95 over the runs where the
fault was observable; an undetected fault counts as an infinite delay), isolation (Wilson 95 %
interval over the detected faults), the kind and the lambda / T_max errors 10 s on (p95; a wrong
kind counts as an infinite error), false alarms before the onset with their exposure; from
--tracking, the ratio estimated / announced of the RMS cross-track error after the onset (paired
per replicate, mean ratio with its paired-bootstrap 95 % interval), per cell and pooled; the
healthy campaign's exposure and false alarms (with the Poisson 95 % upper bound of their rate).
Writes DIR/acceptance.md (default: the faults campaign's directory) and prints it.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from usv_core.campaign.stats import paired_ratio, proportion
from usv_core.campaign.store import ResultStore

CRITERIA = {"delay_s": 3.0, "isolation": 0.99, "lambda_error": 0.05, "tmax_error_n": 5.0, "ratio": 1.2}


def rows_of(directory: Path) -> list[dict]:
    with ResultStore(directory / "results.sqlite") as store:
        return [r for r in store.rows() if r["status"] == "ok"]


def p95(values) -> float:
    """95th percentile with failures (None) as +inf; nan when empty."""
    v = np.array([math.inf if x is None else float(x) for x in values], float)
    if v.size == 0:
        return math.nan
    return float(np.percentile(v, 95, method="higher"))


def fmt(v, spec=".3g") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, float) and math.isinf(v):
        return "∞"
    return format(v, spec)


def interval(iv) -> str:
    return f"{fmt(iv.estimate, '.3f')} [{fmt(iv.low, '.3f')}, {fmt(iv.high, '.3f')}]"


def by_cell(rows: list[dict]) -> dict[tuple, dict[str, dict[int, dict]]]:
    """(fault, side) -> fault_source -> replicate -> metrics."""
    cells: dict[tuple, dict[str, dict[int, dict]]] = {}
    for r in rows:
        v = r["spec"]["values"]
        cells.setdefault((v["fault"], v["side"]), {}).setdefault(v["fault_source"], {})[r["replicate"]] = r["metrics"]
    return cells


def fault_table(rows: list[dict], tracking_rows: list[dict]) -> tuple[list[str], dict]:
    cells, paired = by_cell(rows), by_cell(tracking_rows)
    lines = ["| fault | side | n | detected | delay p50 / p95 / max (s) | isolation right (detected) | "
             "kind right at 10 s | error 10 s on: p50 / p95 / max | false alarms (exposure h) | "
             "RMS e_ct after, estimated / announced (n) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    pooled = {"a": [], "b": [], "iso": [0, 0], "fa": 0, "exposure": 0.0}
    verdict = {"delay_met": True, "isolation_met": True, "error_met": True}
    for (fault, side), by_source in sorted(cells.items()):
        est = list(by_source.get("estimated", {}).values())
        kind = fault.split()[0]
        value = float(fault.split()[1])
        observable = [m for m in est if m.get("est_reference_s") is not None]
        delays = [m.get("est_detection_delay_s") for m in observable]
        finite = [d for d in delays if d is not None]
        detected = [m for m in est if m.get("est_detection_s") is not None]
        iso = sum(1 for m in detected if m.get("est_isolation_correct"))
        pooled["iso"][0] += iso
        pooled["iso"][1] += len(detected)
        right_kind = sum(1 for m in est if m.get("est_kind_10s") == kind)
        key = "est_lambda_error_10s" if kind == "proportional" else "est_tmax_error_10s"
        judged = [m for m in est if m.get("est_kind_10s") is not None]
        errors = [m.get(key) for m in judged]
        fa = sum(int(m.get("est_false_alarms") or 0) for m in est)
        exposure = sum(float(m.get("est_healthy_time_s") or 0.0) for m in est) / 3600.0
        pooled["fa"] += fa
        pooled["exposure"] += exposure
        ann, tracked = (paired.get((fault, side), {}).get(k, {}) for k in ("announced", "estimated"))
        common = sorted(set(ann) & set(tracked))
        a = [tracked[i].get("rms_ct_after_m") for i in common]
        b = [ann[i].get("rms_ct_after_m") for i in common]
        pooled["a"] += a
        pooled["b"] += b
        ratio, _ = paired_ratio(a, b, seed=len(lines))
        if (kind == "limiting" or value <= 0.5) and not p95(delays) <= CRITERIA["delay_s"]:
            verdict["delay_met"] = False
        limit = CRITERIA["lambda_error"] if kind == "proportional" else CRITERIA["tmax_error_n"]
        if not p95(errors) <= limit:
            verdict["error_met"] = False
        lines.append(
            f"| {fault} | {side} | {len(est)} | {len(detected)} | "
            f"{fmt(float(np.median(finite)) if finite else None)} / {fmt(p95(delays))} / "
            f"{fmt(max(finite) if finite else None)} ({len(observable)} observable) | "
            f"{interval(proportion(iso, len(detected)))} ({iso}/{len(detected)}) | {right_kind}/{len(est)} | "
            f"{fmt(float(np.median([e for e in errors if e is not None])) if any(e is not None for e in errors) else None)}"
            f" / {fmt(p95(errors))} / {fmt(max((math.inf if e is None else e for e in errors), default=None))}"
            f" {'N' if kind == 'limiting' else ''} ({len(judged)}) | {fa} ({exposure:.2f}) | "
            f"{interval(ratio)} ({ratio.n}) |")
    iso = proportion(*pooled["iso"])
    verdict["isolation_met"] = iso.estimate >= CRITERIA["isolation"]
    ratio, median = paired_ratio(pooled["a"], pooled["b"], seed=1)
    summary = {"isolation": iso, "ratio": ratio, "ratio_median": median, "false_alarms": pooled["fa"],
               "exposure_h": pooled["exposure"], **verdict}
    return lines, summary


def healthy_summary(rows: list[dict]) -> dict:
    est = [r["metrics"] for r in rows if r["spec"]["values"].get("fault_source") == "estimated"]
    exposure = sum(float(m.get("est_healthy_time_s") or 0.0) for m in est) / 3600.0
    alarms = sum(int(m.get("est_false_alarms") or 0) for m in est)
    return {"runs": len(est), "exposure_h": exposure, "false_alarms": alarms,
            "first": [m.get("est_first_false_alarm_s") for m in est if m.get("est_false_alarms")]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--faults", type=Path, required=True, help="the estimator_faults campaign directory")
    ap.add_argument("--tracking", type=Path, default=None, help="the estimator_tracking campaign directory")
    ap.add_argument("--healthy", type=Path, default=None, help="the estimator_healthy campaign directory")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    lines, s = fault_table(rows_of(args.faults), rows_of(args.tracking) if args.tracking else [])
    md = [f"# Fault estimator acceptance ({args.faults.name})", "", *lines, "",
          f"- isolation, pooled over the detected faults: {interval(s['isolation'])} ({s['isolation'].n} detected;"
          f" criterion >= {CRITERIA['isolation']}: {'met' if s['isolation_met'] else 'not met'})",
          f"- detection delay p95 <= {CRITERIA['delay_s']} s (lambda <= 0.5, caps from binding): "
          f"{'met' if s['delay_met'] else 'not met'} in every cell concerned",
          f"- estimate error p95 (lambda <= {CRITERIA['lambda_error']}, T_max <= {CRITERIA['tmax_error_n']} N) "
          f"10 s on: {'met' if s['error_met'] else 'not met'} in every cell",
          f"- tracking, pooled over every cell: RMS e_ct after the onset, estimated / announced "
          f"{interval(s['ratio'])} (n = {s['ratio'].n} pairs; median of the per-pair ratios {fmt(s['ratio_median'])}; "
          f"criterion <= {CRITERIA['ratio']})",
          f"- false alarms before the onsets: {s['false_alarms']} in {s['exposure_h']:.1f} h"]
    if args.healthy is not None:
        h = healthy_summary(rows_of(args.healthy))
        bound = 3.0 / h["exposure_h"] if h["exposure_h"] > 0 and h["false_alarms"] == 0 else math.nan
        md += [f"- healthy campaign ({args.healthy.name}): {h['false_alarms']} false alarm(s) in "
               f"{h['exposure_h']:.1f} h of healthy running with decisions on ({h['runs']} runs)"
               + (f"; 95 % upper bound of the rate {bound:.3f} per hour" if math.isfinite(bound) else
                  f"; first at {h['first'][:10]}")]
    text = "\n".join(md) + "\n"
    out = args.out or args.faults
    out.mkdir(parents=True, exist_ok=True)
    (out / "acceptance.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
