"""Planning for a degraded vessel: the limits derived from the vessel model and the faults
(usv_core.planning.vessel_limits), the steering with different bounds per turning direction, the
start's lead-in, and planned trajectories checked independently against the faulty thrusters."""
from __future__ import annotations

import math

import numpy as np
import pytest

from planning_checks import (_rk4, check_clearance, check_dynamics, check_goal, check_thrust, delivered_bounds,
                             required_thrust, synthetic_map)
from usv_core.faults import FaultKind, FaultState, Thruster, ThrusterFault
from usv_core.planning import (PlannerStatus, PlanningContext, PlanningError, ProblemDefinition, Termination,
                               make_planner)
from usv_core.planning.kinodynamic_model import KinodynamicLimits, lead_in
from usv_core.planning.steering import SteeringFunction
from usv_core.planning.trajectory import Trajectory
from usv_core.planning.vessel_limits import degraded_limits, derive_limits
from usv_core.vessel import load_vessel_config

VESSEL = load_vessel_config()
START, GOAL = (10.0, 10.0), (150.0, 110.0)


def faults(*entries) -> FaultState:
    """FaultState of (thruster, kind, value) entries ('left', 'proportional', 0.5)."""
    state = FaultState()
    for thruster, kind, value in entries:
        kind = FaultKind[kind.upper()]
        state = state.with_fault(ThrusterFault(Thruster[thruster.upper()], kind,
                                               effectiveness=value if kind is FaultKind.PROPORTIONAL else 1.0,
                                               max_thrust=value if kind is FaultKind.LIMITING else math.inf))
    return state


FAULTS = [(("left", "proportional", 0.5),), (("right", "limiting", 30.0),), (("left", "proportional", 0.05),),
          (("right", "limiting", 5.0),), (("left", "proportional", 0.5), ("right", "limiting", 40.0))]


def test_a_healthy_vessel_plans_with_the_vessel_files_limits():
    d = derive_limits(VESSEL)
    assert d.limits == KinodynamicLimits.from_planning(VESSEL.planning)
    assert (d.speed_scale, d.left_scale, d.right_scale) == (1.0, 1.0, 1.0) and d.limits.symmetric
    assert degraded_limits(VESSEL, FaultState(), 0.8) == KinodynamicLimits.from_planning(VESSEL.planning, 0.8)


@pytest.mark.parametrize("entries", FAULTS, ids=str)
def test_the_derived_limits_worst_manoeuvres_fit_the_delivered_thrust(entries):
    """Straight at v_max accelerating, and the peak of a turn each way at rest and at v_max: the
    thrust the nominal model needs (worked out here) is within the faulty thrusters' range."""
    lim = degraded_limits(VESSEL, faults(*entries))
    lo, hi = delivered_bounds(VESSEL, entries)
    p, arm = VESSEL.nominal_model, VESSEL.thrusters.arm

    def thrust(v, u1, w, u2):
        tau_u = p.m11 * u1 - (p.Xu + p.Xuu * v) * v
        tau_r = p.m33 * u2 - (p.Nr + p.Nrr * abs(w)) * w
        return np.array([0.5 * (tau_u - tau_r / arm), 0.5 * (tau_u + tau_r / arm)])

    cases = [thrust(lim.v_max, lim.a_max, 0.0, 0.0), thrust(0.0, lim.a_min, 0.0, 0.0)]
    for v in (0.0, lim.v_max):
        cases += [thrust(v, 0.0, lim.w_max, lim.alpha_max), thrust(v, 0.0, lim.w_min, lim.alpha_min),
                  thrust(v, 0.0, lim.w_max, lim.alpha_min), thrust(v, 0.0, lim.w_min, lim.alpha_max)]
    for t in cases:
        assert np.all(t >= lo - 1e-9) and np.all(t <= hi + 1e-9), (t, lo, hi)


def test_a_weaker_thruster_gives_lower_limits():
    prev = derive_limits(VESSEL).limits
    for lam in (0.75, 0.5, 0.25, 0.1, 0.05):
        lim = degraded_limits(VESSEL, faults(("left", "proportional", lam)))
        assert lim.v_max < prev.v_max and lim.a_max < prev.a_max
        assert lim.w_max <= prev.w_max and lim.w_min >= prev.w_min
        prev = lim


def test_losing_the_left_thruster_weakens_right_turns_most():
    lim = degraded_limits(VESSEL, faults(("left", "proportional", 0.05)))
    assert -lim.w_min < lim.w_max and -lim.alpha_min < lim.alpha_max and not lim.symmetric
    mirrored = degraded_limits(VESSEL, faults(("right", "proportional", 0.05)))
    assert mirrored.w_max == pytest.approx(-lim.w_min) and mirrored.alpha_min == pytest.approx(-lim.alpha_max)


