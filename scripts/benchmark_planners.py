#!/usr/bin/env python3
"""Planner benchmark, modelled on OMPL's Benchmark: a request is a set of planners
x budgets x runs on a set of problems; every run records its seeds; results go to a CSV under
runs/benchmarks/ and a printed table (also saved next to the CSV).

    source scripts/env.sh && python scripts/benchmark_planners.py            # S1 + S2 + OMPL
    python scripts/benchmark_planners.py --suites S1 --s1-seeds 3 --no-ompl  # quicker

Suites
  S1  the paper's Table 1 set-up: `benchmark:<s>` maps (500 x 500 m, 1 m cells), s = 0..N-1,
      start (20, 20) m heading 45 deg at rest, goal (480, 480) m, goal radius 10 m; the four
      planners at {2500, 5000} samples (K iterations, the whole budget used), planner seed s + 1.
  S2  the harbour chart (`scenario:homer_harbour`, its start, yaw, goal and goal radius), same
      planners and budgets, planner seeds 1..M.
  OMPL side by side on the same maps with the same validity checker (usv_core ValidityChecker,
      also the motion-check resolution): geometric RRTstar and InformedRRTstar (range =
      max_step, path-length objective) and control-based RRT with the SPEC §2 model as the
      propagator (RK4, controls within the a / alpha bounds, states within the v / w bounds), all
      with a wall-clock budget (default 1 s), against kino_rrt_star_smart with the same budget.

Timings depend on the machine's load (2 cores shared here): re-run on a quiet machine for
reference numbers. OMPL's time-budgeted runs are not bit-reproducible (their length depends on
how many samples fit in the budget); our planners' iteration-budgeted runs are.
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import datetime
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # house rule; no ROS used here

import numpy as np  # noqa: E402

from usv_core.maps.url import load_map_url  # noqa: E402
from usv_core.planning import (PlannerSettings, PlanningContext, ProblemDefinition,  # noqa: E402
                               Termination, Trajectory, make_planner)
from usv_core.planning.cost import path_cost  # noqa: E402
from usv_core.planning.kinodynamic_model import propagate  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
OURS = ("kino_rrt_star_smart", "kino_rrt_star", "rrt_star_smart", "rrt_star")
OMPL_PLANNERS = ("ompl_rrtstar", "ompl_informed_rrtstar", "ompl_control_rrt")
PROPOSED = "kino_rrt_star_smart"


@dataclasses.dataclass
class Problem:
    suite: str
    map_url: str
    map_seed: int | None
    context: PlanningContext
    start: tuple[float, float, float]   # x, y (m), yaw (rad)
    goal: tuple[float, float]
    goal_radius: float

    def definition(self) -> ProblemDefinition:
        return ProblemDefinition.create(self.start[:2], self.start[2], 0.0, self.goal, self.goal_radius,
                                        self.context.limits)


@dataclasses.dataclass
class Run:
    suite: str
    map: str
    planner: str
    budget_kind: str        # samples (anytime, all K) | first (K cap, stop at the first solution) | seconds
    budget: float
    seed: int               # planner RNG seed (OMPL: the global OMPL seed)
    status: str
    solved: bool
    kinodynamic: bool
    time_s: float
    length_m: float
    cost: float
    tpbvp_calls: int
    iterations: int
    first_solution_iteration: int | None
    goal_distance_m: float
    tree_growth_s: float
    path_optimization_s: float
    rewire_edges_s: float


# --- our planners -------------------------------------------------------------------------------------
def run_ours(problem: Problem, name: str, kind: str, budget: float, seed: int,
             settings: PlannerSettings) -> Run:
    if kind == "first":
        settings = dataclasses.replace(settings, stop_at_first_solution=True)
    planner = make_planner(name, problem.context, problem.definition(), settings, seed)
    term = Termination(10**9, time_limit=budget) if kind == "seconds" else Termination(int(budget))
    r = planner.solve(term)
    pt = r.phase_times
    return Run(problem.suite, problem.map_url, name, kind, budget, seed, r.status.name, r.solved,
               bool(r.trajectory is not None and r.trajectory.kinodynamic), r.planning_time,
               r.path_length if r.solved else math.nan, r.path_cost if r.solved else math.nan,
               r.tpbvp_calls, r.iterations, r.first_solution_iteration, r.goal_distance,
               pt.get("tree_growth", math.nan), pt.get("path_optimization", math.nan),
               pt.get("rewire_edges", math.nan))


# --- OMPL baselines ----------------------------------------------------------------------------------
def _ompl():
    from ompl import base as ob, control as oc, geometric as og, util as ou
    ou.setLogLevel(ou.LOG_ERROR)
    return ob, oc, og, ou


def run_ompl(problem: Problem, name: str, seconds: float, ompl_seed: int, settings: PlannerSettings) -> Run:
    if name == "ompl_control_rrt":
        return _run_ompl_control(problem, seconds, ompl_seed, settings)
    ob, _, og, _ = _ompl()
    ctx = problem.context
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    s = ctx.space
    bounds.setLow(0, s.x_min), bounds.setHigh(0, s.x_max), bounds.setLow(1, s.y_min), bounds.setHigh(1, s.y_max)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    is_valid = ctx.validity.is_valid
    ss.setStateValidityChecker(lambda st: is_valid(st[0], st[1]))
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(ctx.validity.check_step / space.getMaximumExtent())
    start, goal = space.allocState(), space.allocState()
    start[0], start[1] = problem.start[0], problem.start[1]
    goal[0], goal[1] = problem.goal
    ss.setStartAndGoalStates(start, goal, problem.goal_radius)
    planner = (og.RRTstar if name == "ompl_rrtstar" else og.InformedRRTstar)(si)
    planner.setRange(settings.max_step)
    ss.setPlanner(planner)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    t0 = time.perf_counter()
    status = ss.solve(seconds)
    elapsed = time.perf_counter() - t0
    solved = bool(ss.haveExactSolutionPath())
    length = cost = goal_d = math.nan
    iterations = int(planner.numIterations()) if hasattr(planner, "numIterations") else 0
    if ss.haveSolutionPath():
        path = ss.getSolutionPath()
        pts = np.array([(path.getState(i)[0], path.getState(i)[1]) for i in range(path.getStateCount())])
        goal_d = float(math.dist(pts[-1], problem.goal))
        if solved:
            traj = Trajectory.from_polyline(pts, ctx.limits.cruise_speed, problem.start[2])
            length, cost = traj.length, path_cost(traj.waypoints, traj.edge_durations, settings.weights)
    return Run(problem.suite, problem.map_url, name, "seconds", seconds, ompl_seed, str(status), solved, False,
               elapsed, length, cost, 0, iterations, None, goal_d, elapsed, math.nan, math.nan)


def _run_ompl_control(problem: Problem, seconds: float, ompl_seed: int, settings: PlannerSettings) -> Run:
    ob, oc, _, _ = _ompl()
    ctx = problem.context
    lim = ctx.limits
    se2 = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    s = ctx.space
    b.setLow(0, s.x_min), b.setHigh(0, s.x_max), b.setLow(1, s.y_min), b.setHigh(1, s.y_max)
    se2.setBounds(b)
    vel = ob.RealVectorStateSpace(2)
    vb = ob.RealVectorBounds(2)
    vb.setLow(0, 0.0), vb.setHigh(0, lim.v_max), vb.setLow(1, -lim.w_max), vb.setHigh(1, lim.w_max)
    vel.setBounds(vb)
    space = ob.CompoundStateSpace()
    space.addSubspace(se2, 1.0)
    space.addSubspace(vel, 1.0)
    controls = oc.RealVectorControlSpace(space, 2)
    cb = ob.RealVectorBounds(2)
    cb.setLow(0, lim.a_min), cb.setHigh(0, lim.a_max), cb.setLow(1, lim.alpha_min), cb.setHigh(1, lim.alpha_max)
    controls.setBounds(cb)
    ss = oc.SimpleSetup(controls)
    is_valid = ctx.validity.is_valid
    v_max, w_max = lim.v_max, lim.w_max

    def valid(st):
        p, q = st[0], st[1]
        return 0.0 <= q[0] <= v_max and -w_max <= q[1] <= w_max and is_valid(p.getX(), p.getY())

    def ompl_propagator(start, control, duration, result):
        p, q = start[0], start[1]
        x, y, th, v, w = propagate((p.getX(), p.getY(), p.getYaw(), q[0], q[1]), (control[0], control[1]), duration)
        r = result[0]
        r.setX(x), r.setY(y), r.setYaw(math.atan2(math.sin(th), math.cos(th)))
        result[1][0], result[1][1] = v, w

    ss.setStateValidityChecker(valid)
    ss.setStatePropagator(ompl_propagator)
    si = ss.getSpaceInformation()
    # at most v_max * step = check_step metres between validity checks, like our motion checker
    si.setPropagationStepSize(ctx.validity.check_step / v_max)
    si.setMinMaxControlDuration(1, 40)
    start = space.allocState()
    start[0].setXY(*problem.start[:2])
    start[0].setYaw(problem.start[2])
    start[1][0], start[1][1] = 0.0, 0.0
    ss.addStartState(start)

    gx, gy = problem.goal

    class PositionGoal(ob.GoalRegion):
        def __init__(self, si_):
            super().__init__(si_)
            self.setThreshold(problem.goal_radius)

        def distanceGoal(self, st):
            return math.hypot(st[0].getX() - gx, st[0].getY() - gy)

    goal = PositionGoal(si)
    ss.setGoal(goal)
    planner = oc.RRT(si)
    ss.setPlanner(planner)
    t0 = time.perf_counter()
    status = ss.solve(seconds)
    elapsed = time.perf_counter() - t0
    solved = bool(ss.haveExactSolutionPath())
    length = cost = goal_d = math.nan
    if ss.haveSolutionPath():
        path = ss.getSolutionPath()
        states = [path.getState(i) for i in range(path.getStateCount())]
        way = np.array([(st[0].getX(), st[0].getY(), st[0].getYaw(), st[1][0]) for st in states])
        durations = [path.getControlDuration(i) for i in range(path.getControlCount())]
        goal_d = float(math.dist(way[-1, :2], problem.goal))
        if solved:
            # driven distance: v is linear within a control, so each leg is (v0 + v1) / 2 * duration
            length = float(sum(0.5 * (way[i, 3] + way[i + 1, 3]) * d for i, d in enumerate(durations)))
            cost = path_cost(way[:, :3], durations, settings.weights)
    return Run(problem.suite, problem.map_url, "ompl_control_rrt", "seconds", seconds, ompl_seed, str(status),
               solved, True, elapsed, length, cost, 0, 0, None, goal_d, elapsed, math.nan, math.nan)


# --- problems -----------------------------------------------------------------------------------------
def s1_problems(n: int) -> list[Problem]:
    out = []
    for s in range(n):
        loaded = load_map_url(f"benchmark:{s}")
        out.append(Problem("S1", f"benchmark:{s}", s, PlanningContext(loaded.map),
                           (*loaded.start[:2], math.pi / 4), loaded.goal, 10.0))
    return out


def s2_problem() -> Problem:
    loaded = load_map_url("scenario:homer_harbour")
    return Problem("S2", "scenario:homer_harbour", None, PlanningContext(loaded.map),
                   tuple(loaded.start), loaded.goal, loaded.goal_radius)


# --- statistics and tables ------------------------------------------------------------------------------
KIND_TITLES = {"samples": "iteration budgets K, the whole budget used (anytime)",
               "first": "iteration cap K, stop at the first solution (Alg. 1 'Break')",
               "seconds": "wall-clock budgets"}


def _med(values):
    v = [x for x in values if x is not None and math.isfinite(x)]
    return statistics.median(v) if v else math.nan


def _mean(values):
    v = [x for x in values if x is not None and math.isfinite(x)]
    return statistics.fmean(v) if v else math.nan


def _fmt(x, digits=2):
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _groups(runs: list[Run]) -> dict:
    groups: dict = {}
    for r in runs:
        groups.setdefault((r.suite, r.budget_kind, r.budget, r.planner), []).append(r)
    return groups


def table(groups: dict, suite: str, kind: str) -> list[str]:
    keys = sorted({k for k in groups if k[0] == suite and k[1] == kind}, key=lambda k: (k[2], _order(k[3])))
    if not keys:
        return []
    unit = "budget s" if kind == "seconds" else "samples"
    lines = [f"| {unit} | planner | solved | time s | cost | length m | TPBVPs | kinodynamic |",
             "|---|---|---|---|---|---|---|---|"]
    for k in keys:
        rs = groups[k]
        solved = [r for r in rs if r.solved]

        def cell(attr, d=2, only_solved=True):
            vals = [getattr(r, attr) for r in (solved if only_solved else rs)]
            return f"{_fmt(_med(vals), d)} ({_fmt(_mean(vals), d)})"
        kino = "-" if not solved else ("yes" if all(r.kinodynamic for r in solved) else "no")
        lines.append(f"| {k[2]:g} | {k[3]} | {len(solved)}/{len(rs)} | {cell('time_s', 2, False)} | "
                     f"{cell('cost', 1)} | {cell('length_m', 1)} | {cell('tpbvp_calls', 0, False)} | {kino} |")
    return lines


def _order(name):
    names = OURS + OMPL_PLANNERS
    return names.index(name) if name in names else len(names)


def paired_ratios(groups: dict, suite: str, kind: str, budget: float, other: str,
                  other_kind: str | None = None, other_budget: float | None = None) -> dict | None:
    """Per-run ratios proposed / other for runs where both solved, paired by map and run order
    (same map, same seed for our planners). Returns {metric: (median, mean, pairs)}."""
    a = groups.get((suite, kind, budget, PROPOSED))
    b = groups.get((suite, other_kind or kind, budget if other_budget is None else other_budget, other))
    if not a or not b:
        return None

    def by_map(rs):
        out: dict = {}
        for r in rs:
            out.setdefault(r.map, []).append(r)
        return out
    ma, mb = by_map(a), by_map(b)
    pairs = [(x, y) for m in ma if m in mb for x, y in zip(ma[m], mb[m]) if x.solved and y.solved]
    if not pairs:
        return {m: (math.nan, math.nan, 0) for m in ("time", "cost", "length")}
    out = {}
    for metric, attr in (("time", "time_s"), ("cost", "cost"), ("length", "length_m")):
        rat = [getattr(x, attr) / getattr(y, attr) for x, y in pairs if getattr(y, attr)]
        out[metric] = (_med(rat), _mean(rat), len(pairs))
    return out


def _ratio_line(label, r) -> str:
    return (f"{label} ({r['length'][2]} paired runs): " + ", ".join(
        f"{m} {_fmt(r[m][0])} (mean {_fmt(r[m][1])})" for m in ("length", "cost", "time")))


def report(runs: list[Run], args) -> list[str]:
    groups = _groups(runs)
    out = [f"# Planner benchmark {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, "
           f"{platform.node()} ({os.cpu_count()} cores; timings disturbed by other load)", "",
           "Cells: median (mean); cost, length over the solved runs; time, TPBVPs over all runs. Cost = eq. "
           f"11-12 with (omega1, omega2, omega3) = {dataclasses.astuple(args.settings.weights)}; length = "
           "driven distance (m). Ratios: per-run proposed / other on the same map and seed, where both "
           "solved; median (mean).", ""]
    for suite in ("S1", "S2"):
        for kind in ("samples", "first", "seconds"):
            lines = table(groups, suite, kind)
            if not lines:
                continue
            out += [f"## {suite}: {KIND_TITLES[kind]}", ""] + lines + [""]
            if kind in ("samples", "first"):
                for budget in args.budgets:
                    for other in ("kino_rrt_star", "rrt_star_smart", "rrt_star"):
                        r = paired_ratios(groups, suite, kind, budget, other)
                        if r:
                            out.append("- " + _ratio_line(f"K = {budget}, proposed / {other}", r))
            else:
                for other in OMPL_PLANNERS:
                    r = paired_ratios(groups, suite, "seconds", args.time_budget, other)
                    if r:
                        out.append("- " + _ratio_line(f"{args.time_budget:g} s, proposed / {other}", r))
                r = paired_ratios(groups, suite, "seconds", args.time_budget, "ompl_control_rrt",
                                  other_budget=args.control_budget)
                if r and args.control_budget > args.time_budget:
                    out.append("- " + _ratio_line(f"proposed @ {args.time_budget:g} s / ompl_control_rrt @ "
                                                  f"{args.control_budget:g} s", r))
            out.append("")
    out += targets(groups, args)
    return out


def targets(groups: dict, args) -> list[str]:
    lines = ["## Targets (medians)", ""]

    def check(label, value, limit):
        verdict = ("NOT EVALUABLE (no run solved by both)" if not math.isfinite(value)
                   else "MET" if value <= limit else "NOT MET")
        lines.append(f"- {label}: {_fmt(value, 3)} (target <= {limit:g}) {verdict}")

    r = paired_ratios(groups, "S1", "samples", 5000, "kino_rrt_star")
    if r:
        check("S1 K = 5000, length proposed / Kino-RRT*", r["length"][0], 0.80)
        check("S1 K = 5000, cost proposed / Kino-RRT*", r["cost"][0], 0.71)
        check("S1 K = 5000, time proposed / Kino-RRT*", r["time"][0], 0.69)
    own = groups.get(("S1", "samples", 5000, PROPOSED))
    if own:
        check("S1 K = 5000, proposed planning time (s)", _med([x.time_s for x in own]), 1.0)
    for suite in ("S1", "S2"):
        for other, limit in (("ompl_rrtstar", 1.05), ("ompl_control_rrt", 0.6)):
            r = paired_ratios(groups, suite, "seconds", args.time_budget, other)
            if r:
                b = groups[(suite, "seconds", args.time_budget, other)]
                check(f"{suite} {args.time_budget:g} s budget, length proposed / OMPL {other[5:]} "
                      f"({sum(x.solved for x in b)}/{len(b)} OMPL runs solved)", r["length"][0], limit)
        r = paired_ratios(groups, suite, "seconds", args.time_budget, "ompl_control_rrt",
                          other_budget=args.control_budget)
        if r and args.control_budget > args.time_budget:
            b = groups[(suite, "seconds", args.control_budget, "ompl_control_rrt")]
            check(f"{suite} length proposed @ {args.time_budget:g} s / OMPL control_rrt @ {args.control_budget:g} s "
                  f"({sum(x.solved for x in b)}/{len(b)} OMPL runs solved)", r["length"][0], 0.6)
    return lines


# --- main ----------------------------------------------------------------------------------------------
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suites", default="S1,S2", help="comma list of S1, S2")
    ap.add_argument("--s1-seeds", type=int, default=10, help="benchmark maps 0..N-1 (default 10)")
    ap.add_argument("--s2-seeds", type=int, default=5, help="harbour runs with planner seeds 1..M (default 5)")
    ap.add_argument("--budgets", default="2500,5000", help="sample budgets K (default 2500,5000)")
    ap.add_argument("--planners", default=",".join(OURS), help="our planners to run")
    ap.add_argument("--first-solution", action="store_true",
                    help="also run every iteration budget as a cap with stop_at_first_solution (Alg. 1 read "
                         "literally: stop when the goal region is reached)")
    ap.add_argument("--time-budget", type=float, default=1.0, help="wall-clock budget (s) of the OMPL comparison")
    ap.add_argument("--control-budget", type=float, default=10.0,
                    help="extra, longer budget (s) for OMPL's control-based RRT, which rarely solves the "
                         "500 m problems in 1 s with a Python propagator (0 = none)")
    ap.add_argument("--no-ompl", action="store_true", help="skip the OMPL comparison")
    ap.add_argument("--ompl-seed", type=int, default=1, help="OMPL's global RNG seed (recorded)")
    ap.add_argument("--out", default=str(REPO / "runs" / "benchmarks"), help="output directory")
    args = ap.parse_args(argv)
    args.budgets = [int(b) for b in args.budgets.split(",") if b]
    args.settings = PlannerSettings()
    args.kinds = ["samples"] + (["first"] if args.first_solution else [])
    planners = [p for p in args.planners.split(",") if p]
    suites = [s.strip() for s in args.suites.split(",") if s.strip()]
    problems: list[Problem] = []
    if "S1" in suites:
        problems += s1_problems(args.s1_seeds)
    if "S2" in suites:
        problems.append(s2_problem())
    if not args.no_ompl:
        _, _, _, ou = _ompl()
        ou.RNG.setSeed(args.ompl_seed)

    runs: list[Run] = []
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    csv_path = out_dir / f"planners_{stamp}.csv"
    fields = [f.name for f in dataclasses.fields(Run)]
    with csv_path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields)
        writer.writeheader()

        def record(run: Run):
            runs.append(run)
            writer.writerow(dataclasses.asdict(run))
            fh.flush()
            print(f"{run.suite} {run.map:24s} {run.planner:22s} {run.budget_kind}={run.budget:<6g} seed={run.seed:<3d} "
                  f"{run.status:22s} t={run.time_s:7.3f}s len={_fmt(run.length_m, 1):>7s} "
                  f"cost={_fmt(run.cost, 1):>7s} tpbvp={run.tpbvp_calls}", flush=True)

        for problem in problems:
            seeds = [problem.map_seed + 1] if problem.suite == "S1" else list(range(1, args.s2_seeds + 1))
            for seed in seeds:
                for kind in args.kinds:
                    for budget in args.budgets:
                        for name in planners:
                            record(run_ours(problem, name, kind, budget, seed, args.settings))
                if not args.no_ompl:
                    record(run_ours(problem, PROPOSED, "seconds", args.time_budget, seed, args.settings))
                    for name in OMPL_PLANNERS:
                        record(run_ompl(problem, name, args.time_budget, args.ompl_seed, args.settings))
                    if args.control_budget > args.time_budget:
                        record(run_ompl(problem, "ompl_control_rrt", args.control_budget, args.ompl_seed,
                                        args.settings))
    lines = report(runs, args)
    text = "\n".join(lines)
    print("\n" + text)
    (out_dir / f"planners_{stamp}.md").write_text(text + "\n")
    print(f"\nCSV: {csv_path}\ntable: {out_dir / f'planners_{stamp}.md'}")
    sys.stdout.flush()
    sys.stderr.flush()
    if not args.no_ompl:
        os._exit(0)   # skip nanobind's leak report of OMPL's bound objects at interpreter exit
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
