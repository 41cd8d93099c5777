"""The fault estimator in the core (no ROS): residual, fits, detection, isolation, estimation,
recovery, the calibration's freeze, the announcements and every bad input, on the real plant
(Table 2's real row, the paper's disturbance) driven open loop."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from usv_core.errors import ConfigError
from usv_core.fault_estimation import FaultEstimator, FaultEstimatorConfig
from usv_core.fault_estimation.monitor import fit_limiting, fit_proportional
from usv_core.fault_estimation.residual import generalised_force, thrust_force, thruster_deficits
from usv_core.faults import FaultKind, FaultState, Thruster, ThrusterFault
from usv_core.params import load_config
from usv_core.plant import PlantSimulator
from usv_core.vessel import load_vessel_config

VESSEL = load_vessel_config()
PERIOD_NS = 100_000_000
LEFT, RIGHT = Thruster.LEFT, Thruster.RIGHT


def commands(t: float) -> np.ndarray:
    """An open-loop command that keeps the vessel near 0.8 m/s and varies a few newtons."""
    return np.array([38.0 + 4.0 * math.sin(0.31 * t), 38.0 + 4.0 * math.sin(0.37 * t + 1.0)])


def drive(duration: float, faults=(), config=FaultEstimatorConfig(), command=commands, phase=0.0,
          disturbance=True):
    """Run the real plant open loop with `faults` [(from t s, FaultState)], the estimator hearing
    each odometry and command as the node does; (estimator, steps, announcements)."""
    plant = PlantSimulator(VESSEL, (0.0, 0.0, 0.0, 0.8, 0.0, 0.0), disturbance_enabled=disturbance,
                           disturbance_phase=phase)
    est = FaultEstimator(VESSEL, config)
    steps = []
    for _ in range(int(round(duration * 10))):
        t_ns = plant.time_ns
        due = [s for start, s in faults if start <= plant.time + 1e-9]
        plant.set_faults(due[-1] if due else FaultState())
        steps += est.on_odometry(t_ns, plant.state[3:])
        cmd = command(plant.time)
        steps += est.on_command(t_ns, cmd)
        plant.step(cmd, 0.1)
    steps += est.on_odometry(plant.time_ns, plant.state[3:])
    return est, steps, [s.announcement for s in steps if s.announcement is not None]


def fault(thruster, kind, value) -> FaultState:
    if kind is FaultKind.PROPORTIONAL:
        return FaultState().with_fault(ThrusterFault(thruster, kind, effectiveness=value))
    return FaultState().with_fault(ThrusterFault(thruster, kind, max_thrust=value))


# --- residual and fits -------------------------------------------------------------------------------
def test_the_inverse_dynamics_recovers_the_delivered_thrust_of_the_nominal_model():
    """On a plant that IS the nominal model, no disturbance: the residual of a healthy period is
    ~0, and a fault's deficit is read per thruster to a small fraction of a newton."""
    nominal = dataclasses.replace(VESSEL, real_plant=VESSEL.nominal_model)
    plant = PlantSimulator(nominal, (0, 0, 0, 0.7, 0.05, 0.02), disturbance_enabled=False)
    worst_healthy, worst_fault = 0.0, 0.0
    for k in range(200):
        if k == 100:
            plant.set_faults(fault(RIGHT, FaultKind.PROPORTIONAL, 0.5))
        nu0, cmd = plant.state[3:], commands(plant.time)
        res = plant.step(cmd, 0.1)
        e = generalised_force(nu0, res.state[3:], 0.1, VESSEL.nominal_model) - thrust_force(cmd, VESSEL.thrusters)
        deficit = thruster_deficits(e, VESSEL.thrusters)
        if k < 100:
            worst_healthy = max(worst_healthy, float(np.max(np.abs(deficit))))
        else:
            worst_fault = max(worst_fault, float(np.max(np.abs(deficit - (cmd - res.delivered)))))
    assert worst_healthy < 0.1 and worst_fault < 0.2, (worst_healthy, worst_fault)


