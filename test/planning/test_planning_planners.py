"""The four planners: feasible trajectories (checked independently), determinism by seed, every
failure status, Algorithm 3's fallback, the benchmark map and the harbour."""
from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from planning_checks import check_clearance, check_dynamics, check_goal, synthetic_map
from usv_core.maps.occupancy import OccupancyMap
from usv_core.planning import (PLANNER_NAMES, PlannerSettings, PlannerStatus, PlanningContext,
                               ProblemDefinition, Termination, TerminationReason, Trajectory,
                               make_planner)
from usv_core.planning import errors

START, GOAL = (10.0, 10.0), (150.0, 110.0)


@pytest.fixture(scope="module")
def contexts():
    return {kind: PlanningContext(synthetic_map(kind)) for kind in ("blocks", "walled", "channel")}


def _problem(ctx, start=START, goal=GOAL, yaw=0.0, speed=0.0, radius=10.0):
    return ProblemDefinition.create(start, yaw, speed, goal, radius, ctx.limits)


def _check(result, ctx, problem, settings=PlannerSettings()):
    assert result.status is PlannerStatus.EXACT_SOLUTION, result.message
    traj = result.trajectory
    check_clearance(traj, ctx.map, ctx.validity.required_clearance)
    if traj.kinodynamic:
        check_dynamics(traj, problem.start_state, ctx.limits)
        check_goal(traj, problem.goal, stop=settings.stop_at_goal)
    else:
        end = traj.knot_states[-1]
        assert math.hypot(end[0] - problem.goal.x, end[1] - problem.goal.y) <= problem.goal.radius
    assert result.path_length == pytest.approx(traj.length)
    assert math.isfinite(result.path_cost) and result.path_cost > 0
    assert result.planning_time > 0


@pytest.mark.parametrize("name", PLANNER_NAMES)
@pytest.mark.parametrize("kind, speed", [("blocks", 0.0), ("channel", 0.6)])
def test_planner_returns_a_feasible_trajectory(contexts, name, kind, speed):
    ctx = contexts[kind]
    problem = _problem(ctx, yaw=0.3, speed=speed)
    result = make_planner(name, ctx, problem, seed=3).solve(Termination(1200))
    _check(result, ctx, problem)
    planner_is_kino = name.startswith("kino")
    assert result.trajectory.kinodynamic is planner_is_kino
    assert (result.tpbvp_calls > 0) is planner_is_kino
    assert result.iterations == 1200 and result.termination is TerminationReason.ITERATIONS
    assert result.seed == 3 and result.tree_size > 1 and len(result.tree_edges) == result.tree_size - 1


@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_same_seed_same_path_other_seed_other_path(contexts, name):
    ctx = contexts["blocks"]
    problem = _problem(ctx)
    runs = [make_planner(name, ctx, problem, seed=s).solve(Termination(500)) for s in (11, 11, 12)]
    assert all(r.solved for r in runs)
    np.testing.assert_array_equal(runs[0].trajectory.knot_states, runs[1].trajectory.knot_states)
    assert runs[0].path_cost == runs[1].path_cost and runs[0].tpbvp_calls == runs[1].tpbvp_calls
    assert runs[0].trajectory.knot_states.shape != runs[2].trajectory.knot_states.shape or \
        not np.array_equal(runs[0].trajectory.knot_states, runs[2].trajectory.knot_states)


@pytest.mark.parametrize("start, goal, status, detail", [
    ((-5.0, 10.0), GOAL, PlannerStatus.START_OUTSIDE_MAP, "outside the map"),
    ((47.0, 40.0), GOAL, PlannerStatus.START_OCCUPIED, "in an obstacle"),
    ((38.5, 40.0), GOAL, PlannerStatus.START_OCCUPIED, "closer than"),
    (START, (150.0, 500.0), PlannerStatus.GOAL_OUTSIDE_MAP, "outside the map"),
    (START, (90.0, 90.0), PlannerStatus.GOAL_OCCUPIED, "in an obstacle"),
])
def test_invalid_start_and_goal(contexts, start, goal, status, detail):
    ctx = contexts["blocks"]
    for name in PLANNER_NAMES:
        result = make_planner(name, ctx, _problem(ctx, start, goal), seed=1).solve(Termination(100))
        assert result.status is status and detail in result.message and not result.solved
        assert result.iterations == 0 and result.trajectory is None


