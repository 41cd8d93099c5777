"""Reference generation: projection, errors, horizon, speed profile, goal."""
from __future__ import annotations

import math

import numpy as np
import pytest

from usv_core.control.reference import (PolylinePath, ReferenceConfig, ReferencePathError,
                                        ReferenceGenerator, StraightLine, wrap_angle)


def test_line_projection_sign_convention():
    line = StraightLine([0.0, 0.0], 0.0)
    left = line.project([10.0, 2.0])
    right = line.project([10.0, -3.0])
    assert left.s == pytest.approx(10.0) and left.cross_track == pytest.approx(2.0)
    assert right.cross_track == pytest.approx(-3.0)  # positive = left of the path (REP-103)
    diagonal = StraightLine.through([0, 0], [1, 1])
    p = diagonal.project([0.0, 2.0])
    assert p.s == pytest.approx(math.sqrt(2)) and p.cross_track == pytest.approx(math.sqrt(2))
    assert p.tangent == pytest.approx(math.pi / 4)


def test_polyline_projection_and_points():
    path = PolylinePath([[0, 0], [10, 0], [10, 10]])
    assert path.length == pytest.approx(20.0)
    p = path.project([12.0, 5.0])
    assert p.s == pytest.approx(15.0) and p.cross_track == pytest.approx(-2.0)
    assert p.tangent == pytest.approx(math.pi / 2)
    pts, tangents = path.point(np.array([5.0, 15.0, 25.0]))
    np.testing.assert_allclose(pts, [[5, 0], [10, 5], [10, 10]])
    np.testing.assert_allclose(tangents, [0.0, math.pi / 2, math.pi / 2])


def test_polyline_projection_follows_the_path_in_order():
    # A hairpin: the return leg passes 2 m from the outbound leg.
    path = PolylinePath([[0, 0], [50, 0], [50, 2], [0, 2]])
    assert path.project([10.0, 1.1], s_hint=5.0).s == pytest.approx(10.0)   # outbound leg, in order
    assert path.project([10.0, 1.1]).s == pytest.approx(92.0)               # nearest (no hint): return leg


def test_horizon_advances_at_the_cruise_speed_and_reports_errors():
    gen = ReferenceGenerator(StraightLine([0, 0], 0.0), ReferenceConfig(cruise_speed=0.8))
    ref = gen.horizon([3.0, 1.5, 0.2, 0.5, 0, 0], n_steps=20, dt=0.1)
    np.testing.assert_allclose(ref.xy[:, 0], 3.0 + 0.08 * np.arange(1, 21))
    np.testing.assert_allclose(ref.xy[:, 1], 0.0)
    np.testing.assert_allclose(ref.speed, 0.8)
    assert ref.cross_track == pytest.approx(1.5) and ref.heading_error == pytest.approx(0.2)
    assert ref.progress == pytest.approx(3.0) and not ref.goal_reached


def test_horizon_advances_no_faster_than_the_paths_top_speed():
    """A path planned for 0.5 m/s: the reference points advance at 0.5 m/s, as v_ref says."""
    gen = ReferenceGenerator(PolylinePath([[0, 0], [100, 0]], max_speed=0.5), ReferenceConfig(cruise_speed=0.8))
    ref = gen.horizon([3.0, 0.0, 0.0, 0.5, 0, 0], n_steps=20, dt=0.1)
    np.testing.assert_allclose(ref.xy[:, 0], 3.0 + 0.05 * np.arange(1, 21))
    np.testing.assert_allclose(ref.speed, 0.5)


def test_waypoints_are_a_fixed_polyline():
    cfg = ReferenceConfig(source="waypoints", waypoints=(0.0, 0.0, 80.0, 0.0, 80.0, 50.0)).validate()
    path = cfg.fixed_path()
    assert isinstance(path, PolylinePath) and path.length == pytest.approx(130.0)
    np.testing.assert_allclose(path.point(np.array([100.0]))[0], [[80.0, 20.0]])
    assert isinstance(ReferenceConfig(source="line").fixed_path(), StraightLine)
    with pytest.raises(ReferencePathError, match="no fixed path"):
        ReferenceConfig(source="path").fixed_path()


