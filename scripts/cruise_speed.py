#!/usr/bin/env python3
"""The cruise speed a controller settles at, and the surge slopes its prediction model holds there.

    source scripts/env.sh && python scripts/cruise_speed.py SCENARIO MODE [--duration 600]
        [--windows 100,400,600] [--set section.param=value ...]

Runs the scenario file in the core loop and prints, per time window: the mean surge speed u (m/s)
and thrust per thruster (N), and the surge slopes of the prediction model at the commands sent,
sampled every 1 s: d u'/d u (1/s) and d u'/d T per thruster (m/s^2 per N) of the nominal model
plus, for the RBF modes, the network's d nn_u/d u and d nn_u/d T_l, d nn_u/d T_r; and the thrust
per thruster that one more m/s of steady speed costs in that model,
-(d u'/d u) / (d u'/d T_l + d u'/d T_r) (N s/m), beside the nominal and the real plant's. The
file's fault schedule is kept: a window that reaches past the fault is flagged. A diagnostic;
`--set` changes a controller, plant or fault-injector parameter, or the vessel (e.g.
`controller.mpc.weights.thrust=0`).
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
import yaml

from usv_core.control import controller as controller_module
from usv_core.errors import UsvError
from usv_core.fault_schedule import FaultInjectorConfig
from usv_core.params import param_fields
from usv_core.plant import PlantConfig
from usv_core.scenario_file import ScenarioFile, run_core
from usv_core.vessel import HydroParams

SAMPLE_PERIOD_S = 1.0
#: the sections --set may change (the vessel's names are checked when it is built)
SETTABLE = {"controller": controller_module.ControllerConfig, "plant_simulator": PlantConfig,
            "fault_injector": FaultInjectorConfig, "vessel": None}


def surge_slopes(p: HydroParams, u: float) -> tuple[float, float]:
    """(d u'/d u in 1/s, d u'/d T in m/s^2 per N of one thruster) of the 3-DOF model on a straight course."""
    return (p.Xu + 2.0 * p.Xuu * abs(u)) / p.m11, 1.0 / p.m11


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario", help="a scenario file, e.g. config/s5.yaml")
    ap.add_argument("mode", choices=controller_module.MODES)
    ap.add_argument("--duration", type=float, default=600.0, help="s of sim time (default 600)")
    ap.add_argument("--windows", default="100,400,600", help="window edges in s (default 100,400,600)")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.PARAM=VALUE")
    args = ap.parse_args()
    try:
        spec = ScenarioFile.load(args.scenario)
        values = {}
        for item in args.set:
            name, sep, value = item.partition("=")
            section, _, param_name = name.partition(".")
            if not sep:
                raise UsvError(f"--set {item!r} is not SECTION.PARAM=VALUE")
            if section not in SETTABLE or (SETTABLE[section] is not None and param_name not in
                                           {p.name for p in param_fields(SETTABLE[section])}):
                raise UsvError(f"--set {name!r}: not a parameter of {sorted(SETTABLE)}")
            values[name] = yaml.safe_load(value)
        spec = spec.with_values(values)
        vessel = spec.vessel()
        edges = [float(x) for x in args.windows.split(",")]
        if len(edges) < 2 or edges != sorted(edges):
            raise UsvError(f"--windows {args.windows!r}: at least two edges in increasing order")
    except (UsvError, ValueError) as exc:
        print(f"cruise_speed: {exc}", file=sys.stderr)
        return 2
    samples = []  # (t, d nn_u / d q) at the command sent
    compute = controller_module.TrackingController.compute

    def observed(self, t, state):
        out = compute(self, t, state)
        if self.network is not None and abs(t / SAMPLE_PERIOD_S - round(t / SAMPLE_PERIOD_S)) < 1e-6:
            q = np.concatenate([np.asarray(state, float)[3:6],
                                self.network.thrust_features(out.thrust, self.strategy().effectiveness)])
            samples.append((t, self.network.jacobian(q)[0]))
        return out

    controller_module.TrackingController.compute = observed
    try:
        log = run_core(spec, args.mode, args.duration)
    except UsvError as exc:
        print(f"cruise_speed: {exc}", file=sys.stderr)
        return 2
    t, u, thrust = np.asarray(log.t), np.asarray(log.state)[:, 3], np.asarray(log.command)
    st = np.array([s[0] for s in samples])
    jacobians = np.array([s[1] for s in samples])
    print(f"{spec.name} {args.mode}" + (f" ({', '.join(args.set)})" if args.set else "") +
          f": fault at {log.fault_time} s")
    for lo, hi in zip(edges, edges[1:]):
        m = (t >= lo) & (t < hi)
        if not m.any():
            continue
        u_mean = float(u[m].mean())
        after = log.fault_time is not None and hi > log.fault_time
        print(f"  {lo:g}-{hi:g} s: u {u_mean:.4f} m/s, T {thrust[m, 0].mean():.2f} {thrust[m, 1].mean():.2f} N"
              + (" (the fault acts in this window)" if after else ""))
        du_nom, dt_nom = surge_slopes(vessel.nominal_model, u_mean)
        du_real, dt_real = surge_slopes(vessel.real_plant, u_mean)
        print(f"    real plant: d u'/d u {du_real:+.4f}, d u'/d T {dt_real:+.5f}; "
              f"{-du_real / (2 * dt_real):.1f} N s/m")
        print(f"    nominal:    d u'/d u {du_nom:+.4f}, d u'/d T {dt_nom:+.5f}; {-du_nom / (2 * dt_nom):.1f} N s/m")
        k = (st >= lo) & (st < hi)
        if k.any():
            jac = jacobians[k].mean(axis=0)
            du, dtl, dtr = du_nom + jac[0], dt_nom + jac[3], dt_nom + jac[4]
            print(f"    network:    d nn_u/d u {jac[0]:+.4f}, d nn_u/d T {jac[3]:+.5f} {jac[4]:+.5f}; "
                  f"the model: {-du / (dtl + dtr):.1f} N s/m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