@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_unreachable_goal_uses_the_budget_and_reports_no_path(contexts, name):
    ctx = contexts["walled"]
    result = make_planner(name, ctx, _problem(ctx), seed=2).solve(Termination(300))
    assert result.status is PlannerStatus.APPROXIMATE_SOLUTION
    assert result.termination is TerminationReason.ITERATIONS and result.iterations == 300
    assert "closest approach" in result.message and result.goal_distance > 10.0 and not result.solved


@pytest.mark.parametrize("name", ["kino_rrt_star_smart", "kino_rrt_star"])
def test_deadline_bounds_an_absurd_iteration_budget(contexts, name):
    ctx = contexts["walled"]
    result = make_planner(name, ctx, _problem(ctx), seed=2).solve(Termination(10**9, time_limit=0.3))
    assert result.status is PlannerStatus.TIMEOUT and result.termination is TerminationReason.DEADLINE
    assert result.planning_time < 1.5 and not result.solved


def test_cancel_stops_planning(contexts):
    ctx = contexts["walled"]
    cancel = threading.Event()
    timer = threading.Timer(0.2, cancel.set)
    timer.start()
    try:
        result = make_planner("rrt_star", ctx, _problem(ctx), seed=2).solve(
            Termination(10**9, time_limit=30.0, cancel=cancel))
    finally:
        timer.cancel()
    assert result.status is PlannerStatus.ABORT and result.termination is TerminationReason.CANCELED
    assert result.planning_time < 5.0 and not result.solved


def test_cancel_during_rewire_edges_aborts(contexts):
    """A cancel that arrives after the tree growth stops Algorithm 3 (ABORT, no trajectory)."""
    ctx = contexts["blocks"]
    cancel = threading.Event()
    planner = make_planner("kino_rrt_star_smart", ctx, _problem(ctx), seed=4)
    grow = planner.growth.grow

    def grow_then_cancel(termination):
        reason = grow(termination)
        cancel.set()
        return reason
    planner.growth.grow = grow_then_cancel
    result = planner.solve(Termination(1500, cancel=cancel))
    assert result.status is PlannerStatus.ABORT and result.termination is TerminationReason.CANCELED
    assert result.iterations == 1500 and result.first_solution_iteration is not None
    assert result.trajectory is None and "rewire_edges" not in result.phase_times
    assert "canceled after 1500 iterations" in result.message


def test_unknown_planner_names_the_choices(contexts):
    ctx = contexts["blocks"]
    with pytest.raises(errors.UnknownPlannerError, match="kino_rrt_star_smart, kino_rrt_star") as info:
        make_planner("a_star", ctx, _problem(ctx))
    assert info.value.status is PlannerStatus.UNKNOWN_PLANNER


def test_settings_are_validated(contexts):
    ctx = contexts["blocks"]
    with pytest.raises(errors.InvalidRequestError, match="max_step"):
        make_planner("rrt_star", ctx, _problem(ctx), PlannerSettings(max_step=-1.0))
    with pytest.raises(errors.InvalidRequestError, match="tree_growth"):
        make_planner("kino_rrt_star_smart", ctx, _problem(ctx), PlannerSettings(tree_growth="prm"))
    with pytest.raises(errors.InvalidRequestError, match="seed") as info:
        make_planner("rrt_star", ctx, _problem(ctx), seed=-1)
    assert info.value.status is PlannerStatus.INVALID_REQUEST


def test_stop_at_first_solution_breaks_out_of_algorithm_1(contexts):
    ctx = contexts["blocks"]
    settings = PlannerSettings(stop_at_first_solution=True)
    result = make_planner("kino_rrt_star_smart", ctx, _problem(ctx), settings, seed=4).solve(Termination(5000))
    _check(result, ctx, _problem(ctx), settings)
    assert result.iterations == result.first_solution_iteration < 5000


