#!/usr/bin/env python3
"""The RBF network's learned yaw-thrust slopes against the true model error, over a design's variants.

    python scripts/identification_bias.py config/campaigns/identification_bias.yaml
        [--replicates 3] [--only controller.rbf.dither=2.0,4.0 ...] [--csv out.csv]

The design file (its comments state the design) names a scenario, a mode, the replicates, a master
seed, the read times, and `factors`: parameter -> levels, crossed into variants; the first level of
every factor together is the reference. Replicate r of every variant runs the scenario in the core
loop (TrackingController + PlantSimulator + FaultInjector) with the disturbance phase drawn uniform
over its common period [0, 62.83) s from SeedSequence([master_seed, r]) and
`controller.rbf.dither_seed` = r, until the fault's onset. At each read time it takes the
network's slopes d nn_r / d T_l, d nn_r / d T_r at q* (the mean features [u, v, r, T_l, T_r] of the
preceding `window` s, the thrust as the network sees it) and the true model error's there
(usv_core.control.identification). Per replicate: learned / true averaged over the times, and the
RMS cross-track error from `settle_time` to the onset. Printed per variant: the mean ratios with
bootstrap 95 % intervals, the replicates with both ratios within the tolerance, the paired RMS
ratio to the reference, and whether the design's acceptance rule holds. --only runs a subset.
"""
from __future__ import annotations

import argparse
import csv
import itertools
import sys
from pathlib import Path

import numpy as np
import yaml

from usv_core.campaign.stats import mean_interval, paired_ratio
from usv_core.control.closed_loop import run_closed_loop
from usv_core.control.controller import ControllerConfig, TrackingController
from usv_core.control.identification import learned_slopes, true_slopes
from usv_core.errors import UsvError
from usv_core.fault_schedule import FaultInjectorConfig
from usv_core.metrics import tracking_metrics
from usv_core.plant import PlantConfig
from usv_core.scenario_file import ScenarioFile
from usv_core.vessel import load_vessel_config

ROOT = Path(__file__).resolve().parents[1]
PHASE_PERIOD = 62.83   # s, the common period of the paper's disturbance terms (20 pi)


def run_replicate(spec: ScenarioFile, design: dict, r: int, vessel) -> dict:
    """One replicate of one variant (`spec` already carries the variant's values)."""
    phase = float(np.random.default_rng(np.random.SeedSequence([design["master_seed"], r]))
                  .uniform(0.0, PHASE_PERIOD))
    spec = spec.with_values({"plant_simulator.disturbance_phase": phase, "controller.rbf.dither_seed": r})
    config = spec.config(ControllerConfig, "controller", mode=design["mode"])
    if not config.uses_network:
        raise SystemExit(f"mode {design['mode']} has no network")
    controller = TrackingController(vessel, config)
    path = config.reference.fixed_path()
    controller.set_path(path)
    plant_config = spec.config(PlantConfig, "plant_simulator")
    injector = spec.config(FaultInjectorConfig, "fault_injector").injector(vessel.thrusters)
    times, window = sorted(float(t) for t in design["times"]), float(design["window"])
    features, ratios = [], []

    def sample(t, x):
        _, x_now, command, lam = controller._last   # the step just taken at t
        features.append((t, *x_now[3:], *(lam * command)))
        while len(ratios) < len(times) and t >= times[len(ratios)] - 1e-9:
            f = np.array([row for row in features if row[0] > times[len(ratios)] - window])[:, 1:]
            q = f.mean(axis=0)
            ratios.append(learned_slopes(controller.network, q) / true_slopes(vessel, q))
        return bool(controller.faults.faults)

    log = run_closed_loop(controller, plant_config.simulator(vessel), spec.duration,
                          plant_config.control_period, injector, stop=sample)
    if log.fault_time is None or len(ratios) < len(times):
        raise SystemExit(f"replicate {r}: the read times {times} must all fall before the fault "
                         f"(onset {log.fault_time})")
    m = tracking_metrics(log.t, log.state[:, :2], log.state[:, 2], path, log.fault_time,
                         before_start=float(design["settle_time"]))
    ratio = np.mean(ratios, axis=0)
    return {"replicate": r, "phase_s": phase, "fault_time_s": log.fault_time,
            "ratio_l": float(ratio[0]), "ratio_r": float(ratio[1]),
            "ratio_l_by_time": [float(v[0]) for v in ratios], "ratio_r_by_time": [float(v[1]) for v in ratios],
            "rms_ct_before_settled_m": m.rms_ct_before}


