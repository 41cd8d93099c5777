"""PlantSimulator (core, no ROS): thrusters, faults, validation, time, collisions."""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from usv_core.dynamics import paper_disturbance
from usv_core.errors import ConfigError
from usv_core.faults import FaultKind, FaultState, Thruster, ThrusterFault
from usv_core.maps.occupancy import OccupancyMap
from usv_core.plant import CommandError, PlantSimulator
from usv_core.vessel import DEFAULT_VESSEL_CONFIG, load_vessel_config, vessel_config_from_dict

VESSEL = load_vessel_config()


def test_healthy_saturation_of_the_delivered_thrust():
    plant = PlantSimulator(VESSEL)
    res = plant.step([250.0, -80.0], 0.1)
    np.testing.assert_array_equal(res.commanded, [250.0, -80.0])
    np.testing.assert_array_equal(res.delivered, [VESSEL.thrusters.max_thrust, VESSEL.thrusters.min_thrust])


def test_proportional_fault_scales_the_faulty_thruster_and_turns_the_vessel_clockwise():
    plant = PlantSimulator(VESSEL, disturbance_enabled=False)
    plant.set_faults(FaultState().with_fault(ThrusterFault(Thruster.RIGHT, FaultKind.PROPORTIONAL, effectiveness=0.5)))
    for _ in range(50):
        res = plant.step([60.0, 60.0], 0.1)
    np.testing.assert_allclose(res.delivered, [60.0, 30.0])
    assert plant.state[5] < 0.0  # weaker right thruster: yaw to starboard (negative r, REP-103)


@pytest.mark.parametrize("command, delivered", [
    ([150.0, 150.0], [100.0, 50.0]),     # saturated at 100 N first, then halved: 50 N (not 75)
    ([-80.0, -80.0], [-50.0, -25.0]),    # saturated at -50 N first, then halved: -25 N (not -40)
    ([60.0, 60.0], [60.0, 30.0]),        # inside the healthy bounds: the order does not matter
])
def test_proportional_fault_acts_on_the_healthy_saturated_thrust(command, delivered):
    """Delivered = lambda * clip(command, healthy bounds) (SPEC §6): a proportional fault loses a
    fraction of what the thruster can deliver; commands beyond the healthy maximum show the order."""
    plant = PlantSimulator(VESSEL, disturbance_enabled=False)
    plant.set_faults(FaultState().with_fault(ThrusterFault(Thruster.RIGHT, FaultKind.PROPORTIONAL, effectiveness=0.5)))
    np.testing.assert_allclose(plant.step(command, 0.1).delivered, delivered)


def test_limiting_fault_caps_the_faulty_thruster():
    plant = PlantSimulator(VESSEL)
    plant.set_faults(FaultState().with_fault(ThrusterFault(Thruster.RIGHT, FaultKind.LIMITING, max_thrust=50.0)))
    res = plant.step([90.0, 90.0], 0.1)
    np.testing.assert_allclose(res.delivered, [90.0, 50.0])


@pytest.mark.parametrize("command", [[math.nan, 10.0], [10.0, math.inf], [-math.inf, 0.0], [1.0], "ab", None])
def test_bad_command_is_rejected_and_leaves_the_plant_untouched(command):
    plant = PlantSimulator(VESSEL, [1.0, 2.0, 0.1, 0.5, 0.0, 0.0])
    before, t = plant.state, plant.time_ns
    with pytest.raises(CommandError, match="thrust command"):
        plant.step(command, 0.1)
    np.testing.assert_array_equal(plant.state, before)
    assert plant.time_ns == t
    plant.step([10.0, 10.0], 0.1)  # and it keeps running
    assert plant.time_ns == t + 100_000_000


@pytest.mark.parametrize("kwargs, name", [
    (dict(initial_state=[0, 0, math.nan, 0, 0, 0]), "initial_state"),
    (dict(initial_state=[0, 0, 0]), "initial_state"),
    (dict(integration_rate=50.0), "integration_rate"),
    (dict(integration_rate=math.nan), "integration_rate"),
    (dict(start_time=-1.0), "start_time"),
])
def test_invalid_construction_names_the_parameter(kwargs, name):
    with pytest.raises(ConfigError, match=name):
        PlantSimulator(VESSEL, **kwargs)


@pytest.mark.parametrize("period", [0.0, -0.1, math.nan, math.inf])
def test_non_positive_or_nan_period_is_refused(period):
    plant = PlantSimulator(VESSEL)
    with pytest.raises(ConfigError, match="control_period"):
        plant.step([0.0, 0.0], period)


@pytest.mark.parametrize("key, value", [("m11", -1.0), ("m22", 0.0), ("m33", math.nan)])
def test_non_positive_or_nan_mass_in_the_vessel_config_is_refused(key, value):
    raw = yaml.safe_load(DEFAULT_VESSEL_CONFIG.read_text())
    raw["real_plant"][key] = value
    with pytest.raises(ConfigError, match=f"real_plant.{key}"):
        vessel_config_from_dict(raw)


