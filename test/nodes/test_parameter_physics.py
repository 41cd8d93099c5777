"""The parameter ranges that carry physical meaning, written down independently of the nodes
(from the paper, SPEC and what the quantity is), and each node checked against them: its declared
range lies inside the physical one, and a value just outside the physical range is refused at
start. (test_parameters.py derives its out-of-range cases from each node's own declared range, so
it enforces the declaration but cannot find a wrong one; this table can.)

Thruster faults are not node parameters but entries of the fault_injector's schedule: lambda in
[0, 1] and 0 < T_fault_max < the healthy maximum (100 N, SPEC §4) are checked there.
"""
from __future__ import annotations

import math

import pytest
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter

from conftest import free_domain
from usv_core.errors import UsvError

INF = math.inf
HEALTHY_MAX_THRUST = 100.0   # N, SPEC §4
V_MAX = 1.0                  # m/s, the planning model's top speed (SPEC §2)

#: (node, parameter, low, high, low_open, high_open, meaning). Open = the bound itself is excluded.
PHYSICAL = [
    ("plant_simulator", "control_period", 0.0, INF, True, True, "a period is > 0 s"),
    ("plant_simulator", "integration_rate", 100.0, INF, False, True, "RK4 at >= 100 Hz (the paper's disturbance is resolved)"),
    ("plant_simulator", "command_timeout", 0.0, INF, True, True, "a timeout is > 0 s"),
    ("plant_simulator", "odom_republish_period", 0.0, INF, True, True, "a period is > 0 s"),
    ("plant_simulator", "rate_factor", 0.0, INF, True, True, "sim time runs forwards"),
    ("plant_simulator", "max_sim_time", 0.0, INF, False, True, "a time >= 0 (0 = never)"),
    ("controller", "mpc.horizon", 1, INF, False, True, "at least one predicted step"),
    ("controller", "mpc.dt", 0.0, INF, True, True, "a prediction step is > 0 s"),
    ("controller", "reference.cruise_speed", 0.0, INF, True, True, "the vessel moves forwards"),
    ("controller", "mpc.look_ahead", 0.0, INF, True, True, "a LOS look-ahead distance is > 0 m"),
    ("controller", "reference.stop_decel", 0.0, INF, True, True, "a deceleration to stop is > 0 m/s^2"),
    ("controller", "reference.goal_radius", 0.0, INF, True, True, "a radius is > 0 m"),
    ("controller", "control_rate", 0.0, INF, True, True, "a rate is > 0 Hz"),
    ("controller", "odom_timeout", 0.0, INF, True, True, "a timeout is > 0 s"),
    ("controller", "rbf.forgetting", 0.0, 1.0, True, False, "an RLS forgetting factor is in (0, 1]"),
    ("controller", "rbf.width", 0.0, INF, True, True, "a Gaussian width is > 0"),
    ("controller", "rbf.num_centres", 1, INF, False, True, "at least one hidden unit"),
    ("controller", "mpc.weights.cross_track", 0.0, INF, False, True, "a cost weight is >= 0"),
    ("controller", "mpc.weights.thrust", 0.0, INF, False, True, "a cost weight is >= 0"),
    ("planner", "cruise_speed", 0.0, V_MAX, True, False, "0 < v <= v_max of the planning model"),
    ("planner", "default_goal_radius", 0.0, INF, True, True, "a goal region has a radius > 0 m"),
    ("planner", "goal_bias", 0.0, 1.0, False, False, "a probability"),
    ("planner", "omega1", 0.0, INF, False, True, "a cost weight (eq. 11) is >= 0"),
    ("planner", "omega2", 0.0, INF, False, True, "a cost weight (eq. 11) is >= 0"),
    ("planner", "omega3", 0.0, INF, False, True, "a cost weight (eq. 11) is >= 0"),
    ("planner", "default_time_limit", 0.0, INF, True, True, "a time budget is > 0 s"),
    ("planner", "check_step", 0.0, INF, True, True, "a collision-check step is > 0 m"),
    ("map_loader", "enc_resolution", 0.0, INF, True, True, "a cell is > 0 m"),
    ("plant_simulator", "disturbance_scale", 0.0, INF, False, True, "an amplitude factor is >= 0"),
    ("fault_injector", "activation_delay", 0.0, INF, False, True, "an effect comes after its decision"),
    ("recorder", "flush_period", 0.0, 0.2, True, False, "the crash-safety promise: <= 0.2 s lost"),
    ("recorder", "queue_depth", 1, INF, False, True, "a queue holds at least one message"),
]
IDS = [f"{node}.{name}" for node, name, *_ in PHYSICAL]
#: Documented sentinels at an open lower bound: accepted, meaning a default rather than the value.
SENTINELS = {("planner", "cruise_speed"): 0.0,     # = the vessel's v_max
             ("planner", "check_step"): 0.0}       # = half a map cell