@pytest.mark.parametrize("entries", [(("left", "proportional", 0.0),), (("right", "limiting", 1e-9),)], ids=str)
def test_a_dead_thruster_leaves_nothing_to_plan_with(entries):
    with pytest.raises(PlanningError) as info:
        derive_limits(VESSEL, faults(*entries))
    assert info.value.status is PlannerStatus.UNCONTROLLABLE
    assert "nothing to plan with" in str(info.value) and entries[0][0] in str(info.value)


def test_the_cruise_speed_is_capped_by_the_degraded_v_max():
    lim = degraded_limits(VESSEL, faults(("right", "limiting", 30.0)), cruise_speed=0.9)
    assert lim.cruise_speed == lim.v_max < 0.9


# --- steering with different bounds per turning direction -----------------------------------------
ASYMMETRIC = KinodynamicLimits(v_max=0.6, w_max=0.3, a_min=-0.2, a_max=0.15, alpha_min=-0.05, alpha_max=0.2,
                               cruise_speed=0.6, w_min=-0.1)


@pytest.mark.parametrize("full_state", [False, True])
def test_asymmetric_steering_meets_each_directions_bounds(full_state):
    steering = SteeringFunction(ASYMMETRIC)
    rng = np.random.default_rng(4)
    n = 60
    starts = np.column_stack((rng.uniform(-20, 20, n), rng.uniform(-20, 20, n), rng.uniform(-math.pi, math.pi, n),
                              rng.choice([0.0, 0.3, 0.6], n)))
    r, b = rng.uniform(15.0, 40.0, n), rng.uniform(-math.pi, math.pi, n)
    targets = starts[:, :2] + np.column_stack((r * np.cos(b), r * np.sin(b)))
    theta1 = rng.uniform(-math.pi, math.pi, n) if full_state else None
    edges = steering.connect(starts, targets, target_theta=theta1, target_speed=0.6 if full_state else None,
                             exact_speed=full_state)
    assert edges.ok.mean() > 0.8
    turns = {1.0: 0, -1.0: 0}
    for i in np.flatnonzero(edges.ok):
        phases = steering.phases(edges, i)
        ph = np.array(phases)
        assert np.all(ph[:, 1] >= ASYMMETRIC.a_min) and np.all(ph[:, 1] <= ASYMMETRIC.a_max)
        assert np.all(ph[:, 2] >= ASYMMETRIC.alpha_min) and np.all(ph[:, 2] <= ASYMMETRIC.alpha_max)
        traj = Trajectory.from_phases([*starts[i], 0.0], [phases], ASYMMETRIC.v_max, ASYMMETRIC.w_max,
                                      ASYMMETRIC.w_min)
        w = traj.states_at(np.linspace(0.0, traj.duration, 600))[:, 4]
        assert w.max() <= ASYMMETRIC.w_max + 1e-12 and w.min() >= ASYMMETRIC.w_min - 1e-12
        for d in (edges.d1[i], edges.d2[i]):
            if d != 0.0:
                turns[math.copysign(1.0, d)] += 1
        if i % 4 == 0:
            s = np.array([*starts[i], 0.0])
            for dur, u1, u2 in phases:       # the test's own integrator
                s = _rk4(s, u1, u2, dur, h=0.005)
            assert math.hypot(s[0] - targets[i, 0], s[1] - targets[i, 1]) < 1e-3
            assert abs(math.remainder(s[2] - edges.th1[i], 2 * math.pi)) < 1e-6 and abs(s[4]) < 1e-9
        assert sum(p[0] for p in phases) == pytest.approx(edges.duration[i], abs=1e-9)
        pts, _ = steering.edge_points(edges.take([i]), 0.5)
        np.testing.assert_allclose(pts[-1], [edges.x1[i], edges.y1[i]], atol=1e-6)
    assert turns[1.0] > 5 and turns[-1.0] > 5


def test_a_right_turn_ramps_up_at_alpha_min_and_down_at_alpha_max():
    steering = SteeringFunction(ASYMMETRIC)
    phases = steering._turn_phases(-1.0)
    assert phases[0][2] == ASYMMETRIC.alpha_min and phases[-1][2] == ASYMMETRIC.alpha_max
    assert phases[0][0] == pytest.approx(-ASYMMETRIC.w_min / -ASYMMETRIC.alpha_min)
    assert phases[-1][0] == pytest.approx(-ASYMMETRIC.w_min / ASYMMETRIC.alpha_max)
    assert sum(d for d, _, _ in phases) == pytest.approx(steering.turn_shape(-1.0)[4])