def test_time_tracking_follows_the_plans_clock_not_the_vessel():
    """tracking = time: the reference of step i is where the plan is at t + i dt; a vessel that
    has fallen behind the plan sees the reference ahead of it (lag > 0) at the plan's own speed."""
    path = PolylinePath.timed([[0, 0], [10, 0], [30, 0]], [0.0, 20.0, 40.0])   # 0.5 then 1.0 m/s
    assert path.max_speed == pytest.approx(1.0)
    gen = ReferenceGenerator(path, ReferenceConfig(tracking="time", cruise_speed=0.8))
    first = gen.horizon([0.0, 0.0, 0.0, 0.5, 0, 0], n_steps=10, dt=0.1, t=100.0)   # the clock starts
    np.testing.assert_allclose(first.xy[:, 0], 0.05 * np.arange(1, 11))
    np.testing.assert_allclose(first.speed, 0.5)
    assert first.lag == pytest.approx(0.0)
    late = gen.horizon([5.0, 1.0, 0.0, 0.5, 0, 0], n_steps=10, dt=0.1, t=125.0)     # plan at 15 m
    np.testing.assert_allclose(late.xy[:, 0], 15.0 + 0.1 * np.arange(1, 11))
    np.testing.assert_allclose(late.speed, 1.0)
    assert late.lag == pytest.approx(10.0) and late.progress == pytest.approx(5.0)
    assert late.cross_track == pytest.approx(1.0)
    end = gen.horizon([29.0, 0.0, 0.0, 0.5, 0, 0], n_steps=10, dt=0.1, t=200.0)     # the plan has ended
    np.testing.assert_allclose(end.xy[:, 0], 30.0)
    np.testing.assert_allclose(end.speed, 0.0)


def test_time_tracking_of_a_path_without_times_runs_at_the_cruise_speed():
    gen = ReferenceGenerator(StraightLine([0, 0], 0.0), ReferenceConfig(tracking="time", cruise_speed=0.8))
    gen.horizon([3.0, 0.0, 0.0, 0.5, 0, 0], 5, 0.1, t=10.0)
    ref = gen.horizon([4.0, 0.0, 0.0, 0.5, 0, 0], 5, 0.1, t=20.0)                  # plan at 3 + 8 m
    np.testing.assert_allclose(ref.xy[:, 0], 11.0 + 0.08 * np.arange(1, 6))
    assert ref.lag == pytest.approx(7.0)
    with pytest.raises(ReferencePathError, match="sim time"):
        ReferenceGenerator(StraightLine([0, 0], 0.0), ReferenceConfig(tracking="time")).horizon(
            [0.0, 0.0, 0.0, 0, 0, 0], 5, 0.1)


def test_a_plan_without_increasing_times_has_no_timing():
    path = PolylinePath.timed([[0, 0], [10, 0]], [0.0, 0.0])
    assert path.times is None and path.max_speed == math.inf
    with pytest.raises(ReferencePathError, match="increasing"):
        PolylinePath([[0, 0], [10, 0]], times=[1.0, 1.0])


def test_tangent_is_unwrapped_near_the_yaw():
    gen = ReferenceGenerator(StraightLine([0, 0], math.pi - 0.01))
    ref = gen.horizon([0.0, 0.0, -math.pi + 0.01, 0, 0, 0], 5, 0.1)
    assert np.all(np.abs(ref.tangent - (-math.pi + 0.01)) < 0.03)
    assert ref.heading_error == pytest.approx(0.02, abs=1e-9)