def test_the_limiting_fit_finds_the_cap_and_the_proportional_fit_lambda():
    rng = np.random.default_rng(3)
    T = rng.uniform(10.0, 90.0, 300)
    y = np.minimum(T, 42.0) + rng.normal(0.0, 0.3, 300)
    lim = fit_limiting(T, y, 0.3, 100.0)
    assert lim.model.kind is FaultKind.LIMITING and lim.model.value == pytest.approx(42.0, abs=0.1)
    assert lim.binding == int(np.sum(T > lim.model.value))
    assert fit_proportional(T, y, 0.3).ssr > 10 * lim.ssr
    y = 0.35 * T + rng.normal(0.0, 0.3, 300)
    prop = fit_proportional(T, y, 0.3)
    assert prop.model.value == pytest.approx(0.35, abs=0.005) and prop.std < 0.001
    assert fit_limiting(T[T < 5.0], T[T < 5.0], 0.3, 100.0) is None            # nothing binds: no cap


# --- detection, isolation, estimation ---------------------------------------------------------------------
CASES = [(LEFT, FaultKind.PROPORTIONAL, 0.5), (RIGHT, FaultKind.PROPORTIONAL, 0.25),
         (RIGHT, FaultKind.PROPORTIONAL, 0.8), (LEFT, FaultKind.LIMITING, 30.0), (RIGHT, FaultKind.LIMITING, 20.0)]


@pytest.mark.parametrize("thruster, kind, value", CASES, ids=[f"{t.name}-{k.name}-{v:g}" for t, k, v in CASES])
def test_a_fault_is_detected_isolated_and_estimated(thruster, kind, value):
    est, steps, announcements = drive(75.0, [(50.0, fault(thruster, kind, value))], phase=13.0)
    first = announcements[0]
    assert 50.0 < first[0] * 1e-9 <= 50.0 + 3.0, f"announced for {first[0] * 1e-9} s"
    assert [f.thruster for f in first[1].faults] == [thruster]
    final = announcements[-1][1][thruster]
    assert final.kind is kind
    if kind is FaultKind.PROPORTIONAL:
        assert final.effectiveness == pytest.approx(value, abs=0.02)
    else:
        assert final.max_thrust == pytest.approx(value, abs=1.0)
    other = Thruster(1 - thruster)
    assert all(a[1][other] is None for a in announcements)
    last = steps[-1].thrusters[thruster]
    assert last.onset == pytest.approx(50.1, abs=0.15) and 0.9 < last.confidence <= 1.0


@pytest.mark.parametrize("phase, frequencies", [(0.0, True), (40.0, True), (17.0, False)])
def test_a_healthy_run_raises_no_alarm(phase, frequencies):
    config = FaultEstimatorConfig() if frequencies else FaultEstimatorConfig(surge_frequencies=(), yaw_frequencies=())
    est, steps, announcements = drive(200.0, config=config, phase=phase)
    assert announcements == []
    detecting = [s for s in steps if s.processed and s.detecting]
    assert len(detecting) > 1700
    worst = max(max(m.cusum_deficit, m.cusum_surplus) / m.threshold for s in detecting for m in s.thrusters)
    assert worst < (0.05 if frequencies else 0.8), worst
    if not frequencies:   # the disturbance stays in the residual: the drift rises with its noise
        assert max(m.drift for m in detecting[-1].thrusters) > est.config.cusum_drift


def test_a_cleared_proportional_fault_is_detected_as_a_recovery():
    f = fault(LEFT, FaultKind.PROPORTIONAL, 0.4)
    _, steps, announcements = drive(90.0, [(40.0, f), (60.0, FaultState())])
    before = [a for a in announcements if a[0] * 1e-9 <= 60.0]
    assert before[-1][1] == FaultState().with_fault(ThrusterFault(LEFT, FaultKind.PROPORTIONAL, effectiveness=0.4))
    healthy_again = [a for a in announcements if not a[1].faults]
    assert healthy_again and 60.0 < healthy_again[0][0] * 1e-9 <= 62.0
    assert announcements[-1][1] == FaultState()


