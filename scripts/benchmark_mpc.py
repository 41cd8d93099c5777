#!/usr/bin/env python3
"""MPC solve time per control step along a closed-loop S3 run, and the solver comparison.

Two core-level closed loops of SPEC §7's S3 (PlantSimulator with the real-plant parameters and
the disturbance; start [0, 5] m at 0.5 m/s; lambda = 0.5 on the right thruster at x = 75 m;
line y = 0 at 0.8 m/s), N = 20, dt = 0.1 s:

1. `traditional` (nominal model) controls the plant;
2. `rbf` (nominal model + the default RBF network, trained online) controls the plant.

In each run every step's measured state is also handed to "shadow" solvers, which solve the
same problem (same model incl. the network's current weights, horizon, cost, bounds, previous
command) from their own warm start without their output being applied:

* CasADi alternatives to the applied acados_rti: the same GN-RTI in CasADi with qrqp (gn_rti) and
  compiled to C (gn_rti_compiled), Gauss-Newton RTI with OSQP / qpOASES / DAQP, the GN SQP to
  convergence,
  sqpmethod + qrqp (exact Hessian) one iteration (RTI) and to convergence, IPOPT;
* do-mpc (IPOPT, the same discrete RK4 model; the network's weights as time-varying
  parameters in run 2).

Printed: p50 / p99 / max of the solver time per step (ms), failures, and the deviation of each
shadow's first command from the applied one (N). The timer is the wall-clock time of the
solve call only (for do-mpc: make_step). Numbers measured on a loaded machine are noisy:
re-run on a quiet one.

    python scripts/benchmark_mpc.py [--duration 250] [--json out.json] [--no-shadows]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings

import numpy as np

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # (no ROS used here)

from usv_core.control.controller import ControllerConfig, TrackingController  # noqa: E402
from usv_core.control.model import NominalModel  # noqa: E402
from usv_core.control.mpc import MPCConfig, TrackingMPC, state_residuals  # noqa: E402
from usv_core.faults import FaultKind, FaultState, Thruster, ThrusterFault  # noqa: E402
from usv_core.plant import PlantSimulator  # noqa: E402
from usv_core.control.reference import StraightLine  # noqa: E402
from usv_core.vessel import load_vessel_config  # noqa: E402

CASADI_SHADOWS = {
    "gn_rti+qrqp": dict(solver="gn_rti"),
    "gn_rti_compiled+qrqp": dict(solver="gn_rti_compiled"),
    "gn_rti+osqp": dict(solver="gn_rti", qpsol="osqp"),
    "gn_rti+qpoases": dict(solver="gn_rti", qpsol="qpoases"),
    "gn_rti+daqp": dict(solver="gn_rti", qpsol="daqp"),
    "gn_sqp+qrqp (converged)": dict(solver="gn_sqp", qpsol="qrqp", max_iter=20, tol=1e-6),
    "sqpmethod+qrqp RTI (exact Hessian)": dict(solver="sqp_rti"),
    "sqpmethod+qrqp (converged)": dict(solver="sqp", max_iter=20, tol=1e-6),
    "ipopt": dict(solver="ipopt", max_iter=20, tol=1e-6),
}


class DoMPCShadow:
    """do-mpc on the same discrete model (the controller's RK4 step [+ dt * network]), horizon
    and cost (state residuals as lterm / terminal mterm, thrust weight in lterm, thrust-rate
    weight as rterm), IPOPT as its NLP solver."""

    def __init__(self, model: NominalModel, cfg: MPCConfig, network=None):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import do_mpc
        import casadi as ca
        self.cfg, self.network = cfg, network
        n, dt, w = cfg.horizon, cfg.dt, cfg.weights
        m = do_mpc.model.Model("discrete")
        x = m.set_variable("_x", "x", (6, 1))
        u = m.set_variable("_u", "T", (2, 1))
        ref = m.set_variable("_tvp", "ref", (5, 1))
        x_next = model.step(x, u, ca.DM.ones(2), dt)
        if network is not None:
            weights = m.set_variable("_tvp", "W", (network.num_weights * 3, 1))
            wmat = ca.reshape(weights, network.num_weights, 3)
            q = ca.vertcat(x[3], x[4], x[5], u[0], u[1])
            x_next = x_next + ca.vertcat(0, 0, 0, dt * network.symbolic(q, wmat))
        m.set_rhs("x", x_next)
        r = state_residuals(x, ref, w, cfg.look_ahead)
        # the thrust magnitude weight in the stage; the thrust rate via rterm (u_k - u_{k-1})
        m.set_expression("stage", ca.sumsqr(r))
        m.set_expression("thrust", w.thrust * ca.sumsqr(u))
        m.setup()
        mpc = do_mpc.controller.MPC(m)
        mpc.settings.n_horizon = n
        mpc.settings.t_step = dt
        mpc.settings.n_robust = 0
        mpc.settings.store_full_solution = False
        mpc.settings.nlpsol_opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0,
                                    "ipopt.max_iter": 100, "ipopt.tol": cfg.tol}
        mpc.set_objective(lterm=m.aux["stage"] + m.aux["thrust"],
                          mterm=w.terminal_factor * m.aux["stage"])
        mpc.set_rterm(T=w.thrust_rate)
        mpc.bounds["lower", "_u", "T"] = np.array([-50.0, -50.0])
        mpc.bounds["upper", "_u", "T"] = np.array([100.0, 100.0])
        self._tvp = mpc.get_tvp_template()
        self._ref = np.zeros((n + 1, 5))
        self._weights = np.zeros(network.num_weights * 3) if network is not None else None
        mpc.set_tvp_fun(self._tvp_fun)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)  # do-mpc's own numpy-on-casadi calls
            mpc.setup()
        self.mpc = mpc
        self._started = False
        # lterm(x_0) is a constant; the terms at k = 1..N-1 use tvp[k] = the reference of x_k,
        # the terminal mterm tvp[N]: the same objective as TrackingMPC's.

    def _tvp_fun(self, t_now):
        for k in range(self.cfg.horizon + 1):
            self._tvp["_tvp", k, "ref"] = self._ref[k]
            if self.network is not None:
                self._tvp["_tvp", k, "W"] = self._weights
        return self._tvp

    def solve(self, state, ref_xy, ref_tangent, ref_speed, u_prev, weights=None):
        self._ref[1:, 0:2] = ref_xy
        self._ref[1:, 2] = ref_tangent
        self._ref[1:, 3] = ref_speed
        self._ref[0] = self._ref[1]
        self._weights = weights
        x0 = np.asarray(state, float).reshape(6, 1)
        if not self._started:
            self.mpc.x0 = x0
            self.mpc.u0 = np.asarray(u_prev, float).reshape(2, 1)
            self.mpc.set_initial_guess()
            self._started = True
        self.mpc.u0 = np.asarray(u_prev, float).reshape(2, 1)
        t0 = time.perf_counter()
        u = self.mpc.make_step(x0)
        elapsed = time.perf_counter() - t0
        ok = bool(self.mpc.solver_stats.get("success", False))
        return np.asarray(u).reshape(-1), elapsed, ok


def run(mode: str, duration: float, shadows: bool):
    vessel = load_vessel_config()
    controller = TrackingController(vessel, ControllerConfig(mode=mode))
    line = StraightLine([0.0, 0.0], 0.0)
    controller.set_path(line)
    plant = PlantSimulator(vessel, [0.0, 5.0, 0.0, 0.5, 0.0, 0.0])
    fault = ThrusterFault(Thruster.RIGHT, FaultKind.PROPORTIONAL, effectiveness=0.5)
    cfg = controller.config.mpc
    shadow_mpcs = {}
    domp = None
    if shadows:
        import dataclasses
        for name, change in CASADI_SHADOWS.items():
            shadow_mpcs[name] = TrackingMPC(controller.model, dataclasses.replace(cfg, **change),
                                            controller.network)
        domp = DoMPCShadow(controller.model, cfg, controller.network)
    names = [f"{mode}: {cfg.solver} (applied)"] + list(shadow_mpcs) + (["do-mpc (ipopt)"] if domp else [])
    times = {k: [] for k in names}
    step_times, fails = [], {k: 0 for k in names}
    dev = {k: [] for k in names}
    steps = int(round(duration / 0.1))
    for _ in range(steps):
        t, x = plant.time, plant.state
        if plant.faults.right is None and x[0] >= 75.0:
            plant.set_faults(FaultState().with_fault(fault))
            controller.set_faults(plant.faults)
        u_prev = controller._last[2] if controller._last is not None else np.zeros(2)  # noqa: SLF001
        t0 = time.perf_counter()
        out = controller.compute(t, x)
        step_times.append(time.perf_counter() - t0)
        times[names[0]].append(out.solve_time)
        fails[names[0]] += not out.ok
        if shadows:
            # the reference the controller used this step (its generator already advanced)
            ref = controller._reference  # noqa: SLF001
            ref._s_hint = None  # noqa: SLF001 - a fresh projection of the same state
            h = ref.horizon(x, cfg.horizon, cfg.dt)
            strat = controller.strategy()
            w_now = controller.network.weights_flat() if controller.network is not None else None
            for name, mpc in shadow_mpcs.items():
                sol = mpc.solve(x, h.xy, h.tangent, h.speed, strat.effectiveness, strat.lower,
                                strat.upper, u_prev, w_now)
                times[name].append(sol.solve_time)
                fails[name] += not sol.ok
                if sol.ok:
                    dev[name].append(float(np.max(np.abs(sol.thrust - out.thrust))))
            # (modes traditional / rbf use no strategy: lam = 1 and healthy bounds, as do-mpc's)
            u, el, ok = domp.solve(x, h.xy, h.tangent, h.speed, u_prev, w_now)
            times["do-mpc (ipopt)"].append(el)
            fails["do-mpc (ipopt)"] += not ok
            if ok:
                dev["do-mpc (ipopt)"].append(float(np.max(np.abs(u - out.thrust))))
        plant.step(out.thrust, 0.1)
    return names, times, fails, dev, np.array(step_times)


def summary(names, times, fails, dev):
    rows = []
    for k in names:
        a = np.asarray(times[k]) * 1e3
        d = np.asarray(dev[k]) if dev[k] else np.array([0.0])
        rows.append({"solver": k, "p50_ms": float(np.percentile(a, 50)), "p99_ms": float(np.percentile(a, 99)),
                     "max_ms": float(a.max()), "steps": int(a.size), "failures": int(fails[k]),
                     "median_dev_N": float(np.median(d)), "p99_dev_N": float(np.percentile(d, 99))})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=250.0, help="simulated seconds per run (S3: 250)")
    ap.add_argument("--no-shadows", action="store_true", help="only the applied controllers")
    ap.add_argument("--json", help="write the results here too")
    args = ap.parse_args(argv)
    meta = {"machine": platform.machine(), "python": sys.version.split()[0], "cpus": os.cpu_count(),
            "load_avg": os.getloadavg(), "duration_s": args.duration, "N": 20, "dt": 0.1}
    print(f"# benchmark_mpc: S3 closed loop, {args.duration} s simulated, N = 20, dt = 0.1 s, "
          f"load average {meta['load_avg'][0]:.2f} on {meta['cpus']} CPUs")
    results = {"meta": meta, "runs": {}}
    for mode in ("traditional", "rbf"):
        names, times, fails, dev, step = run(mode, args.duration, not args.no_shadows)
        rows = summary(names, times, fails, dev)
        results["runs"][mode] = {"rows": rows, "controller_step_p50_ms": float(np.percentile(step, 50) * 1e3),
                                 "controller_step_p99_ms": float(np.percentile(step, 99) * 1e3)}
        print(f"\n## run: {mode} controls the plant ({len(step)} steps; whole controller step incl. "
              f"reference and training: p50 {np.percentile(step, 50) * 1e3:.2f} ms, "
              f"p99 {np.percentile(step, 99) * 1e3:.2f} ms)")
        print(f"{'solver':40s} {'p50 ms':>8s} {'p99 ms':>8s} {'max ms':>8s} {'fail':>5s} "
              f"{'|du0| med N':>11s} {'p99 N':>7s}")
        for r in rows:
            print(f"{r['solver']:40s} {r['p50_ms']:8.2f} {r['p99_ms']:8.2f} {r['max_ms']:8.2f} "
                  f"{r['failures']:5d} {r['median_dev_N']:11.3f} {r['p99_dev_N']:7.2f}")
        domp = next((r for r in rows if r["solver"].startswith("do-mpc")), None)
        if domp is not None:
            print(f"speed-up of the applied solver over do-mpc: p50 {domp['p50_ms'] / rows[0]['p50_ms']:.1f}x, "
                  f"p99 {domp['p99_ms'] / rows[0]['p99_ms']:.1f}x")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