def test_speed_profile_stops_at_the_end_and_goal_is_reported():
    cfg = ReferenceConfig(cruise_speed=0.8, stop_decel=0.05, goal_radius=2.0)
    gen = ReferenceGenerator(PolylinePath([[0, 0], [30, 0]]), cfg)
    v = gen.speed_profile(np.array([0.0, 20.0, 29.0, 30.0, 31.0]))
    np.testing.assert_allclose(v, [0.8, 0.8, math.sqrt(0.1), 0.0, 0.0])
    far = gen.horizon([10.0, 0.5, 0, 0.8, 0, 0], 20, 0.1)
    assert not far.goal_reached
    near = gen.horizon([29.0, 0.5, 0, 0.1, 0, 0], 20, 0.1)
    assert near.goal_reached and np.all(near.xy[:, 0] <= 30.0)
    assert gen.horizon([27.0, 0.0, 0, 0, 0, 0], 20, 0.1).goal_reached  # latched


def test_wrap_angle_range():
    a = wrap_angle(np.array([math.pi, -math.pi, 3 * math.pi + 0.1, -0.1]))
    np.testing.assert_allclose(a, [-math.pi, -math.pi, -math.pi + 0.1, -0.1])


@pytest.mark.parametrize("make, match", [
    (lambda: StraightLine([0, math.nan], 0.0), "origin"),
    (lambda: StraightLine([0, 0], math.inf), "heading"),
    (lambda: StraightLine.through([1, 1], [1, 1]), "differ"),
    (lambda: PolylinePath([[0, 0]]), "two distinct"),
    (lambda: PolylinePath([[0, 0], [0, 0]]), "two distinct"),
    (lambda: PolylinePath([[0, 0], [1, math.nan]]), "finite"),
    (lambda: PolylinePath([0, 1, 2]), r"\(n, 2\)"),
    (lambda: ReferenceGenerator(StraightLine([0, 0], 0), ReferenceConfig(cruise_speed=0.0)), "cruise_speed"),
    (lambda: ReferenceGenerator(StraightLine([0, 0], 0), ReferenceConfig(stop_decel=0.0)), "stop_decel"),
    (lambda: ReferenceGenerator(StraightLine([0, 0], 0), ReferenceConfig(source="spline")), "source"),
    (lambda: ReferenceConfig(source="waypoints").validate(), "at least 4 values, got 0"),
    (lambda: ReferenceConfig(source="waypoints", waypoints=(0.0, 0.0, 1.0)).validate(), "even number"),
    (lambda: ReferenceConfig(source="waypoints", waypoints=(0.0, 0.0, 0.0, 0.0)).validate(), "two distinct"),
    (lambda: ReferenceConfig(source="waypoints", waypoints=(0.0, 0.0, 1.0, math.nan)).validate(),
     "waypoints"),
])
def test_invalid_references_are_refused(make, match):
    with pytest.raises(ReferencePathError, match=match):
        make()


def test_planned_top_speed_of_a_timed_path():
    from usv_core.control.reference import planned_top_speed
    pts = [(0.0, 0.0), (1.0, 0.0), (3.0, 0.0)]
    assert planned_top_speed(pts, [0.0, 2.0, 4.0]) == pytest.approx(1.0)
    assert planned_top_speed(pts, [0.0, 0.0, 0.0]) == math.inf      # no timing
    assert planned_top_speed(pts, [0.0, 2.0, 1.0]) == math.inf      # not increasing: no timing
    with pytest.raises(ReferencePathError, match="top speed"):
        PolylinePath(pts, max_speed=0.0)


def test_reference_switches_due_waiting_and_given_up():
    from usv_core.control.reference_switch import ReferenceSwitches
    sw = ReferenceSwitches()
    sw.announce(500, "fault change")
    assert sw.expects(500) and sw.waiting(400) is None and sw.waiting(500) == 500
    assert sw.due(600) == (False, None)
    sw.arrive(500, "path A")
    assert not sw.expects(500) and sw.waiting(600) is None
    assert sw.due(400) == (False, None) and sw.due(500) == (True, "path A") and sw.due(900) == (False, None)
    sw.announce(700)
    sw.announce(800, "corridor exit")
    sw.arrive(800, None)          # a path refused: no reference from 800 on
    assert sw.waiting(900) == 700
    assert sw.give_up(700) == "" and sw.waiting(900) is None
    assert sw.due(900) == (True, None)
