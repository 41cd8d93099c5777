"""Steering / TPBVP solver (SPEC §2): boundary conditions met, bounds exact, controls reproduce
the trajectory under an independent integrator, infeasible problems reported as such."""
from __future__ import annotations

import math

import numpy as np
import pytest

from planning_checks import _rk4
from usv_core.planning.kinodynamic_model import KinodynamicLimits, integrate_phase
from usv_core.planning.steering import SteeringFunction
from usv_core.planning.trajectory import Trajectory
from usv_core.vessel import load_vessel_config


@pytest.fixture(scope="module")
def limits():
    return KinodynamicLimits.from_planning(load_vessel_config().planning)


@pytest.fixture
def steering(limits):
    return SteeringFunction(limits)


def _random_problems(seed, n=60, speeds=(0.0, 0.4, 1.0)):
    rng = np.random.default_rng(seed)
    starts = np.column_stack((rng.uniform(-20, 20, n), rng.uniform(-20, 20, n),
                              rng.uniform(-math.pi, math.pi, n), rng.choice(speeds, n)))
    r = rng.uniform(12.0, 60.0, n)
    b = rng.uniform(-math.pi, math.pi, n)
    targets = starts[:, :2] + np.column_stack((r * np.cos(b), r * np.sin(b)))
    return rng, starts, targets


def _replay(start4, phases):
    """Integrate the phases with the test's own RK4 (not the library's closed forms)."""
    s = np.array([*start4, 0.0])
    for dur, u1, u2 in phases:
        s = _rk4(s, u1, u2, dur, h=0.002)
    return s


def _check_bounds(phases, limits):
    ph = np.array(phases)
    assert np.all(ph[:, 0] > 0)
    assert np.all((ph[:, 1] >= limits.a_min) & (ph[:, 1] <= limits.a_max))
    assert np.all((ph[:, 2] >= limits.alpha_min) & (ph[:, 2] <= limits.alpha_max))


def test_free_heading_edges_reach_the_target_within_bounds(steering, limits):
    _, starts, targets = _random_problems(1)
    edges = steering.connect(starts, targets)
    assert edges.ok.all()
    np.testing.assert_allclose(np.column_stack((edges.x1, edges.y1)), targets, atol=1e-6)
    assert np.all(edges.d2 == 0.0)
    for i in range(0, len(starts), 6):
        phases = steering.phases(edges, i)
        _check_bounds(phases, limits)
        assert sum(p[0] for p in phases) == pytest.approx(edges.duration[i], abs=1e-9)
        end = _replay(starts[i], phases)
        assert math.hypot(end[0] - targets[i, 0], end[1] - targets[i, 1]) < 1e-3
        assert abs(math.remainder(end[2] - edges.th1[i], 2 * math.pi)) < 1e-6
        assert end[3] == pytest.approx(edges.v1[i], abs=1e-9) and abs(end[4]) < 1e-9
        # the arrival heading points along the final straight: the target is dead ahead of it
        traj = Trajectory.from_phases([*starts[i], 0.0], [phases], limits.v_max, limits.w_max)
        v = traj.states_at(np.linspace(0, traj.duration, 400))[:, 3]
        assert v.min() >= 0.0 and v.max() <= limits.v_max


def test_full_state_edges_arrive_with_the_requested_heading_and_speed(steering, limits):
    rng, starts, targets = _random_problems(2, speeds=(0.5, 1.0))
    theta1 = rng.uniform(-math.pi, math.pi, len(starts))
    v1 = rng.choice([0.5, 1.0], len(starts))
    edges = steering.connect(starts, targets, target_theta=theta1, target_speed=v1, exact_speed=True)
    assert edges.ok.mean() > 0.9
    ok = edges.ok
    np.testing.assert_allclose(np.column_stack((edges.x1, edges.y1))[ok], targets[ok], atol=1e-6)
    assert np.all(np.abs(np.remainder(edges.th1 - theta1 + math.pi, 2 * math.pi) - math.pi)[ok] < 1e-9)
    np.testing.assert_array_equal(edges.v1[ok], v1[ok])
    for i in np.flatnonzero(ok)[::6]:
        phases = steering.phases(edges, i)
        _check_bounds(phases, limits)
        end = _replay(starts[i], phases)
        assert math.hypot(end[0] - targets[i, 0], end[1] - targets[i, 1]) < 1e-3
        assert abs(math.remainder(end[2] - theta1[i], 2 * math.pi)) < 1e-6
        assert end[3] == pytest.approx(v1[i], abs=1e-9)


