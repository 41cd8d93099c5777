"""The mission manager's logic (usv_core.mission_manager): the first plan, replanning on a fault
change and on a corridor exit with its switch announced ahead, one request at a time, a failed
plan answered by a stop reference, and the manager in the core loop on a chart (the new plan
respects the degraded vessel, checked independently)."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from usv_core.control.closed_loop import run_closed_loop
from usv_core.control.controller import ControllerConfig, TrackingController
from usv_core.faults import FaultKind, FaultState, Thruster, ThrusterFault
from usv_core.fault_schedule import FaultInjectorConfig
from usv_core.mission_manager import (Announce, LoopMission, MissionConfig, MissionErrorCode, MissionManager,
                                      MissionState, PlanOutcome, Publish, Request)
from usv_core.planning import PlannerSettings, PlanningContext
from usv_core.planning.kinodynamic_model import KinodynamicLimits, lead_in
from usv_core.planning.request import PlanRequestDefaults, sampled_path, solve_request
from usv_core.planning.vessel_limits import degraded_limits
from usv_core.plant import PlantSimulator
from usv_core.vessel import load_vessel_config

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "planning"))
from planning_checks import check_clearance, check_thrust, synthetic_map  # noqa: E402

VESSEL = load_vessel_config()
S = 1_000_000_000
HALF_LEFT = FaultState().with_fault(ThrusterFault(Thruster.LEFT, FaultKind.PROPORTIONAL, effectiveness=0.5))
CAP_RIGHT = FaultState().with_fault(ThrusterFault(Thruster.RIGHT, FaultKind.LIMITING, max_thrust=30.0))
HEALTHY_LIMITS = KinodynamicLimits.from_planning(VESSEL.planning)


def ok_outcome(n=5, speeds=None, limits=HEALTHY_LIMITS):
    pts = np.column_stack((np.arange(n) * 1.0, np.zeros(n)))
    return PlanOutcome(True, 0, "EXACT_SOLUTION", "", pts, np.arange(n) * 1.0,
                       np.ones(n) * 0.5 if speeds is None else np.asarray(speeds), np.zeros(n), limits, 0.2)


def failed(code=6, status="NO_SOLUTION"):
    return PlanOutcome(False, code, status, "no feasible path into the goal region")


def started(**config) -> tuple[MissionManager, list]:
    m = MissionManager(MissionConfig(goal=(100.0, 0.0), **config), VESSEL)
    return m, m.on_odometry(0, [0.0, 0.0, 0.1, 0.0, 0.0, 0.0])


def test_the_first_plan_is_asked_for_at_the_first_odometry_and_applies_at_once():
    m, actions = started()
    assert len(actions) == 1 and isinstance(actions[0], Request) and m.state is MissionState.PLANNING
    req = actions[0].request
    assert req.start == (0.0, 0.0, 0.1) and req.goal == (100.0, 0.0) and req.faults == FaultState()
    assert m.on_odometry(0, [0.0, 0.0, 0.1, 0.0, 0.0, 0.0]) == []      # the plant republishes: no second request
    out = m.on_plan_result(ok_outcome())
    assert len(out) == 1 and isinstance(out[0], Publish) and out[0].reference.switch_ns == 0
    assert m.state is MissionState.TRACKING and m.plans == 1 and m.planned_for == FaultState()


def test_a_fault_change_is_planned_from_the_odometry_at_its_activation_and_switches_after_the_delay():
    m, _ = started(replan_delay=1.0)
    m.on_plan_result(ok_outcome())
    actions = m.on_faults(50 * S, HALF_LEFT)
    assert actions == [Announce(51 * S, "fault change")]                 # announced at once
    assert m.on_odometry(49 * S, [40.0, 0.0, 0.0, 0.8, 0.0, 0.0]) == []   # not yet active
    actions = m.on_odometry(50 * S, [40.8, 0.2, 0.05, 0.82, 0.01, 0.02])
    assert len(actions) == 1 and isinstance(actions[0], Request) and m.state is MissionState.REPLANNING
    req = actions[0].request
    assert req.start == (40.8, 0.2, 0.05) and req.start_speed == 0.82 and req.start_yaw_rate == 0.02
    assert req.faults == HALF_LEFT
    # the plan's lead-in from 0.82 m/s down to the degraded v_max is not handed to the controller
    lim = degraded_limits(VESSEL, HALF_LEFT)
    out = m.on_plan_result(ok_outcome(6, speeds=[0.82, 0.78, lim.v_max, lim.v_max, 0.3, 0.0], limits=lim))
    ref = out[0].reference
    assert ref.switch_ns == 51 * S and len(ref.points) == 4 and ref.max_speed <= 1.0
    assert m.planned_for == HALF_LEFT and m.trigger == "fault change" and m.state is MissionState.TRACKING
    assert m.on_faults(50 * S, HALF_LEFT) == []                           # the same faults again: nothing


def test_a_trigger_while_planning_waits_its_turn():
    m, _ = started()
    m.on_plan_result(ok_outcome())
    m.on_faults(10 * S, HALF_LEFT)
    assert isinstance(m.on_odometry(10 * S, [8.0, 0.0, 0.0, 0.8, 0.0, 0.0])[0], Request)
    assert m.on_faults(11 * S, CAP_RIGHT) == [Announce(12 * S, "fault change")]   # no second request now
    assert m.on_odometry(11 * S, [8.8, 0.0, 0.0, 0.8, 0.0, 0.0]) == [] and m.busy
    out = m.on_plan_result(ok_outcome())
    assert [type(a) for a in out] == [Publish, Request] and out[1].request.faults == CAP_RIGHT
    assert out[1].request.start[0] == 8.8                              # from the odometry at its activation


def test_a_failed_plan_stops_the_vessel_at_the_switch_and_reports_the_code():
    m, _ = started(stop_distance=3.0)
    m.on_plan_result(ok_outcome())
    m.on_faults(10 * S, CAP_RIGHT)
    m.on_odometry(10 * S, [8.0, 0.0, 0.0, 0.8, 0.0, 0.0])
    assert m.on_plan_result(failed(12, "UNCONTROLLABLE")) == []        # the stop waits for the switch time
    st = m.status()
    assert st.state is MissionState.STOPPED and st.error is MissionErrorCode.PLAN_FAILED
    assert st.plan_error_code == 12 and "UNCONTROLLABLE" in st.message and st.failed_plans == 1
    assert m.on_odometry(10_500_000_000, [8.4, 0.0, 0.0, 0.8, 0.0, 0.0]) == []
    out = m.on_odometry(11 * S, [8.8, 0.1, math.pi / 2, 0.8, 0.0, 0.0])
    ref = out[0].reference
    assert ref.stop and ref.switch_ns == 11 * S
    np.testing.assert_allclose(ref.points, [[8.8, 0.1], [8.8, 3.1]], atol=1e-12)


def test_a_first_plan_that_fails_stops_at_once():
    m, _ = started()
    out = m.on_plan_result(PlanOutcome(False, 2, "unavailable", "no /plan_path", unavailable=True))
    assert out[0].reference.stop and out[0].reference.switch_ns == 0
    assert m.status().error is MissionErrorCode.PLANNER_UNAVAILABLE


def test_leaving_the_corridor_triggers_one_replan_from_that_step():
    m, _ = started(min_replan_interval=20.0, replan_delay=0.5)
    m.on_plan_result(ok_outcome())
    assert m.on_status(5 * S, 1.9, False) == []            # inside the 2 m corridor (hull.safety_margin)
    m.on_odometry(25 * S, [20.0, 2.3, 0.0, 0.8, 0.0, 0.0])
    actions = m.on_status(25 * S, 2.3, False)
    assert actions[0] == Announce(25_500_000_000, "corridor exit") and isinstance(actions[1], Request)
    assert actions[1].request.start[:2] == (20.0, 2.3)
    m.on_plan_result(ok_outcome())
    assert m.on_status(30 * S, 2.5, False) == []            # still outside, and within the interval
    assert m.on_status(31 * S, 0.5, False) == [] and m.on_status(40 * S, 2.5, False) == []  # interval
    assert m.on_status(46 * S, 0.1, False) == []
    m.on_odometry(47 * S, [40.0, 2.5, 0.0, 0.8, 0.0, 0.0])
    assert len(m.on_status(47 * S, 2.5, False)) == 2       # a new exit after the interval


def test_without_replanning_a_fault_changes_nothing():
    m, _ = started(replan=False)
    m.on_plan_result(ok_outcome())
    assert m.on_faults(10 * S, HALF_LEFT) == [] and m.on_status(20 * S, 5.0, False) == []
    assert m.state is MissionState.TRACKING


def test_no_replans_after_the_goal():
    m, _ = started()
    m.on_plan_result(ok_outcome())
    m.on_status(100 * S, 0.0, True)
    assert m.state is MissionState.GOAL_REACHED and m.on_faults(110 * S, HALF_LEFT) == []


def test_a_rejected_input_is_reported_and_nothing_waits():
    m, _ = started()
    m.on_plan_result(ok_outcome())
    m.on_rejected(MissionErrorCode.FAULT_REJECTED, "unknown thruster 7")
    st = m.status()
    assert st.error is MissionErrorCode.FAULT_REJECTED and st.state is MissionState.TRACKING and not m.busy


# --- in the core loop, planning on a chart ---------------------------------------------------------------
@pytest.fixture(scope="module")
def chart():
    return synthetic_map("blocks")


def test_the_mission_in_the_core_loop_replans_for_the_degraded_vessel(chart):
    ctx = PlanningContext(chart, VESSEL)
    settings, defaults = PlannerSettings(), PlanRequestDefaults()
    plans = []

    def plan(request):
        planned = solve_request(ctx, request, settings, defaults, VESSEL)
        plans.append((request, planned))
        r = planned.result
        if not r.solved:
            return PlanOutcome(False, -1, r.status.name, r.message)
        times, states = sampled_path(r, defaults)
        return PlanOutcome(True, 0, r.status.name, "", states[:, :2], times, states[:, 3], states[:, 4],
                           planned.limits, r.planning_time)

    manager = MissionManager(MissionConfig(goal=(150.0, 110.0), max_iterations=1500, seed=3, replan_delay=1.0),
                             VESSEL)
    mission = LoopMission(manager, plan)
    controller = TrackingController(VESSEL, ControllerConfig(mode="rbf_ftc"))
    plant = PlantSimulator(VESSEL, initial_state=(10.0, 10.0, 0.3, 0.0, 0.0, 0.0), occupancy=chart)
    injector = FaultInjectorConfig(schedule=("right limiting 30 t>=60",)).injector(VESSEL.thrusters)
    log = run_closed_loop(controller, plant, 120.0, injector=injector, mission=mission)
    assert [r.reason for r in log.references] == ["start", "fault change"]
    first, replan = log.references
    assert first.switch_ns == 0 and replan.switch_ns == int(61.5 * S)      # activation 60.5 s + 1 s
    request, planned = plans[1]
    assert request.faults == CAP_RIGHT and request.start_speed > 0.5
    k = int(round(60.5 / 0.1))                                              # planned from this step's odometry
    assert request.start[:2] == (log.state[k, 0], log.state[k, 1])
    traj = planned.result.trajectory
    lead = sum(p[0] for p in lead_in([*request.start, request.start_speed, request.start_yaw_rate], planned.limits))
    check_thrust(traj, VESSEL, (("right", "limiting", 30.0),), skip_until=lead)
    check_clearance(traj, chart, ctx.validity.required_clearance)
    assert replan.max_speed <= planned.limits.v_max + 1e-6
    after = log.state[int(round(75.0 / 0.1)):, 3]
    assert after.max() < planned.limits.v_max + 0.05                       # tracked at the degraded speed
    assert not any(c.in_collision for c in log.collisions)