def test_a_limiting_fault_cleared_below_its_cap_is_unobservable_and_held():
    """Once the command stays under the estimated cap (as the strategy keeps it), neither the cap
    nor its clearing shows: the estimate is held and the status says it is not observable."""
    def command(t):
        c = commands(t)
        return np.array([c[0], min(c[1], 24.0)]) if t >= 62.0 else c
    _, steps, announcements = drive(100.0, [(40.0, fault(RIGHT, FaultKind.LIMITING, 25.0)), (70.0, FaultState())],
                                    command=command)
    assert announcements[-1][1][RIGHT].kind is FaultKind.LIMITING
    assert announcements[-1][1][RIGHT].max_thrust == pytest.approx(25.0, abs=0.5)
    right = steps[-1].thrusters[RIGHT]
    assert right.model.kind is FaultKind.LIMITING and not right.max_thrust_observable


def test_the_calibration_is_frozen_while_a_fault_is_believed():
    est, steps, _ = drive(70.0, [(50.0, fault(RIGHT, FaultKind.PROPORTIONAL, 0.5))])
    learned = [s.calibrating for s in steps if s.processed]
    fault_steps = [s for s in steps if s.processed and s.t > 50.05]
    assert all(s.calibrating for s in steps if s.processed and s.t < 50.0)
    assert not any(s.calibrating for s in fault_steps)
    assert est.calibration.samples == sum(learned)


def test_announcements_carry_the_delay_the_grid_and_the_interval():
    config = FaultEstimatorConfig(announce_delay=0.3, min_announce_interval=2.0, effectiveness_resolution=0.05)
    f = fault(RIGHT, FaultKind.LIMITING, 30.0)
    _, steps, announcements = drive(70.0, [(50.0, f)], config=config)
    announced = [s for s in steps if s.announcement is not None]
    for s in announced:
        assert s.announcement[0] == s.t_ns + 300_000_000
    times = [a[0] for a in announcements]
    assert all(b - a >= 2_000_000_000 for a, b in zip(times, times[1:]))
    for _, state in announcements:
        for f in state.faults:
            value = f.effectiveness / 0.05 if f.kind is FaultKind.PROPORTIONAL else f.max_thrust / 0.5
            assert value == pytest.approx(round(value), abs=1e-9)


# --- inputs ---------------------------------------------------------------------------------------------------
def warmed():
    """An estimator with 30 s of healthy transitions behind it (decisions on); its last odometry
    is the one of 30.0 s (t_ns(0)), waiting for its command."""
    est, _, _ = drive(30.0)
    return est


def t_ns(k: int) -> int:
    return 30 * 1_000_000_000 + k * PERIOD_NS


NU = np.array([0.8, 0.0, 0.0])


BAD_INPUTS = [
    ("nan odometry", lambda e: e.on_odometry(t_ns(2), [math.nan, 0.0, 0.0]), "not three finite"),
    ("implausible odometry", lambda e: e.on_odometry(t_ns(2), [50.0, 0.0, 0.0]), "implausible |u|"),
    ("stamp going back", lambda e: e.on_odometry(t_ns(0) - PERIOD_NS, NU), "goes back"),
    ("gap", lambda e: e.on_odometry(t_ns(20), NU), "gap of 1.9"),
    ("nan command", lambda e: e.on_command(t_ns(2), [math.nan, 30.0]), "not two finite"),
    ("stale command", lambda e: e.on_command(t_ns(0) - 350_000_000, [30.0, 30.0]), "stale"),
]


