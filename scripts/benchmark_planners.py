#!/usr/bin/env python3
"""Planner benchmark, modelled on OMPL's Benchmark: a request is a set of planners
x budgets x runs on a set of problems; every run records its seeds; results go to a CSV under
runs/benchmarks/ and a Markdown report (printed, and saved next to the CSV).

    source scripts/env.sh && python scripts/benchmark_planners.py            # S1 + S2 + OMPL
    python scripts/benchmark_planners.py --suites S1 --s1-seeds 3 --no-ompl  # quicker
    python scripts/benchmark_planners.py --suites S1 --terminations first --no-ompl \
        --s1-maps open:0-9,clutter:0-11,corridor:0-11,maze:0-11 --run-time-limit 30
    python scripts/benchmark_planners.py --report runs/benchmarks/planners_*.csv  # report only

Suites
  S1  the paper's Table 1 set-up: 500 x 500 m maps at 1 m, start (20, 20) m heading 45 deg at
      rest, goal (480, 480) m, goal radius 10 m; the maps of --s1-maps (default `benchmark:<s>`,
      s = 0..N-1 of --s1-seeds; families `benchmark:<family>:<s>`), planner seed s + 1.
  S2  the harbour chart (`scenario:homer_harbour`, its start, yaw, goal and goal radius), same
      planners and budgets, planner seeds 1..M.
  Budgets: K iterations {2500, 5000} under each termination rule of --terminations: `samples`
      (anytime, all K used) and `first` (stop at the first solution, Alg. 1's "Break"; K caps).
      --run-time-limit adds a wall-clock guard to each of these runs (reported when it cuts one).
  OMPL side by side on the same maps with the same validity checker (usv_core ValidityChecker,
      also the motion-check resolution): geometric RRTstar and InformedRRTstar (range =
      max_step, path-length objective) and control-based RRT with the SPEC §2 model as the
      propagator (RK4, controls within the a / alpha bounds, states within the v / w bounds), all
      with a wall-clock budget (default 1 s), against kino_rrt_star_smart with the same budget.

Every problem's geodesic optimum L* (usv_core.maps.geodesic: fast marching on the cells the
planners' validity checker accepts) is recorded with each run, and the length as excess over it.
The report (usv_core.report.planner_benchmark) gives per map set, termination rule and budget
the solved fractions, medians, paired-bootstrap intervals of the ratios proposed / baseline, and
the paper's Table 1 claims with their verdict.

Timings depend on the machine's load (2 cores shared here; the report's header records the load
average): compare them as ratios within one invocation. OMPL's time-budgeted runs are not
bit-reproducible (their length depends on how many samples fit in the budget); our planners'
iteration-budgeted runs are, unless the time guard cuts them.
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import datetime
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # house rule; no ROS used here

import numpy as np  # noqa: E402

from usv_core.maps.benchmark import map_label  # noqa: E402
from usv_core.maps.benchmark_families import FAMILIES  # noqa: E402
from usv_core.maps.geodesic import geodesic_optimum, straight_line_bound  # noqa: E402
from usv_core.maps.url import load_map_url  # noqa: E402
from usv_core.planning import (PlannerSettings, PlanningContext, ProblemDefinition,  # noqa: E402
                               Termination, Trajectory, make_planner)
from usv_core.planning.cost import path_cost  # noqa: E402
from usv_core.planning.kinodynamic_model import propagate  # noqa: E402
from usv_core.report.planner_benchmark import read_runs, report  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
OURS = ("kino_rrt_star_smart", "kino_rrt_star", "rrt_star_smart", "rrt_star")
OMPL_PLANNERS = ("ompl_rrtstar", "ompl_informed_rrtstar", "ompl_control_rrt")
PROPOSED = "kino_rrt_star_smart"
TERMINATIONS = ("samples", "first")


@dataclasses.dataclass
class Problem:
    suite: str
    map_url: str
    family: str                         # S1: open | clutter | corridor | maze; S2: harbour
    map_seed: int | None
    context: PlanningContext
    start: tuple[float, float, float]   # x, y (m), yaw (rad)
    goal: tuple[float, float]
    goal_radius: float
    lstar: float = math.nan             # m, geodesic optimum on the planners' free cells
    lstar_error: float = math.nan       # m, its error bound
    line: float = math.nan              # m, straight-line distance to the goal region

    def __post_init__(self):
        v = self.context.validity
        opt = geodesic_optimum(self.context.map, self.start[:2], self.goal, self.goal_radius,
                               v.required_clearance + v.discretisation_margin)
        self.lstar, self.lstar_error = opt.length, opt.error_bound
        self.line = straight_line_bound(self.start[:2], self.goal, self.goal_radius)

    def definition(self) -> ProblemDefinition:
        return ProblemDefinition.create(self.start[:2], self.start[2], 0.0, self.goal, self.goal_radius,
                                        self.context.limits)


@dataclasses.dataclass
class Run:
    suite: str
    map: str
    family: str
    planner: str
    budget_kind: str        # samples (anytime, all K) | first (K cap, stop at the first solution) | seconds
    budget: float
    seed: int               # planner RNG seed (OMPL: the global OMPL seed)
    status: str
    termination: str        # why the tree growth stopped (ITERATIONS / DEADLINE / ...; OMPL: "")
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
    lstar_m: float
    lstar_error_m: float
    line_m: float
    excess: float           # length / L* - 1 (solved runs)


def make_run(problem: Problem, **fields) -> Run:
    """A Run of `problem` with its map fields and the excess over L* filled in."""
    length = fields["length_m"]
    excess = length / problem.lstar - 1.0 if fields["solved"] and problem.lstar > 0 else math.nan
    return Run(suite=problem.suite, map=problem.map_url, family=problem.family, lstar_m=problem.lstar,
               lstar_error_m=problem.lstar_error, line_m=problem.line, excess=excess, **fields)


# --- our planners -------------------------------------------------------------------------------------
def run_ours(problem: Problem, name: str, kind: str, budget: float, seed: int,
             settings: PlannerSettings, time_guard: float = math.inf) -> Run:
    if kind == "first":
        settings = dataclasses.replace(settings, stop_at_first_solution=True)
    planner = make_planner(name, problem.context, problem.definition(), settings, seed)
    term = Termination(10**9, time_limit=budget) if kind == "seconds" else Termination(int(budget), time_guard)
    r = planner.solve(term)
    pt = r.phase_times
    return make_run(problem, planner=name, budget_kind=kind, budget=budget, seed=seed, status=r.status.name,
                    termination=r.termination.name if r.termination else "", solved=r.solved,
                    kinodynamic=bool(r.trajectory is not None and r.trajectory.kinodynamic),
                    time_s=r.planning_time, length_m=r.path_length if r.solved else math.nan,
                    cost=r.path_cost if r.solved else math.nan, tpbvp_calls=r.tpbvp_calls,
                    iterations=r.iterations, first_solution_iteration=r.first_solution_iteration,
                    goal_distance_m=r.goal_distance, tree_growth_s=pt.get("tree_growth", math.nan),
                    path_optimization_s=pt.get("path_optimization", math.nan),
                    rewire_edges_s=pt.get("rewire_edges", math.nan))


def ompl_run(problem: Problem, name: str, seconds: float, ompl_seed: int, status, solved: bool,
             kinodynamic: bool, elapsed: float, length: float, cost: float, iterations: int,
             goal_d: float) -> Run:
    return make_run(problem, planner=name, budget_kind="seconds", budget=seconds, seed=ompl_seed,
                    status=str(status), termination="", solved=solved, kinodynamic=kinodynamic,
                    time_s=elapsed, length_m=length, cost=cost, tpbvp_calls=0, iterations=iterations,
                    first_solution_iteration=None, goal_distance_m=goal_d, tree_growth_s=elapsed,
                    path_optimization_s=math.nan, rewire_edges_s=math.nan)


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
    return ompl_run(problem, name, seconds, ompl_seed, status, solved, False, elapsed, length, cost,
                    iterations, goal_d)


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
    return ompl_run(problem, "ompl_control_rrt", seconds, ompl_seed, status, solved, True, elapsed, length,
                    cost, 0, goal_d)


# --- problems -----------------------------------------------------------------------------------------
def parse_map_sets(text: str) -> list[tuple[str, int]]:
    """'open:0-9,maze:0-11,corridor:3' -> [(family, seed), ...]; ValueError naming the bad part."""
    out: list[tuple[str, int]] = []
    families = ("open",) + FAMILIES
    for part in (p.strip() for p in text.split(",")):
        family, sep, seeds = part.partition(":")
        if not sep or family not in families:
            raise ValueError(f"map set {part!r}: expected <family>:<seed> or <family>:<first>-<last> "
                             f"with family one of {', '.join(families)}")
        lo, dash, hi = seeds.partition("-")
        if not (lo.isascii() and lo.isdigit() and (not dash or (hi.isascii() and hi.isdigit()))):
            raise ValueError(f"map set {part!r}: seeds must be <seed> or <first>-<last>, integers >= 0")
        first, last = int(lo), int(hi) if dash else int(lo)
        if last < first:
            raise ValueError(f"map set {part!r}: last seed {last} < first seed {first}")
        out += [(family, s) for s in range(first, last + 1) if (family, s) not in out]
    return out


def s1_problems(maps: list[tuple[str, int]]) -> list[Problem]:
    out = []
    for family, s in maps:
        url = map_label(family, s)
        loaded = load_map_url(url)
        out.append(Problem("S1", url, family, s, PlanningContext(loaded.map),
                           (*loaded.start[:2], math.pi / 4), loaded.goal, 10.0))
    return out


def s2_problem() -> Problem:
    loaded = load_map_url("scenario:homer_harbour")
    return Problem("S2", "scenario:homer_harbour", "harbour", None, PlanningContext(loaded.map),
                   tuple(loaded.start), loaded.goal, loaded.goal_radius)


def git_commit() -> str:
    """The checkout's commit (short), marked when the tracked files differ from it."""
    try:
        commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + (" (with uncommitted changes)" if dirty else "")