def test_smart_tree_growth_and_no_stop_at_goal(contexts):
    ctx = contexts["channel"]
    settings = PlannerSettings(tree_growth="rrt_star_smart", stop_at_goal=False)
    problem = _problem(ctx, speed=1.0)
    result = make_planner("kino_rrt_star_smart", ctx, problem, settings, seed=5).solve(Termination(1500))
    _check(result, ctx, problem, settings)
    assert result.trajectory.knot_states[-1, 3] > 0.0   # arrives under way
    assert len(result.beacons) >= 1


def test_rewire_edges_falls_back_to_stopping_at_a_beacon():
    """A hairpin around a wall end with no room to turn at speed: Algorithm 3 (with no
    FindFeasiblePoint or biased samples allowed) must stop at the corner beacon, turn on the
    spot, and still return a feasible trajectory."""
    occ = np.zeros((40, 72), dtype=bool)
    occ[20, 0:60] = True                    # a thin wall, lanes on both sides, its end at x = 60
    ctx = PlanningContext(OccupancyMap(occ, 1.0))
    problem = ProblemDefinition.create((10.0, 12.0), 0.0, 1.0, (10.0, 28.0), 5.0, ctx.limits)
    settings = PlannerSettings(feasible_point_attempts=0, beacon_samples=0)
    planner = make_planner("kino_rrt_star_smart", ctx, problem, settings, seed=0)
    beacons = np.array([(10.0, 12.0), (66.0, 12.0), (66.0, 28.0), (10.0, 28.0)])
    assert ctx.validity.polyline_valid(beacons)
    edges = planner.rewire_edges(beacons)
    traj = Trajectory.from_phases(problem.start_state, [planner.steering.phases(e, 0) for e in edges],
                                  ctx.limits.v_max, ctx.limits.w_max)
    check_dynamics(traj, problem.start_state, ctx.limits)
    check_clearance(traj, ctx.map, ctx.validity.required_clearance)
    check_goal(traj, problem.goal, stop=True)
    corner = traj.waypoints[1]
    np.testing.assert_allclose(corner[:2], (66.0, 12.0), atol=1e-6)
    assert corner[3] == 0.0                  # arrived at rest at the corner beacon


@pytest.mark.parametrize("name", ["kino_rrt_star_smart", "kino_rrt_star", "rrt_star_smart"])
def test_benchmark_map(name):
    from usv_core.maps.url import load_map_url
    loaded = load_map_url("benchmark:0")
    ctx = PlanningContext(loaded.map)
    problem = ProblemDefinition.create(loaded.start, math.pi / 4, 0.0, loaded.goal, 10.0, ctx.limits)
    result = make_planner(name, ctx, problem, seed=1).solve(Termination(1000))
    _check(result, ctx, problem)
    assert result.path_length >= math.dist(loaded.start, loaded.goal) - 10.0


def test_harbour_chart():
    from usv_core.maps.url import load_map_url
    loaded = load_map_url("scenario:homer_harbour")
    ctx = PlanningContext(loaded.map)
    problem = ProblemDefinition.create(loaded.start[:2], loaded.start[2], 0.0, loaded.goal,
                                       loaded.goal_radius, ctx.limits)
    result = make_planner("kino_rrt_star_smart", ctx, problem, seed=1).solve(Termination(3000, 20.0))
    _check(result, ctx, problem)
    assert result.path_length > math.dist(loaded.start[:2], loaded.goal)


@pytest.mark.parametrize("name", PLANNER_NAMES)
@pytest.mark.parametrize("speed", [0.0, 0.8])
def test_start_already_in_the_goal_region(contexts, name, speed):
    ctx = contexts["blocks"]
    problem = _problem(ctx, start=(145.0, 105.0), yaw=0.0, speed=speed)
    result = make_planner(name, ctx, problem, seed=1).solve(Termination(100))
    assert result.status is PlannerStatus.EXACT_SOLUTION and result.iterations == 0
    traj = result.trajectory
    end = traj.knot_states[-1]
    assert math.hypot(end[0] - GOAL[0], end[1] - GOAL[1]) <= 10.0
    if traj.kinodynamic and speed > 0:
        check_dynamics(traj, problem.start_state, ctx.limits)
        assert end[3] == 0.0                     # braked to rest straight ahead
        assert traj.length == pytest.approx(speed ** 2 / (2 * -ctx.limits.a_min))
    else:
        assert traj.length == 0.0
