#!/usr/bin/env python3
"""The RBF network's yaw slopes at a campaign run's fault onset, step by step.

    source scripts/env.sh && python scripts/onset_slopes.py SPEC.yaml RUN_ID [RUN_ID ...] [--window 10] [--every 10]

Runs each named run of the campaign SPEC.yaml (config/campaigns/<name>.yaml) in the core loop, as the
campaign runs it, and prints for the `window` s after the fault (every `every`-th step): the
command sent (N), the strategy's effectiveness lam, the nominal model's yaw authority per N of each
thruster (lam * arm / m33, rad/s^2 per N) and the network's d nn_r / d T_l, d nn_r / d T_r (rad/s^2
per N, through the thrust feature: lam * d nn_r / d feature for `delivered`). Then the run's onset
command metrics, the reversal split by side included. A diagnostic: the runs are not stored.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from usv_core.campaign.execute import scenario_of
from usv_core.campaign.spec import load_spec
from usv_core.control import controller as controller_module
from usv_core.report.evaluation import evaluate_run
from usv_core.report.rundata import core_run_data
from usv_core.scenario_file import run_core

ROOT = Path(__file__).resolve().parents[1]
ONSET_KEYS = ("thrust_reversal_after_fault", "reversal_faulted_after_fault", "reversal_healthy_after_fault",
              "min_cmd_after_fault_n", "max_cmd_after_fault_n")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("spec", help="the campaign spec, config/campaigns/<name>.yaml")
    ap.add_argument("run_ids", nargs="+")
    ap.add_argument("--window", type=float, default=10.0, help="s after the fault (default 10)")
    ap.add_argument("--every", type=int, default=10, help="print every n-th step (default 10)")
    args = ap.parse_args()
    spec = load_spec(args.spec, ROOT)
    runs = {r.run_id: r for r in spec.expand()}
    unknown = [r for r in args.run_ids if r not in runs]
    if unknown:
        print(f"onset_slopes: no run {unknown} in {spec.name} (e.g. {next(iter(runs))})", file=sys.stderr)
        return 2
    rows: list = []
    compute = controller_module.TrackingController.compute

    def observed(self, t, state):  # the controller's step, then its network read at the command sent
        out = compute(self, t, state)
        strat = self.strategy()
        if self.network is not None and self.faults.faults and (not rows or t - rows[0][0] <= args.window):
            lam = strat.effectiveness
            q = np.concatenate([np.asarray(state, float)[3:6], self.network.thrust_features(out.thrust, lam)])
            through = lam if self.config.rbf.thrust_feature == "delivered" else np.ones(2)
            authority = lam * self.vessel.thrusters.arm / self.vessel.nominal_model.m33
            rows.append((t, out.thrust.copy(), lam.copy(), authority, self.network.jacobian(q)[2, 3:5] * through))
        return out

    controller_module.TrackingController.compute = observed
    for run_id in args.run_ids:
        rows.clear()
        scenario = scenario_of(spec, runs[run_id])
        log = run_core(scenario, duration=spec.duration, vessel=scenario.vessel())
        mode = scenario.section("controller").get("mode", "")
        metrics = evaluate_run(core_run_data(log, scenario, mode), scenario.vessel())
        print(f"{run_id}: {metrics['fault']} at {metrics['fault_time_s']} s")
        print("  t (s)     command (N)      lam         nominal authority   network d nn_r/dT")
        for t, thrust, lam, authority, slope in rows[::args.every]:
            print(f"  {t:8.1f}  {thrust[0]:6.1f} {thrust[1]:6.1f}   {lam[0]:.2f} {lam[1]:.2f}   "
                  f"{authority[0]:+.4f} {authority[1]:+.4f}     {slope[0]:+.4f} {slope[1]:+.4f}")
        print("  " + ", ".join(f"{k} {metrics[k]}" for k in ONSET_KEYS))
    return 0


if __name__ == "__main__":
    sys.exit(main())