@pytest.mark.parametrize("case, bad, reason", BAD_INPUTS, ids=[c for c, _, _ in BAD_INPUTS])
def test_a_bad_input_makes_no_decision_and_says_why(case, bad, reason):
    est = warmed()
    est.on_command(t_ns(0), [38.0, 38.0])
    assert est.on_odometry(t_ns(1), NU)[0].processed
    est.on_command(t_ns(1), [38.0, 38.0])
    held = est.estimate
    before = est.transitions
    steps = bad(est)
    assert len(steps) == 1 and not steps[0].processed and reason in steps[0].reason, steps
    assert steps[0].announcement is None and steps[0].estimate == held and est.transitions == before


def test_a_missing_command_is_reported_when_the_next_odometry_comes():
    est = warmed()
    est.on_command(t_ns(0), [38.0, 38.0])
    est.on_odometry(t_ns(1), NU)
    assert est.on_odometry(t_ns(2), NU) == []          # waiting for the command of t(1)
    steps = est.on_odometry(t_ns(3), NU)
    assert len(steps) == 1 and not steps[0].processed and "no /usv/thrust_cmd for t = 30.100 s" in steps[0].reason
    steps = est.on_command(t_ns(3), [38.0, 38.0])       # a later command: the one of t(2) will never come
    assert len(steps) == 1 and "no /usv/thrust_cmd for t = 30.200 s" in steps[0].reason
    steps = est.on_odometry(t_ns(4), NU)
    assert len(steps) == 1 and steps[0].processed        # the chain goes on


def test_no_transition_across_a_refused_odometry():
    est = warmed()
    est.on_command(t_ns(0), [38.0, 38.0])
    est.on_odometry(t_ns(1), NU)
    est.on_command(t_ns(1), [38.0, 38.0])
    est.on_odometry(t_ns(2), [math.nan] * 3)
    est.on_command(t_ns(2), [38.0, 38.0])
    before = est.transitions
    assert est.on_odometry(t_ns(3), NU) == [] and est.transitions == before


def test_republished_inputs_are_ignored_and_a_late_command_completes_its_transition():
    est = warmed()
    est.on_command(t_ns(0), [38.0, 38.0])
    est.on_odometry(t_ns(1), NU)
    assert est.on_odometry(t_ns(1), NU) == []           # the plant republishes until the first command
    assert est.on_odometry(t_ns(2), NU) == []           # the command of t(1) is not in yet
    steps = est.on_command(t_ns(1), [38.0, 38.0])        # ... arrives after the next odometry
    assert len(steps) == 1 and steps[0].processed and steps[0].t_ns == t_ns(2)
    assert est.on_command(t_ns(1), [38.0, 38.0]) == []  # the controller answers a republication again


def test_pairing_latest_takes_the_latest_command_at_or_before_the_period():
    est = FaultEstimator(VESSEL, FaultEstimatorConfig(pairing="latest"))
    est.on_command(t_ns(0) - 30_000_000, [38.0, 38.0])
    assert est.on_odometry(t_ns(0), NU) == []
    steps = est.on_odometry(t_ns(1), NU)
    assert len(steps) == 1 and steps[0].processed
    steps = est.on_odometry(t_ns(30), NU)                # 3 s later: gap
    assert "gap" in steps[0].reason
    est.on_odometry(t_ns(31), NU)
    steps = est.on_odometry(t_ns(32), NU)
    assert not steps[0].processed and "in force" in steps[0].reason   # the last command is 3.2 s old


@pytest.mark.parametrize("values, text", [
    ({"surge_frequencies": [0.5, -1.0]}, "surge_frequencies"),
    ({"yaw_frequencies": [0.0]}, "yaw_frequencies"),
    ({"pairing": "nearest"}, "pairing"),
    ({"warmup": -1.0}, "warmup"),
    ({"announce_delay": math.nan}, "announce_delay"),
])
def test_the_config_refuses_bad_values(values, text):
    with pytest.raises(ConfigError, match=text):
        load_config(FaultEstimatorConfig, values, ConfigError)