def test_a_target_inside_the_turning_circle_is_infeasible_at_speed_but_not_at_rest(steering):
    # 2 m to port, abeam: the minimum turning radius at 1 m/s is v / w_max = 3.3 m
    starts = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]])
    edges = steering.connect(starts, np.array([[0.0, 2.0], [0.0, 2.0]]))
    assert not edges.ok[0]
    assert edges.ok[1] and edges.d1[1] == pytest.approx(math.pi / 2)   # turn on the spot, go


def test_stopping_needs_room_on_the_straight(steering, limits):
    stop = limits.v_max ** 2 / (2 * -limits.a_min)   # 1.67 m from 1 m/s at 0.3 m/s^2
    starts = np.array([[0.0, 0.0, 0.0, 1.0]] * 2)
    targets = np.array([[0.8 * stop, 0.0], [1.2 * stop, 0.0]])
    edges = steering.connect(starts, targets, target_speed=0.0, exact_speed=True)
    assert not edges.ok[0] and edges.ok[1]
    assert edges.v1[1] == 0.0


def test_short_straight_lowers_the_arrival_speed_unless_exact(steering, limits):
    start = np.array([[0.0, 0.0, 0.0, 0.0]])
    free = steering.connect(start, np.array([[1.0, 0.0]]))
    reach = math.sqrt(2 * limits.a_max * 1.0)
    assert free.ok[0] and free.v1[0] == pytest.approx(reach)
    exact = steering.connect(start, np.array([[1.0, 0.0]]), target_speed=1.0, exact_speed=True)
    assert not exact.ok[0]


def test_turn_shape_derivative_matches_finite_differences(steering):
    d = np.linspace(-2 * math.pi + 0.01, 2 * math.pi - 0.01, 801)
    d = d[np.abs(d) > 1e-3]
    dx, dy, ddx, ddy, _ = steering.turn_shape(d)
    h = 1e-6
    xp, yp, *_ = steering.turn_shape(d + h)
    xm, ym, *_ = steering.turn_shape(d - h)
    np.testing.assert_allclose((xp - xm) / (2 * h), ddx, atol=1e-5)
    np.testing.assert_allclose((yp - ym) / (2 * h), ddy, atol=1e-5)


def test_edge_points_lie_on_the_edge_and_are_dense(steering, limits):
    _, starts, targets = _random_problems(3, n=12)
    edges = steering.connect(starts, targets, target_theta=np.zeros(12), target_speed=1.0, exact_speed=True)
    idx = np.flatnonzero(edges.ok)
    sub = edges.take(idx)
    pts, owner = steering.edge_points(sub, 0.5)
    for k, i in enumerate(idx):
        traj = Trajectory.from_phases([*starts[i], 0.0], [steering.phases(edges, i)], limits.v_max, limits.w_max)
        dense = traj.states_at(np.linspace(0, traj.duration, 20000))[:, :2]
        mine = pts[owner == k]
        gaps = np.hypot(*np.diff(mine, axis=0).T)
        assert gaps.max() <= 0.5 + 1e-9
        dist = np.min(np.hypot(mine[:, None, 0] - dense[None, :, 0], mine[:, None, 1] - dense[None, :, 1]), axis=1)
        assert dist.max() < 0.05
        np.testing.assert_allclose(mine[0], starts[i, :2], atol=1e-9)
        np.testing.assert_allclose(mine[-1], targets[i], atol=1e-6)


def test_exact_phase_integration_matches_rk4():
    rng = np.random.default_rng(4)
    for _ in range(20):
        state = np.array([*rng.uniform(-5, 5, 2), rng.uniform(-3, 3), rng.uniform(0, 1), rng.uniform(-0.3, 0.3)])
        u2 = float(rng.choice([-0.2, 0.0, 0.2]))
        t = float(rng.uniform(0.1, 3.0))
        exact = integrate_phase(state, 0.0, u2, [t])[0]
        np.testing.assert_allclose(exact, _rk4(state, 0.0, u2, t, h=0.001), atol=1e-9)
    straight = np.array([1.0, 2.0, 0.5, 0.2, 0.0])
    np.testing.assert_allclose(integrate_phase(straight, 0.3, 0.0, [2.0])[0],
                               _rk4(straight, 0.3, 0.0, 2.0, h=0.001), atol=1e-9)
    with pytest.raises(ValueError, match="no closed form"):
        integrate_phase([0, 0, 0, 1.0, 0.1], 0.3, 0.0, [1.0])


def test_tpbvp_calls_are_counted(steering):
    _, starts, targets = _random_problems(5, n=7)
    steering.connect(starts, targets)
    steering.connect(starts[:3], targets[:3], target_theta=np.zeros(3))
    assert steering.calls == 10