# --- the start's lead-in ----------------------------------------------------------------------------
def test_lead_in_brings_a_turning_fast_start_into_the_model():
    lim = degraded_limits(VESSEL, faults(("right", "limiting", 30.0)))
    phases = lead_in([0.0, 0.0, 0.0, 0.8, 0.1], lim)
    assert phases == [(pytest.approx(0.1 / -lim.alpha_min), 0.0, lim.alpha_min),
                      (pytest.approx((0.8 - lim.v_max) / -lim.a_min), lim.a_min, 0.0)]
    assert lead_in([0.0, 0.0, 0.0, lim.v_max, 0.0], lim) == []
    right = lead_in([0.0, 0.0, 0.0, 0.2, -0.1], lim)
    assert right == [(pytest.approx(0.1 / lim.alpha_max), 0.0, lim.alpha_max)]


# --- planned trajectories for a degraded vessel -------------------------------------------------------
@pytest.fixture(scope="module")
def ctx():
    return PlanningContext(synthetic_map("blocks"), VESSEL)


@pytest.mark.parametrize("name, entries", [("kino_rrt_star_smart", FAULTS[1]), ("kino_rrt_star_smart", FAULTS[2]),
                                           ("kino_rrt_star", FAULTS[1])], ids=str)
def test_a_degraded_plan_respects_the_faulty_thrusters(ctx, name, entries):
    lim = degraded_limits(VESSEL, faults(*entries))
    problem = ProblemDefinition.create(START, 0.3, 0.0, GOAL, 10.0, ctx.limits)
    result = make_planner(name, ctx, problem, seed=3, limits=lim).solve(Termination(1500))
    assert result.status is PlannerStatus.EXACT_SOLUTION, result.message
    traj = result.trajectory
    check_dynamics(traj, problem.start_state, lim)
    check_clearance(traj, ctx.map, ctx.validity.required_clearance)
    check_goal(traj, problem.goal, stop=True)
    check_thrust(traj, VESSEL, entries)
    assert traj.knot_states[:, 3].max() <= lim.v_max


def test_a_replan_from_a_fast_turning_vessel_starts_at_its_state(ctx):
    entries = FAULTS[1]
    lim = degraded_limits(VESSEL, faults(*entries))
    problem = ProblemDefinition.create(START, 0.3, 0.8, GOAL, 10.0, ctx.limits, start_yaw_rate=0.05)
    planner = make_planner("kino_rrt_star_smart", ctx, problem, seed=3, limits=lim)
    assert len(planner.lead_in) == 2 and planner.request is problem and planner.problem is not problem
    result = planner.solve(Termination(1500))
    assert result.status is PlannerStatus.EXACT_SOLUTION, result.message
    traj = result.trajectory
    np.testing.assert_allclose(traj.knot_states[0], [*START, 0.3, 0.8, 0.05], atol=1e-12)
    t_lead = sum(p[0] for p in planner.lead_in)
    check_dynamics(traj, problem.start_state, lim, bounds_from=t_lead)
    check_thrust(traj, VESSEL, entries, skip_until=t_lead)
    check_clearance(traj, ctx.map, ctx.validity.required_clearance)


def test_a_lead_in_into_an_obstacle_is_refused(ctx):
    lim = degraded_limits(VESSEL, faults(("right", "limiting", 5.0)))
    # heading straight at the first island (x 40..55 m, clearance 3 m) from 6 m before it, fast
    problem = ProblemDefinition.create((33.0, 40.0), 0.0, 1.0, GOAL, 10.0, ctx.limits)
    result = make_planner("kino_rrt_star_smart", ctx, problem, seed=3, limits=lim).solve(Termination(200))
    assert result.status is PlannerStatus.START_OCCUPIED and "lead-in" in result.message


def test_the_healthy_plan_is_infeasible_for_a_badly_degraded_vessel(ctx):
    """The check can fail: a healthy plan asks more of a 5 N-capped thruster than it delivers."""
    problem = ProblemDefinition.create(START, 0.3, 0.0, GOAL, 10.0, ctx.limits)
    traj = make_planner("kino_rrt_star_smart", ctx, problem, seed=3).solve(Termination(1500)).trajectory
    check_thrust(traj, VESSEL, ())
    with pytest.raises(AssertionError, match="beyond"):
        check_thrust(traj, VESSEL, (("right", "limiting", 5.0),))
    _, needed = required_thrust(traj, VESSEL)
    assert needed.max() > 5.0