def variants(factors: dict) -> list[dict]:
    names = list(factors)
    return [dict(zip(names, levels)) for levels in itertools.product(*(factors[n] for n in names))]


def verdict(rows: list[dict], reference: list[dict], design: dict) -> dict:
    tol = float(design["tolerance"])
    l = mean_interval([row["ratio_l"] for row in rows], seed=1)
    r = mean_interval([row["ratio_r"] for row in rows], seed=2)
    within = sum(abs(row["ratio_l"] - 1) <= tol and abs(row["ratio_r"] - 1) <= tol for row in rows)
    rms, _ = paired_ratio([row["rms_ct_before_settled_m"] for row in rows],
                          [row["rms_ct_before_settled_m"] for row in reference], seed=3)
    slopes_ok = all(1 - tol <= iv.low and iv.high <= 1 + tol for iv in (l, r)) \
        and within >= int(design["min_replicates_within"])
    same = rows is reference
    rms_ok = same or (np.isfinite(rms.high) and rms.high <= 1 + float(design["rms_tolerance"]))
    return {"l": l, "r": r, "within": within, "n": len(rows), "rms": rms,
            "rms_mean_m": float(np.mean([row["rms_ct_before_settled_m"] for row in rows])),
            "slopes_ok": slopes_ok, "rms_ok": rms_ok}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("design", type=Path)
    ap.add_argument("--replicates", type=int, default=None, help="fewer replicates than the design's (a trial)")
    ap.add_argument("--only", nargs="*", default=[],
                    help="<section>.<parameter>=<value>[,<value>...]: run only these variants (and the reference)")
    ap.add_argument("--csv", type=Path, default=None, help="one row per variant and replicate")
    args = ap.parse_args(argv)
    design = yaml.safe_load(args.design.read_text())["identification"]
    n = args.replicates or int(design["replicates"])
    vessel = load_vessel_config()
    only = dict(item.split("=", 1) for item in args.only)
    grid = variants(design["factors"])
    reference = grid[0]
    todo = [v for v in grid if v == reference or all(any(float(v[k]) == float(x) for x in val.split(","))
                                                    for k, val in only.items())]
    base = ScenarioFile.load(ROOT / "config" / f"{design['scenario']}.yaml")
    results, out_rows = {}, []
    try:
        for v in todo:
            spec = base.with_values(v)
            rows = [run_replicate(spec, design, r, vessel) for r in range(n)]
            label = " ".join(f"{k.split('.')[-1]}={val:g}" for k, val in v.items())
            results[label] = rows
            res = verdict(rows, results[next(iter(results))], design)
            print(f"{label:28s} T_l {res['l'].estimate:5.2f} [{res['l'].low:5.2f}, {res['l'].high:5.2f}]  "
                  f"T_r {res['r'].estimate:5.2f} [{res['r'].low:5.2f}, {res['r'].high:5.2f}]  "
                  f"within {res['within']:2d}/{res['n']}  RMS {res['rms_mean_m']:.4f} m, x{res['rms'].estimate:.3f} "
                  f"[{res['rms'].low:.3f}, {res['rms'].high:.3f}]  "
                  f"slopes {'pass' if res['slopes_ok'] else 'fail'}, RMS {'pass' if res['rms_ok'] else 'fail'}",
                  flush=True)
            out_rows += [{**{k.split('.')[-1]: val for k, val in v.items()}, **row} for row in rows]
    except UsvError as exc:
        print(f"identification_bias.py: {exc}", file=sys.stderr)
        return 2
    if args.csv is not None:
        with args.csv.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(out_rows[0]))
            w.writeheader()
            w.writerows(out_rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