def test_substeps_keep_at_least_the_integration_rate():
    plant = PlantSimulator(VESSEL, integration_rate=100.0)
    assert plant.substeps_for(0.1) == 10
    assert plant.substeps_for(0.105) == 11
    assert plant.substeps_for(0.001) == 1
    assert PlantSimulator(VESSEL, integration_rate=250.0).step([0, 0], 0.1).substeps == 25


def test_time_is_exact_in_nanoseconds():
    plant = PlantSimulator(VESSEL, start_time=2.5)
    for _ in range(1000):
        plant.step([0.0, 0.0], 0.1)
    assert plant.time_ns == 2_500_000_000 + 100_000_000_000


def test_disturbance_switch_and_reported_value():
    on = PlantSimulator(VESSEL, disturbance_enabled=True, start_time=4.0)
    off = PlantSimulator(VESSEL, disturbance_enabled=False, start_time=4.0)
    r_on, r_off = on.step([20.0, 20.0], 0.1), off.step([20.0, 20.0], 0.1)
    np.testing.assert_allclose(r_on.disturbance, paper_disturbance(4.0))
    np.testing.assert_array_equal(r_off.disturbance, [0.0, 0.0, 0.0])
    assert not np.allclose(on.state, off.state)


def test_same_inputs_give_identical_trajectories():
    a, b = PlantSimulator(VESSEL), PlantSimulator(VESSEL)
    rng = np.random.default_rng(7)
    for cmd in rng.uniform(-50, 100, size=(200, 2)):
        a.step(cmd, 0.1)
        b.step(cmd, 0.1)
    np.testing.assert_array_equal(a.state, b.state)


def _wall_map(walls_x: list[tuple[int, int]]) -> OccupancyMap:
    """100 m x 20 m at 0.5 m, free except vertical walls spanning x in [a, b) m."""
    occ = np.zeros((40, 200), dtype=bool)
    for a, b in walls_x:
        occ[:, int(a / 0.5):int(b / 0.5)] = True
    return OccupancyMap(occ, 0.5)


def test_collision_events_are_counted_once_per_contact():
    # straight run along y = 10 m from x = 2 m: through a wall at [20, 21) m and one at [40, 42) m
    plant = PlantSimulator(VESSEL, [2.0, 10.0, 0.0, 0.9, 0.0, 0.0], disturbance_enabled=False,
                           occupancy=_wall_map([(20, 21), (40, 42)]))
    radius = VESSEL.hull.radius
    first_hit_x = None
    reports = []
    for _ in range(700):
        x_before = plant.state[0]
        rep = plant.step([50.0, 50.0], 0.1).collision
        reports.append(rep)
        if rep.new_events and first_hit_x is None:
            first_hit_x = (x_before, plant.state[0])
    assert plant.state[0] > 50.0
    assert reports[-1].collision_count == 2 == plant.collision_count
    assert sum(r.new_events for r in reports) == 2
    # the first contact happens when the hull's front edge reaches the wall (within a cell)
    lo, hi = first_hit_x
    assert lo - 0.5 <= 20.0 - radius <= hi + 0.5
    assert min(r.clearance for r in reports) < 0.0
    assert not reports[-1].in_collision and reports[-1].clearance > 0.0


def test_the_map_border_counts_as_an_obstacle():
    plant = PlantSimulator(VESSEL, [1.5, 10.0, math.pi, 0.8, 0.0, 0.0], disturbance_enabled=False,
                           occupancy=_wall_map([]))
    rep = plant.step([50.0, 50.0], 1.0).collision
    assert rep.in_collision and rep.collision_count == 1 and rep.clearance < 0.0


def test_no_map_means_no_collision_report():
    plant = PlantSimulator(VESSEL)
    assert plant.step([0, 0], 0.1).collision is None and plant.collision_now() is None


def test_disturbance_amplitude_and_phase_factors_act_on_the_plant():
    """scale * tau_w(t + phase): scale 0 is the undisturbed plant; a phase shift of the
    disturbance's common period (2 pi / 0.1 s) changes nothing; another phase changes the motion."""
    def run(**kw):
        plant = PlantSimulator(VESSEL, [0.0, 0.0, 0.0, 0.5, 0.0, 0.0], **kw)
        for _ in range(50):
            plant.step([30.0, 30.0], 0.1)
        return plant.state
    off = run(disturbance_enabled=False)
    np.testing.assert_allclose(run(disturbance_scale=0.0), off, rtol=0, atol=1e-12)
    base = run()
    np.testing.assert_allclose(run(disturbance_phase=2 * math.pi / 0.1), base, rtol=0, atol=1e-9)
    assert np.abs(run(disturbance_phase=10.0) - base).max() > 1e-3
    assert np.abs(run(disturbance_scale=2.0) - base).max() > 1e-3
    assert np.abs(run(disturbance_scale=2.0)[3] - off[3]) > np.abs(base[3] - off[3])
