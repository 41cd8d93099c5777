"""Planning library building blocks: validity checker (conservative clearance), problem and
termination validation, eq. 11-12 cost, Algorithm 2's path optimisation, polyline trajectories."""
from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from planning_checks import min_clearance, synthetic_map
from usv_core.maps.occupancy import OccupancyMap
from usv_core.planning import PlanningContext, ProblemDefinition, Termination, TerminationReason
from usv_core.planning.cost import CostWeights, edge_cost, heading_deviation, path_cost
from usv_core.planning.errors import InvalidRequestError
from usv_core.planning.rrt_star_smart import path_optimization
from usv_core.planning.trajectory import Trajectory
from usv_core.planning.validity import ValidityChecker


@pytest.fixture(scope="module")
def ctx():
    return PlanningContext(synthetic_map("blocks"))


def test_validity_is_conservative_against_an_exact_distance(ctx):
    rng = np.random.default_rng(0)
    pts = np.column_stack((rng.uniform(-5, 165, 4000), rng.uniform(-5, 125, 4000)))
    ok = ctx.validity.valid(pts)
    assert 0.3 < ok.mean() < 0.95
    exact = min_clearance(pts[ok], ctx.map)
    assert exact.min() >= ctx.validity.required_clearance
    # and not absurdly so: points well clear of everything are valid
    far = min_clearance(pts, ctx.map) > ctx.validity.required_clearance + ctx.validity.discretisation_margin + 1.5
    assert np.all(ok[far])
    assert ctx.validity.is_valid(*pts[0]) == ok[0]


def test_segments_are_checked_at_the_set_resolution(ctx):
    v = ctx.validity
    assert v.segment_valid((10, 10), (30, 10))
    assert not v.segment_valid((30, 40), (70, 40))            # crosses the first island
    res = v.segments_valid([(10, 10), (30, 40), (10, 100)], [(30, 10), (70, 40), (10, 110)])
    np.testing.assert_array_equal(res, [True, False, True])
    # an obstacle one cell thick is not jumped over
    occ = np.zeros((40, 40), dtype=bool)
    occ[:, 20] = True
    thin = ValidityChecker(OccupancyMap(occ, 1.0), 0.5, check_step=0.5)
    assert not thin.segment_valid((5, 20), (35, 20))
    assert not v.valid([(-1.0, 50.0)])[0] and not v.valid([(500.0, 50.0)])[0]   # off the map


def test_validity_follows_the_map_origin_and_yaw():
    occ = np.zeros((50, 50), dtype=bool)
    occ[20:30, 20:30] = True     # block at grid (20..30, 20..30)
    rotated = OccupancyMap(occ, 1.0, origin=(100.0, 50.0, math.pi / 2))
    v = ValidityChecker(rotated, 1.0)
    # grid point (25, 25) is world (100 - 25, 50 + 25)
    assert not v.valid([(75.0, 75.0)])[0]
    assert v.valid([(95.0, 55.0)])[0]
    assert not v.valid([(125.0, 75.0)])[0]   # off the rotated grid


@pytest.mark.parametrize("kwargs, match", [
    (dict(start_xy=(math.nan, 1.0)), "start position x must be finite"),
    (dict(goal_xy=(1.0, math.inf)), "goal position y must be finite"),
    (dict(start_yaw=math.nan), "start yaw must be finite"),
    (dict(start_speed=-0.1), "start speed must be >= 0"),
    (dict(start_speed=5.0), "exceeds v_max"),
    (dict(goal_radius=-1.0), "goal radius must be > 0"),
    (dict(goal_radius=0.0), "goal radius must be > 0"),
    (dict(goal_xy=(1.0,)), "goal position must be two numbers"),
])
def test_problem_definition_refuses_bad_input(ctx, kwargs, match):
    args = dict(start_xy=(10.0, 10.0), start_yaw=0.0, start_speed=0.0, goal_xy=(150.0, 110.0),
                goal_radius=10.0, limits=ctx.limits)
    args.update(kwargs)
    with pytest.raises(InvalidRequestError, match=match):
        ProblemDefinition.create(**args)


def test_termination_iterations_deadline_cancel():
    t = Termination(5).start()
    assert t.reason(4) is None and t.reason(5) is TerminationReason.ITERATIONS
    t = Termination(10**9, time_limit=0.05).start()
    deadline = time.monotonic() + 5.0
    while t.reason(1) is None and time.monotonic() < deadline:
        time.sleep(0.005)
    assert t.reason(1) is TerminationReason.DEADLINE
    cancel = threading.Event()
    t = Termination(10, cancel=cancel).start()
    assert t.reason(0) is None
    cancel.set()
    assert t.reason(0) is TerminationReason.CANCELED
    for bad in (0, -3, 2.5, True):
        with pytest.raises(InvalidRequestError, match="max_iterations"):
            Termination(bad)
    with pytest.raises(InvalidRequestError, match="time_limit"):
        Termination(10, time_limit=math.nan)


