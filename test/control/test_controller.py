"""TrackingController: modes, the fault-tolerant strategy's effect, fallbacks, closed loop."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from usv_core.control.closed_loop import run_closed_loop
from usv_core.fault_schedule import FaultInjectorConfig
from usv_core.control.controller import (ControllerConfig, ControllerError, Fallback,
                                         TrackingController)
from usv_core.control.mpc import MPCConfig, MPCSolution
from usv_core.control.rbf import RBFConfig
from usv_core.control.reference import PolylinePath, ReferenceConfig, StraightLine
from usv_core.faults import FaultKind, FaultState, Thruster, ThrusterFault
from usv_core.metrics import path_errors, tracking_metrics
from usv_core.plant import PlantSimulator
from usv_core.vessel import load_vessel_config

VESSEL = load_vessel_config()
LINE = StraightLine([0.0, 0.0], 0.0)
ON_LINE = np.array([0.0, 0.0, 0.0, 0.8, 0.0, 0.0])
HALF_RIGHT = ThrusterFault(Thruster.RIGHT, FaultKind.PROPORTIONAL, effectiveness=0.5)
LIMIT_RIGHT = ThrusterFault(Thruster.RIGHT, FaultKind.LIMITING, max_thrust=50.0)


def injector(entry: str):
    """The fault injector of one schedule entry (the node's default activation delay)."""
    return FaultInjectorConfig(schedule=(entry,)).injector(VESSEL.thrusters)


def controller(mode: str, speed: float = 0.8) -> TrackingController:
    c = TrackingController(VESSEL, ControllerConfig(mode=mode, reference=ReferenceConfig(cruise_speed=speed)))
    c.set_path(LINE)
    return c


def steady_command(c: TrackingController, steps: int = 10) -> np.ndarray:
    """The command after a few warm-started steps on the same cruise state (t advancing)."""
    for k in range(steps):
        out = c.compute(0.1 * k, ON_LINE)
        assert out.ok, out.message
    return out.thrust


def test_proportional_fault_strategy_raises_the_commanded_right_thrust():
    healthy = steady_command(controller("rbf_ftc"))
    c = controller("rbf_ftc")
    c.set_faults(FaultState().with_fault(HALF_RIGHT))
    faulty = steady_command(c)
    # delivering the same right thrust at lambda = 0.5 takes about twice the command
    assert faulty[1] > 1.5 * healthy[1]
    assert faulty[1] * 0.5 == pytest.approx(faulty[0], rel=0.1)  # straight: delivered thrusts balance
    assert abs(faulty[0] - healthy[0]) < 5.0


@pytest.mark.parametrize("mode", ["traditional", "rbf"])
def test_without_the_strategy_the_fault_does_not_enter_the_optimisation(mode):
    c = controller(mode)
    healthy = steady_command(c)
    c = controller(mode)
    c.set_faults(FaultState().with_fault(HALF_RIGHT))
    np.testing.assert_allclose(steady_command(c), healthy, atol=1e-9)


def test_limiting_fault_strategy_never_commands_above_the_limit():
    """S4 at 1 m/s (where the 50 N limit binds: the real plant needs ~54 N per thruster)."""
    logs = {}
    for mode in ("traditional", "rbf_ftc"):
        plant = PlantSimulator(VESSEL, [0, 0.5, 0, 1.0, 0, 0])
        logs[mode] = run_closed_loop(controller(mode, speed=1.0), plant, 40.0,
                                     injector=injector("right limiting 50 x>=10"))
    for mode, log in logs.items():
        assert log.fault_time is not None
    after = logs["rbf_ftc"].t >= logs["rbf_ftc"].fault_time
    assert logs["rbf_ftc"].command[after, 1].max() <= 50.0 + 1e-6
    assert logs["rbf_ftc"].command[after, 1].max() > 49.0          # the bound is active
    assert logs["traditional"].command[:, 1].max() > 50.0           # without the strategy it is not
    assert all(o.ok for o in logs["rbf_ftc"].outputs)


def test_closed_loop_converges_to_the_line_and_holds_it_through_the_fault():
    """S3 shortened: start 5 m off the line, lambda = 0.5 on the right thruster at x = 40 m."""
    results = {}
    for mode in ("traditional", "rbf_ftc"):
        plant = PlantSimulator(VESSEL, [0, 5, 0, 0.5, 0, 0])  # with the paper's disturbance
        log = run_closed_loop(controller(mode), plant, 100.0,
                              injector=injector("right proportional 0.5 x>=40"))
        results[mode] = tracking_metrics(log.t, log.state[:, :2], log.state[:, 2], LINE,
                                         log.fault_time, before_start=25.0)
        assert all(o.ok for o in log.outputs)
    ftc, trad = results["rbf_ftc"], results["traditional"]
    assert ftc.rms_ct_before < 0.15 and ftc.max_ct_before < 0.3      # converged to the line
    assert ftc.max_ct_after < 0.3 and ftc.final_ct < 0.2              # and held it through the fault
    assert ftc.rms_ct_after < 0.5 * trad.rms_ct_after                 # the strategy's effect


def test_polyline_path_is_followed_round_a_corner_to_a_stop_at_its_end():
    path = PolylinePath([[0, 0], [30, 0], [30, 30]])
    c = TrackingController(VESSEL, ControllerConfig(mode="rbf_ftc"))
    c.set_path(path)
    log = run_closed_loop(c, PlantSimulator(VESSEL, [0, 0.5, 0, 0.5, 0, 0]), 120.0)
    ct, _, _ = path_errors(log.state[:, :2], log.state[:, 2], path)
    assert all(o.ok for o in log.outputs)
    assert np.max(np.abs(ct)) < 1.5                          # the 90 degree corner
    assert log.outputs[-1].goal_reached
    assert np.hypot(*(log.state[-1, :2] - [30, 30])) < 0.5    # stopped at the end
    assert abs(log.state[-1, 3]) < 0.05


def test_network_trains_only_in_the_rbf_modes():
    trad, rbf = controller("traditional"), controller("rbf")
    assert trad.network is None and not trad.mpc.with_network
    plant = PlantSimulator(VESSEL, ON_LINE)
    log = run_closed_loop(rbf, plant, 5.0)
    assert rbf.network.updates == len(log.t) - 1
    assert log.outputs[-1].nn_residual > 0.0


def test_network_trains_on_the_delivered_thrust_under_the_strategy():
    """Each transition is learned with the thrust delivered over it: the lam in force then (the
    fault announced after the first step does not rescale the first step's command)."""
    c = controller("rbf_ftc")
    first = c.compute(0.0, ON_LINE)
    c.set_faults(FaultState().with_fault(HALF_RIGHT))
    second = c.compute(0.1, ON_LINE + [0.08, 0.0, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(c.network.buffer[-1][0][3:], first.thrust)
    c.compute(0.2, ON_LINE + [0.16, 0.0, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(c.network.buffer[-1][0][3:], [second.thrust[0], 0.5 * second.thrust[1]])


def test_with_commanded_features_the_network_trains_on_the_command_under_the_strategy():
    c = TrackingController(VESSEL, ControllerConfig(mode="rbf_ftc", rbf=RBFConfig(thrust_feature="commanded")))
    c.set_path(LINE)
    c.compute(0.0, ON_LINE)
    c.set_faults(FaultState().with_fault(HALF_RIGHT))
    second = c.compute(0.1, ON_LINE + [0.08, 0.0, 0.0, 0.0, 0.0, 0.0])
    c.compute(0.2, ON_LINE + [0.16, 0.0, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(c.network.buffer[-1][0][3:], second.thrust)
    assert c.mpc.network.config.thrust_feature == "commanded"


def test_without_the_strategy_the_network_trains_on_the_commanded_thrust():
    c = controller("rbf")
    c.set_faults(FaultState().with_fault(HALF_RIGHT))   # rbf does not use what it is told
    first = c.compute(0.0, ON_LINE)
    c.compute(0.1, ON_LINE + [0.08, 0.0, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(c.network.buffer[-1][0][3:], first.thrust)


def test_no_path_and_invalid_states_give_zero_thrust_with_a_reason():
    c = TrackingController(VESSEL)
    out = c.compute(0.0, ON_LINE)
    assert not out.ok and out.fallback is Fallback.ZERO and "no reference" in out.message
    assert np.all(out.thrust == 0.0)
    c.set_path(LINE)
    for bad in ([0, 0, math.nan, 0.8, 0, 0], [0, 0, 0, math.inf, 0, 0], [1, 2, 3]):
        out = c.compute(0.1, bad)
        assert not out.ok and out.fallback is Fallback.ZERO and "invalid state" in out.message
    assert c.compute(0.2, ON_LINE).ok  # and it keeps working


BAD_INPUTS = {
    "nan": lambda c, t: c.compute(t, [0, 0, math.nan, 0.8, 0, 0]),
    "implausible": lambda c, t: c.compute(t, [0, 0, 0, 25.0, 0, 0]),
    "refused-message": lambda c, t: c.zero_output("odometry refused: frame 'odom' is not 'map'"),  # the node's
}


@pytest.mark.parametrize("bad", BAD_INPUTS, ids=list(BAD_INPUTS))
def test_a_bad_sample_resets_the_previous_step_no_training_across_it(bad):
    """The documented rule: after invalid odometry the next good step does not train the
    network on the transition across the bad sample (it starts a new one)."""
    c = controller("rbf")
    for k in range(5):
        assert c.compute(0.1 * k, ON_LINE + [0.08 * k, 0, 0, 0, 0, 0]).ok
    trained = len(c.network.buffer)
    weights = c.network.weights_flat().copy()
    assert not BAD_INPUTS[bad](c, 0.5).ok
    assert c.compute(0.6, ON_LINE + [0.5, 0.02, 0.0, 0.05, 0.01, 0.0]).ok
    assert len(c.network.buffer) == trained, "the step after the bad sample trained across it"
    np.testing.assert_array_equal(c.network.weights_flat(), weights)
    assert c.compute(0.7, ON_LINE + [0.58, 0.02, 0.0, 0.05, 0.01, 0.0]).ok
    assert len(c.network.buffer) == trained + 1          # from there on it trains again


@pytest.mark.parametrize("bad", BAD_INPUTS, ids=list(BAD_INPUTS))
def test_a_bad_sample_resets_the_previous_step_no_plan_from_before_it(bad):
    """...nor reuses a plan made before the bad sample when the solver fails right after it."""
    c = controller("traditional")
    assert c.compute(0.0, ON_LINE).ok
    assert not BAD_INPUTS[bad](c, 0.1).ok
    c.mpc.solve = lambda *a, **k: MPCSolution(ok=False, status="test failure", thrust=np.full(2, np.nan),
                                              inputs=np.full((20, 2), np.nan), states=np.full((21, 6), np.nan),
                                              cost=math.nan, solve_time=1e-3, iterations=1)
    out = c.compute(0.2, ON_LINE)
    assert out.fallback is Fallback.ZERO and np.all(out.thrust == 0.0), out.message
    assert "no usable previous plan" in out.message


def test_solver_failure_uses_the_shifted_plan_then_zero_thrust():
    c = controller("traditional")
    good = c.compute(0.0, ON_LINE)
    assert good.ok
    assert c._plan is not None  # noqa: SLF001
    inputs = c._plan.copy()  # noqa: SLF001
    failed = MPCSolution(ok=False, status="test failure", thrust=np.full(2, np.nan),
                         inputs=np.full((20, 2), np.nan), states=np.full((21, 6), np.nan),
                         cost=math.nan, solve_time=1e-3, iterations=1)
    c.mpc.solve = lambda *a, **k: failed
    n_fallback = c.config.max_fallback_steps
    for k in range(1, n_fallback + 1):
        out = c.compute(0.1 * k, ON_LINE)
        assert out.fallback is Fallback.SHIFTED and not out.ok and "test failure" in out.message
        np.testing.assert_allclose(out.thrust, inputs[k])
    out = c.compute(0.1 * (n_fallback + 1), ON_LINE)
    assert out.fallback is Fallback.ZERO and np.all(out.thrust == 0.0)


@pytest.mark.parametrize("change, match", [
    ({"mode": "pid"}, "mode"),
    ({"max_fallback_steps": 25}, "max_fallback_steps"),
    ({"rbf": RBFConfig(max_transition_dt=0.0)}, "rbf.max_transition_dt"),
    ({"mpc": MPCConfig(horizon=0)}, "mpc.horizon"),
])
def test_invalid_configuration_is_refused(change, match):
    with pytest.raises(ControllerError, match=match):
        dataclasses.replace(ControllerConfig(), **change).validate()


def test_a_replanned_path_is_a_clean_switch():
    """A new path replacing the tracked one mid-curve, continuing the route from the vessel's
    projection: the command changes across the switch no more than it does from step to step
    before it, and the MPC keeps its warm start (the first path started it afresh)."""
    s = np.linspace(0.0, 300.0, 601)
    curve = np.column_stack((s, 10.0 * np.sin(s / 40.0)))
    c = TrackingController(VESSEL, ControllerConfig(mode="rbf_ftc"))
    c.set_path(PolylinePath(curve))
    plant = PlantSimulator(VESSEL, initial_state=(0.0, 0.0, math.atan(0.25), 0.8, 0.0, 0.0))
    cmds = []
    for k in range(800):
        x = plant.state
        if k == 600:
            assert c.mpc.warm_started
            old = c._reference.path
            s_proj = old.project(x[:2]).s
            c.set_path(PolylinePath(np.vstack([old.point(np.array([s_proj]))[0], curve[old._s > s_proj]])))
            assert c.mpc.warm_started          # not reset
        out = c.compute(plant.time, x)
        assert out.ok, out.message
        cmds.append(out.thrust)
        plant.step(out.thrust, 0.1)
    step = np.abs(np.diff(np.array(cmds), axis=0)).max(axis=1)   # N, largest thruster change per step
    assert step[599] <= step[400:599].max()
    assert step[600:650].max() <= 1.5 * step[400:599].max()


def test_a_path_planned_slower_than_the_cruise_speed_is_tracked_at_its_speed():
    c = TrackingController(VESSEL, ControllerConfig(mode="rbf_ftc"))
    c.set_path(PolylinePath([(0.0, 0.0), (400.0, 0.0)], max_speed=0.5))
    log = run_closed_loop(c, PlantSimulator(VESSEL, initial_state=(0.0, 0.0, 0.0, 0.5, 0.0, 0.0)), 120.0)
    assert np.mean(log.state[300:, 3]) == pytest.approx(0.5, abs=0.02)


def dithering(dither: float, seed: int = 0, mode: str = "rbf") -> TrackingController:
    c = TrackingController(VESSEL, ControllerConfig(mode=mode, rbf=RBFConfig(dither=dither, dither_seed=seed)))
    c.set_path(LINE)
    return c


def test_dither_moves_the_differential_thrust_only_within_the_bounds_and_is_trained_on():
    """The dither keeps T_l + T_r (the surge force), keeps both thrusts within the strategy's
    bounds, is seeded, and the network learns the thrust sent, not the MPC's own answer."""
    c, again = dithering(5.0, seed=3), dithering(5.0, seed=3)
    plant = PlantSimulator(VESSEL, ON_LINE)
    sent, own = [], []
    for k in range(60):
        x = plant.state
        out = c.compute(0.1 * k, x)
        assert out.ok, out.message
        sent.append(out.thrust)
        own.append(c._last_mpc)
        np.testing.assert_array_equal(again.compute(0.1 * k, x).thrust, out.thrust)
        if k > 0:
            np.testing.assert_array_equal(c.network.buffer[-1][0][3:], sent[-2])
        plant.step(out.thrust, 0.1)
    sent, own = np.array(sent), np.array(own)
    np.testing.assert_allclose(sent.sum(1), own.sum(1), rtol=0, atol=1e-9)
    d = own[:, 0] - sent[:, 0]
    assert 3.0 < d.std() < 7.0
    lower, upper = c.strategy().lower, c.strategy().upper
    assert np.all(sent >= lower - 1e-9) and np.all(sent <= upper + 1e-9)


def test_dither_is_shrunk_to_the_bounds():
    c = dithering(50.0)
    lower, upper = np.array([-50.0, -50.0]), np.array([100.0, 100.0])
    for thrust in ([99.0, 99.0], [-49.0, 99.5], [100.0, -50.0], [30.0, 40.0]):
        for _ in range(50):
            out = c._dithered(np.array(thrust), lower, upper)
            assert out.sum() == pytest.approx(sum(thrust))
            assert np.all(out >= lower - 1e-12) and np.all(out <= upper + 1e-12)


def test_without_dither_the_seed_changes_nothing():
    a, b = dithering(0.0, seed=0), dithering(0.0, seed=99)
    plant_a, plant_b = PlantSimulator(VESSEL, ON_LINE), PlantSimulator(VESSEL, ON_LINE)
    log_a, log_b = run_closed_loop(a, plant_a, 5.0), run_closed_loop(b, plant_b, 5.0)
    np.testing.assert_array_equal(log_a.command, log_b.command)


def test_common_dither_moves_both_thrusts_alike_within_the_bounds():
    c = TrackingController(VESSEL, ControllerConfig(mode="rbf", rbf=RBFConfig(dither_common=50.0)))
    lower, upper = np.array([-50.0, -50.0]), np.array([100.0, 100.0])
    moved = []
    for thrust in ([99.0, 20.0], [-49.0, 99.5], [30.0, 40.0]):
        for _ in range(50):
            out = c._dithered(np.array(thrust), lower, upper)
            assert out[1] - out[0] == pytest.approx(thrust[1] - thrust[0])
            assert np.all(out >= lower - 1e-12) and np.all(out <= upper + 1e-12)
            moved.append(out[0] - thrust[0])
    assert np.std(moved) > 1.0


def test_time_tracking_starts_its_clock_over_when_the_controller_restarts():
    """tracking = time: a new run (sim time back to 0) starts the plan's clock at its first step
    again, so the reference is not left at a clock of the previous run."""
    c = TrackingController(VESSEL, ControllerConfig(mode="traditional",
                                                    reference=ReferenceConfig(tracking="time")))
    c.set_path(LINE)
    c.compute(100.0, ON_LINE)
    late = c.compute(150.0, ON_LINE)                 # the plan is 40 m ahead (0.8 m/s for 50 s)
    assert late.ok and late.progress == pytest.approx(0.0) and c._reference.plan_progress(150.0) == pytest.approx(40.0)
    assert late.lag == pytest.approx(40.0)           # the output says how far behind the clock
    c.restart()
    c.compute(0.0, ON_LINE)
    assert c._reference.plan_progress(0.0) == pytest.approx(0.0)
    assert c._reference.plan_progress(10.0) == pytest.approx(8.0)