def header(argv: list[str], commit: str, load_start: tuple[float, ...] | None,
           load_end: tuple[float, ...] | None) -> list[str]:
    """The report's header: when, the machine and its load (None: a report of earlier CSVs,
    whose own reports carry the load of their runs), the commit (taken when the runs started)
    and the command."""
    load = lambda la: "/".join(f"{x:.1f}" for x in la)  # noqa: E731
    return [f"# Planner benchmark {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC",
            "", f"- machine: {platform.node()}, {os.cpu_count()} cores" + (
                f", load average (1/5/15 min) {load(load_start)} at the start, {load(load_end)} at the end"
                if load_start else ""),
            f"- commit: {commit}", f"- command: `python scripts/benchmark_planners.py {' '.join(argv)}`"]


# --- main ----------------------------------------------------------------------------------------------
def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suites", default="S1,S2", help="comma list of S1, S2")
    ap.add_argument("--s1-seeds", type=int, default=10, help="benchmark maps 0..N-1 (default 10)")
    ap.add_argument("--s1-maps", help="S1 maps as a comma list of <family>:<first>-<last> or <family>:<seed>, "
                                      f"family one of open (benchmark:<seed>), {', '.join(FAMILIES)} "
                                      "(default: open:0-<s1-seeds - 1>)")
    ap.add_argument("--s2-seeds", type=int, default=5, help="harbour runs with planner seeds 1..M (default 5)")
    ap.add_argument("--budgets", default="2500,5000", help="sample budgets K (default 2500,5000)")
    ap.add_argument("--planners", default=",".join(OURS), help="our planners to run")
    ap.add_argument("--terminations", default="samples",
                    help="comma list: samples (anytime, all K used), first (stop at the first solution, "
                         "Alg. 1's Break; K caps) (default samples)")
    ap.add_argument("--first-solution", action="store_true", help="the same as adding 'first' to --terminations")
    ap.add_argument("--run-time-limit", type=float, default=math.inf,
                    help="wall-clock guard (s) on each of our iteration-budgeted runs (default none)")
    ap.add_argument("--time-budget", type=float, default=1.0, help="wall-clock budget (s) of the OMPL comparison")
    ap.add_argument("--control-budget", type=float, default=10.0,
                    help="extra, longer budget (s) for OMPL's control-based RRT, which rarely solves the "
                         "500 m problems in 1 s with a Python propagator (0 = none)")
    ap.add_argument("--no-ompl", action="store_true", help="skip the OMPL comparison")
    ap.add_argument("--ompl-seed", type=int, default=1, help="OMPL's global RNG seed (recorded)")
    ap.add_argument("--out", default=str(REPO / "runs" / "benchmarks"), help="output directory")
    ap.add_argument("--report", nargs="+", metavar="CSV",
                    help="run nothing: the report of these benchmark CSVs (e.g. two invocations together)")
    args = ap.parse_args(argv)
    if args.report:
        missing = [p for p in args.report if not Path(p).is_file()]
        if missing:
            ap.error(f"--report: no such CSV {', '.join(missing)}")
        print("\n".join(report(read_runs(args.report), header(argv, git_commit(), None, None)
                                + [f"- CSVs: {', '.join(Path(p).name for p in args.report)}"])))
        return 0
    try:
        args.budgets = [int(b) for b in args.budgets.split(",") if b]
        maps = parse_map_sets(args.s1_maps) if args.s1_maps else [("open", s) for s in range(args.s1_seeds)]
    except ValueError as exc:
        ap.error(str(exc))
    kinds = [k.strip() for k in args.terminations.split(",") if k.strip()]
    kinds += ["first"] if args.first_solution and "first" not in kinds else []
    bad = [k for k in kinds if k not in TERMINATIONS]
    if bad or not kinds:
        ap.error(f"--terminations: unknown {bad or 'empty list'}; one of {', '.join(TERMINATIONS)}")
    if not (args.run_time_limit > 0):
        ap.error(f"--run-time-limit must be > 0 s, got {args.run_time_limit}")
    settings = PlannerSettings()
    load_start, commit = os.getloadavg(), git_commit()
    planners = [p for p in args.planners.split(",") if p]
    suites = [s.strip() for s in args.suites.split(",") if s.strip()]
    problems: list[Problem] = []
    if "S1" in suites:
        problems += s1_problems(maps)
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
                  f"excess={_fmt(100 * run.excess, 1):>5s}% cost={_fmt(run.cost, 1):>7s} tpbvp={run.tpbvp_calls}",
                  flush=True)

        for problem in problems:
            seeds = [problem.map_seed + 1] if problem.suite == "S1" else list(range(1, args.s2_seeds + 1))
            for seed in seeds:
                for kind in kinds:
                    for budget in args.budgets:
                        for name in planners:
                            record(run_ours(problem, name, kind, budget, seed, settings, args.run_time_limit))
                if not args.no_ompl:
                    record(run_ours(problem, PROPOSED, "seconds", args.time_budget, seed, settings))
                    for name in OMPL_PLANNERS:
                        record(run_ompl(problem, name, args.time_budget, args.ompl_seed, settings))
                    if args.control_budget > args.time_budget:
                        record(run_ompl(problem, "ompl_control_rrt", args.control_budget, args.ompl_seed,
                                        settings))
    rows = read_runs([csv_path])
    text = "\n".join(report(rows, header(argv, commit, load_start, os.getloadavg()) + [f"- CSV: {csv_path.name}"]))
    print("\n" + text)
    (out_dir / f"planners_{stamp}.md").write_text(text + "\n")
    print(f"\nCSV: {csv_path}\nreport: {out_dir / f'planners_{stamp}.md'}")
    sys.stdout.flush()
    sys.stderr.flush()
    if not args.no_ompl:
        os._exit(0)   # skip nanobind's leak report of OMPL's bound objects at interpreter exit
    return 0


def _fmt(x, digits=2):
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


if __name__ == "__main__":
    raise SystemExit(main())