def test_eq12_cost_terms():
    w = CostWeights(omega1=0.5, omega2=2.0, omega3=0.1)
    # heading east, chord north-east: 45 degrees of deviation
    assert heading_deviation([0.0], [(0, 0)], [(1, 1)])[0] == pytest.approx(math.pi / 4)
    assert heading_deviation([0.0], [(0, 0)], [(-1, 0)])[0] == pytest.approx(math.pi)
    c = edge_cost([(0, 0)], [0.0], [(3, 4)], [7.0], w)[0]
    assert c == pytest.approx(0.5 * 5 + 2.0 * math.atan2(4, 3) + 0.1 * 7)
    total = path_cost([(0, 0, 0.0), (10, 0, 0.0), (10, 10, 0.0)], [10.0, 12.0], w)
    assert total == pytest.approx(0.5 * 20 + 2.0 * math.pi / 2 + 0.1 * 22)
    with pytest.raises(InvalidRequestError, match="omega2"):
        CostWeights(omega2=-1.0).validate()


def test_path_optimization_keeps_only_corner_vertices(ctx):
    # a staircase around the first island (x 40..55, y 20..70): the shortcut keeps few vertices
    pts = np.array([(10, 10), (20, 12), (30, 14), (38, 15), (50, 14), (60, 15), (62, 30), (64, 50),
                    (66, 75), (80, 80)], dtype=float)
    assert ctx.validity.polyline_valid(pts)
    keep = path_optimization(pts, ctx.validity.segment_valid)
    assert keep[0] == 0 and keep[-1] == len(pts) - 1
    assert len(keep) < len(pts)
    short = pts[keep]
    assert ctx.validity.polyline_valid(short)
    length = lambda p: float(np.hypot(*np.diff(p, axis=0).T).sum())  # noqa: E731
    assert length(short) < length(pts)
    # a straight free path collapses to its ends
    assert path_optimization(np.array([(10, 100.0), (20, 100.0), (30, 100.0)]), ctx.validity.segment_valid) == [0, 2]


def test_polyline_trajectory_is_timed_at_constant_speed():
    traj = Trajectory.from_polyline([(0, 0), (3, 4), (3, 10)], speed=0.5, start_heading=1.0)
    assert not traj.kinodynamic
    assert traj.length == pytest.approx(11.0)
    assert traj.duration == pytest.approx(22.0)
    s = traj.states_at([5.0, 16.0])
    np.testing.assert_allclose(s[0, :2], (1.5, 2.0))
    assert s[0, 2] == pytest.approx(math.atan2(4, 3)) and s[0, 3] == 0.5
    np.testing.assert_allclose(s[1, :2], (3.0, 7.0))
    times, _ = traj.sample(4.0)
    assert times[-1] == pytest.approx(22.0)


def test_tree_grows_past_its_capacity_and_reparent_shifts_the_subtree():
    from usv_core.planning.tree import KinoTree, Tree
    tree = Tree(2, (0.0, 0.0))
    for i in range(1, 8):                       # a chain 0-1-2-...-7, unit steps along x
        tree.add((float(i), 0.0), i - 1, float(i))
    assert tree.n == 8 and len(tree.cost) >= 8
    tree.add((3.0, 1.0), 0, 3.5)                # vertex 8 off the chain
    tree.reparent(4, 8, 4.0)                    # 4's cost 4.0 -> 4.0: no change
    np.testing.assert_array_equal(tree.cost[:8], np.arange(8.0))
    tree.reparent(4, 8, 3.6)                    # shortcut: 4..7 all drop by 0.4
    np.testing.assert_allclose(tree.cost[4:8], np.arange(4.0, 8.0) - 0.4)
    assert tree.path(7) == [0, 8, 4, 5, 6, 7]
    assert 4 not in tree.children[3] and 4 in tree.children[8]
    assert tree.nearest(3.1, 0.9) == 8
    idx, d2 = tree.near(2.0, 0.0, 1.01)
    assert sorted(idx.tolist()) == [1, 2, 3]
    kino = KinoTree(2, (0.0, 0.0, 0.5, 1.0))
    for i in range(1, 5):
        kino.add_state((float(i), 0.0, 0.1 * i, 1.0), i - 1, float(i), [0.0] * 6)
    np.testing.assert_allclose(kino.states([0, 4]), [[0, 0, 0.5, 1.0], [4, 0, 0.4, 1.0]])