#: Upper bounds that come from the vessel configuration: checked when the node starts (with the
#: default vessel here), not declarable as a fixed range.
FROM_VESSEL = {("planner", "cruise_speed")}


@pytest.fixture(scope="module")
def module_context():
    """One rclpy Context for the module's node builds, on a domain of its own."""
    import rclpy
    from rclpy.context import Context
    with free_domain() as did:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=did)
        yield ctx
        rclpy.try_shutdown(context=ctx)


def _build(node: str, ctx, tmp_path, overrides: dict):
    from usv_control_pkg.controller_node import ControllerNode
    from usv_planner_pkg.map_loader_node import MapLoaderNode
    from usv_planner_pkg.planner_node import PlannerNode
    from usv_sim_pkg.fault_injector_node import FaultInjectorNode
    from usv_sim_pkg.plant_simulator_node import PlantSimulatorNode
    from usv_sim_pkg.recorder_node import RecorderNode
    classes = {"map_loader": MapLoaderNode, "planner": PlannerNode, "controller": ControllerNode,
               "plant_simulator": PlantSimulatorNode, "fault_injector": FaultInjectorNode, "recorder": RecorderNode}
    base = {"map_loader": {"map_url": "", "publish_inflated": False},
            "recorder": {"output": str(tmp_path / "bag")}}.get(node, {})
    kwargs = {"on_finished": lambda: None} if node == "plant_simulator" else {}
    return classes[node](context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in {**base, **overrides}.items()],
                         **kwargs)


def _destroy(n):
    if type(n).__name__ == "RecorderNode":
        n.on_shutdown()
    n.destroy_node()


def _refused(node, ctx, tmp_path, overrides) -> bool:
    try:
        n = _build(node, ctx, tmp_path, overrides)
    except (ParameterException, UsvError, ValueError):
        return True
    _destroy(n)
    return False


@pytest.mark.parametrize("node, name, low, high, low_open, high_open, meaning", PHYSICAL, ids=IDS)
def test_declared_range_lies_inside_the_physical_one(module_context, tmp_path, node, name, low, high,
                                                     low_open, high_open, meaning):
    n = _build(node, module_context, tmp_path, {})
    try:
        desc = n.describe_parameter(name)
    finally:
        _destroy(n)
    r = (desc.integer_range or desc.floating_point_range)
    assert r, f"{node}.{name} declares no range ({meaning})"
    lo, hi = r[0].from_value, r[0].to_value
    if (node, name) in SENTINELS:
        assert lo >= SENTINELS[node, name], f"{node}.{name} allows {lo}: {meaning}"
    else:
        assert lo > low if low_open else lo >= low, f"{node}.{name} allows {lo}: {meaning}"
    if math.isfinite(high) and (node, name) not in FROM_VESSEL:
        assert hi < high if high_open else hi <= high, f"{node}.{name} allows {hi}: {meaning}"


def _just_outside(value: float, integer: bool, down: bool) -> float:
    if integer:
        return int(value) - 1 if down else int(value) + 1
    step = max(abs(value), 1.0) * 1e-6
    return value - step if down else value + step


@pytest.mark.parametrize("node, name, low, high, low_open, high_open, meaning", PHYSICAL, ids=IDS)
def test_a_value_outside_the_physical_range_is_refused_at_start(module_context, tmp_path, node, name, low, high,
                                                                low_open, high_open, meaning):
    integer = isinstance(low, int)
    sentinel = (node, name) in SENTINELS
    bad = [low if low_open and not sentinel else _just_outside(low, integer, down=True)]
    if math.isfinite(high):
        bad.append(high if high_open else _just_outside(high, integer, down=False))
    for value in bad:
        value = int(value) if integer else float(value)
        assert _refused(node, module_context, tmp_path, {name: value}), f"{node}.{name} = {value} accepted: {meaning}"


@pytest.mark.parametrize("entry, refused", [
    ("right proportional -0.01 t>=1", True), ("right proportional 1.01 t>=1", True),
    ("right proportional 0 t>=1", False), ("right proportional 1 t>=1", False),
    ("left limiting 0 t>=1", True), (f"left limiting {HEALTHY_MAX_THRUST} t>=1", True),
    (f"left limiting {HEALTHY_MAX_THRUST + 0.5} t>=1", True),
    ("left limiting 0.5 t>=1", False), (f"left limiting {HEALTHY_MAX_THRUST - 0.5} t>=1", False),
])
def test_fault_values_lambda_in_0_1_and_t_fault_max_below_the_healthy_maximum(module_context, tmp_path, entry, refused):
    """lambda in [0, 1] (a fraction of the thrust is delivered), 0 < T_fault_max < the healthy
    maximum (a limit that does not limit is no fault)."""
    assert _refused("fault_injector", module_context, tmp_path, {"schedule": [entry]}) is refused
