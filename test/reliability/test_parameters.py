"""Parameters of every node, out of range at start and changed at run time.

At start: each declared parameter below / above its range, NaN, of the wrong type, not one of
its choices, of the wrong length, or naming something that does not exist, is refused while the
node is built with an exception that names it - one `run_node` turns into exit code 1 with the
message (test_ros2_run checks that path through `ros2 run`).
At run time (through the node's set_parameters service, as `ros2 param set` does): every
parameter of the stack is read-only, so a change is refused with rclpy's "read-only" reason and
the value stays; use_sim_time (declared by rclpy, so not read-only) is applied where the node
does not depend on a continuous clock and refused by the recorder and the controller.
The table comes from the nodes' own declarations (their config classes' fields, usv_core.params);
`test_the_table_lists_every_declared_parameter` fails when a node declares a parameter past them
or a descriptor disagrees with its field.
"""
from __future__ import annotations

import importlib
import math

import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import SetParameters
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from reliability_harness import module_context, spin_until  # noqa: F401
from usv_core.errors import UsvError
from usv_core.params import param_fields
from usv_core.recording.metadata import qos_dict
from usv_core.recording.writer import BagWriter

#: The node modules; each declares its parameters from its PARAMETERS ((config class, prefix), ...).
NODE_MODULES = {
    "map_loader": "usv_planner_pkg.map_loader_node", "planner": "usv_planner_pkg.planner_node",
    "controller": "usv_control_pkg.controller_node", "fault_estimator": "usv_control_pkg.fault_estimator_node",
    "plant_simulator": "usv_sim_pkg.plant_simulator_node",
    "fault_injector": "usv_sim_pkg.fault_injector_node", "recorder": "usv_sim_pkg.recorder_node",
    "bag_player": "usv_sim_pkg.bag_player_node", "foxglove_bridge": "usv_sim_pkg.foxglove_bridge_node",
    "mission_manager": "usv_planner_pkg.mission_manager_node",
}


def kind_of(p) -> str:
    """The test kind of a declared field: <type>[-range][-choice] or doubles:<length> (0 = any)."""
    s = p.spec
    if p.kind in ("float", "int"):
        return ("double" if p.kind == "float" else "int") + ("-range" if s.lo is not None or s.hi is not None else "")
    if p.kind == "str":
        return "str-choice" if s.choices else "str"
    if p.kind == "floats":
        return f"doubles:{s.length or 0}"
    return p.kind


def node_parameters(node: str) -> dict[str, str]:
    module = importlib.import_module(NODE_MODULES[node])
    return {p.name: kind_of(p) for cls, prefix in module.PARAMETERS for p in param_fields(cls, prefix)}


#: node -> parameter -> kind, from the nodes' own declarations (usv_core.params fields).
PARAMETERS = {node: node_parameters(node) for node in NODE_MODULES}
#: Start-time values that are well-typed but name something wrong: (node, parameter) -> (value, text).
SEMANTIC = {
    ("map_loader", "map_url"): ("/nonexistent/chart.yaml", "does not exist"),
    ("map_loader", "vessel_config"): ("/nonexistent/vessel.yaml", "vessel"),
    ("map_loader", "enc_window"): ([50.0, -150.0, 60.0], "enc_window"),
    ("planner", "vessel_config"): ("/nonexistent/vessel.yaml", "vessel"),
    ("planner", "cruise_speed"): (5.0, "cruise_speed"),
    ("controller", "vessel_config"): ("/nonexistent/vessel.yaml", "vessel"),
    ("controller", "max_fallback_steps"): (25, "max_fallback_steps"),
    ("controller", "rbf.feature_high"): ([-1.0, 0.4, 0.4, 100.0, 100.0], "feature_high"),
    ("controller", "rbf.centres"): ([0.5] * 7, "centres"),
    ("controller", "wait_for_subscriber"): ("record er", "wait_for_subscriber"),
    ("fault_estimator", "vessel_config"): ("/nonexistent/vessel.yaml", "vessel"),
    ("fault_estimator", "surge_frequencies"): ([0.5, -1.0], "surge_frequencies"),
    ("plant_simulator", "vessel_config"): ("/nonexistent/vessel.yaml", "vessel"),
    ("fault_injector", "vessel_config"): ("/nonexistent/vessel.yaml", "vessel"),
    ("fault_injector", "schedule"): (["left explode 1 t>=1"], "schedule[0]"),
    ("recorder", "output"): ("EXISTING_BAG", "refusing to overwrite"),
    ("recorder", "topics"): ([""], "topics"),
    ("bag_player", "bag"): ("", "'bag' is required"),
    ("bag_player", "topics"): (["/not-in-the-bag"], "/not-in-the-bag"),
    ("foxglove_bridge", "topics"): ([""], "topics"),
    ("mission_manager", "vessel_config"): ("/nonexistent/vessel.yaml", "vessel"),
}
#: Nodes that refuse a run-time change of use_sim_time (their clock must not switch mid-run).
CLOCK_FIXED = {"recorder", "controller", "foxglove_bridge"}
ROS_DECLARED = {"use_sim_time", "start_type_description_service"}


def _kinds(kind: str) -> list[str]:
    base = kind.split(":")[0]
    return {"double-range": ["below", "above", "nan", "type"], "int-range": ["below", "above", "type"],
            "bool": ["type"], "str": ["type"], "str-choice": ["choice", "type"], "strs": ["type"],
            "doubles": ["type", "nan"] + (["length"] if kind != "doubles:0" else [])}[base]


START_CASES = [(node, name, k) for node, params in PARAMETERS.items() for name, kind in params.items()
               for k in _kinds(kind)] + [(node, name, "semantic") for node, name in SEMANTIC]


# --- building the nodes ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("params")
    bag = root / "bag"
    with BagWriter(bag) as w:
        w.add_topic("/x", "std_msgs/msg/String", [qos_dict()])
        w.write("/x", 1, b"\x00\x01\x00\x00\x02\x00\x00\x00a\x00")
    existing = root / "existing"
    BagWriter(existing).close()
    return {"root": root, "bag": bag, "existing": existing, "n": [0]}


def build(node: str, ctx, files, overrides: dict):
    """Construct the node `node` with the base parameters it needs plus `overrides`."""
    from usv_control_pkg.controller_node import ControllerNode
    from usv_control_pkg.fault_estimator_node import FaultEstimatorNode
    from usv_planner_pkg.map_loader_node import MapLoaderNode
    from usv_planner_pkg.mission_manager_node import MissionManagerNode
    from usv_planner_pkg.planner_node import PlannerNode
    from usv_sim_pkg.bag_player_node import BagPlayerNode
    from usv_sim_pkg.fault_injector_node import FaultInjectorNode
    from usv_sim_pkg.foxglove_bridge_node import FoxgloveBridgeNode
    from usv_sim_pkg.plant_simulator_node import PlantSimulatorNode
    from usv_sim_pkg.recorder_node import RecorderNode
    files["n"][0] += 1
    base = {"map_loader": {"map_url": "", "publish_inflated": False},
            "recorder": {"output": str(files["root"] / f"rec{files['n'][0]}")},
            "bag_player": {"bag": str(files["bag"])},
            "foxglove_bridge": {"port": 0}}.get(node, {})  # any free port: tests run side by side
    classes = {"map_loader": MapLoaderNode, "planner": PlannerNode, "controller": ControllerNode,
               "fault_estimator": FaultEstimatorNode,
               "plant_simulator": PlantSimulatorNode, "fault_injector": FaultInjectorNode,
               "recorder": RecorderNode, "bag_player": BagPlayerNode, "foxglove_bridge": FoxgloveBridgeNode,
               "mission_manager": MissionManagerNode}
    params = []
    for name, value in {**base, **overrides}.items():
        if isinstance(value, list) and not value:
            params.append(Parameter(name, Parameter.Type.STRING_ARRAY, []))
        else:
            params.append(Parameter(name, value=value))
    kwargs = {"on_finished": lambda: None} if node in ("plant_simulator", "bag_player") else {}
    return classes[node](context=ctx, parameter_overrides=params, **kwargs)


def destroy(node):
    shutdown = getattr(node, "on_shutdown", None)
    if callable(shutdown) and type(node).__name__ in ("RecorderNode", "FoxgloveBridgeNode"):
        shutdown()
    node.destroy_node()


@pytest.fixture(scope="module")
def descriptors(module_context, files):
    """node -> {parameter: ParameterDescriptor} of a default-built instance."""
    out = {}
    for name in PARAMETERS:
        n = build(name, module_context, files, {})
        out[name] = {p: n.describe_parameter(p) for p in n._parameters}  # noqa: SLF001
        out[name]["__values__"] = {p: n._parameters[p].value for p in n._parameters}  # noqa: SLF001
        destroy(n)
    return out


def bad_value(kind_name: str, case: str, desc, default):
    """The value of a start case, from the parameter's kind and its declared range."""
    base, _, length = kind_name.partition(":")
    if case == "type":
        return "not-a-number" if base.startswith(("double", "int", "bool", "doubles")) else 3
    if case == "choice":
        return "bogus"
    if case == "nan":
        if base == "doubles":
            return [math.nan] + [0.0] * (max(int(length), 1) - 1)
        return math.nan
    if case == "length":
        return [0.5] * (int(length) + 1)
    if base.startswith("int"):
        r = desc.integer_range[0]
        return r.from_value - 1 if case == "below" else r.to_value + 1
    r = desc.floating_point_range[0]
    return (r.from_value - max(1.0, abs(r.from_value)) if case == "below"
            else r.to_value + max(1.0, abs(r.to_value)))


def test_the_table_lists_every_declared_parameter(descriptors):
    for node, params in PARAMETERS.items():
        declared = {p for p in descriptors[node] if p != "__values__"} - ROS_DECLARED
        assert declared == set(params), f"{node}: table differs from the declared parameters"
        for name, kind in params.items():
            d = descriptors[node][name]
            base = kind.split(":")[0]
            expected_type = {"double": ParameterType.PARAMETER_DOUBLE, "int": ParameterType.PARAMETER_INTEGER,
                             "bool": ParameterType.PARAMETER_BOOL, "str": ParameterType.PARAMETER_STRING,
                             "strs": ParameterType.PARAMETER_STRING_ARRAY,
                             "doubles": ParameterType.PARAMETER_DOUBLE_ARRAY}[base.split("-")[0]]
            assert d.type == expected_type, (node, name)
            assert bool(d.floating_point_range or d.integer_range) == base.endswith("-range"), (node, name)
            assert bool(d.additional_constraints) == base.endswith("-choice"), (node, name)
            assert d.description, f"{node}.{name} has no description"
            assert d.read_only, f"{node}.{name} is not read-only: its run-time change must be validated"


@pytest.mark.parametrize("node, name, case", START_CASES, ids=[f"{n}-{p}-{c}" for n, p, c in START_CASES])
def test_parameter_refused_at_start(module_context, files, descriptors, node, name, case):
    if case == "semantic":
        value, text = SEMANTIC[(node, name)]
        value = str(files["existing"]) if value == "EXISTING_BAG" else value
    else:
        value = bad_value(PARAMETERS[node][name], case, descriptors[node][name],
                          descriptors[node]["__values__"][name])
        text = name
    with pytest.raises((ParameterException, UsvError, ValueError)) as info:
        made = build(node, module_context, files, {name: value})
        destroy(made)
    assert text in str(info.value), f"{node} refused {name}={value!r} without naming it: {info.value}"


# --- run time ---------------------------------------------------------------------------------------------------
class Running:
    """One node at a time, built for the run-time cases of its parameters (in table order)."""

    def __init__(self, ctx, files):
        self.ctx, self.files = ctx, files
        self.name = self.node = None
        self.peer = Node("parameter_matrix_peer", context=ctx)
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.peer)

    def get(self, name: str):
        if name != self.name:
            self.drop()
            self.node, self.name = build(name, self.ctx, self.files, {}), name
            self.executor.add_node(self.node)
            self.client = self.peer.create_client(SetParameters, f"/{name}/set_parameters")
            assert self.client.wait_for_service(timeout_sec=10.0)
        return self.node

    def set(self, param: Parameter):
        """Set through the node's parameter service (as `ros2 param set`): (successful, reason)."""
        future = self.client.call_async(SetParameters.Request(parameters=[param.to_parameter_msg()]))
        assert spin_until(self.executor, future.done, 10.0)
        result = future.result().results[0]
        return result.successful, result.reason

    def drop(self):
        if self.node is not None:
            self.executor.remove_node(self.node)
            self.peer.destroy_client(self.client)
            destroy(self.node)
            self.node = self.name = None

    def close(self):
        self.drop()
        self.executor.shutdown()
        self.peer.destroy_node()


@pytest.fixture(scope="module")
def running(module_context, files):
    r = Running(module_context, files)
    yield r
    r.close()


RUN_CASES = [(node, name) for node, params in PARAMETERS.items() for name in params]


@pytest.mark.parametrize("node, name", RUN_CASES, ids=[f"{n}-{p}" for n, p in RUN_CASES])
def test_parameter_change_at_run_time_is_refused_with_a_reason(running, node, name):
    n = running.get(node)
    before = n._parameters[name].value  # noqa: SLF001
    kind = PARAMETERS[node][name]
    if before is None:   # declared by type and left unset (an empty list)
        param = Parameter(name, Parameter.Type.STRING_ARRAY if kind == "strs" else Parameter.Type.DOUBLE_ARRAY, [])
    else:
        param = Parameter(name, value=before)
    ok, reason = running.set(param)
    assert not ok and "read-only" in reason and name in reason, (ok, reason)
    if kind.endswith("-range"):          # out of its range: refused as well
        ok, reason = running.set(Parameter(name, value=math.nan if kind.startswith("double") else 10 ** 12))
        assert not ok and name in reason, (ok, reason)
    assert n._parameters[name].value == before  # noqa: SLF001


@pytest.mark.parametrize("node", list(PARAMETERS))
def test_parameter_use_sim_time_at_run_time(running, node):
    n = running.get(node)
    ok, reason = running.set(Parameter("use_sim_time", value=True))
    if node in CLOCK_FIXED:
        assert not ok and "use_sim_time cannot change at run time" in reason, reason
        assert not n.get_clock().ros_time_is_active
        assert running.set(Parameter("use_sim_time", value=False)) == (True, "")  # unchanged: accepted
    else:
        assert ok, reason
        assert n.get_clock().ros_time_is_active               # applied: the node clock follows /clock
        assert running.set(Parameter("use_sim_time", value=False))[0]
        assert not n.get_clock().ros_time_is_active
    ok, reason = running.set(Parameter("use_sim_time", value="yes"))
    assert not ok and reason                                  # wrong type: refused


@pytest.mark.parametrize("node", list(PARAMETERS))
def test_parameter_undeclared_at_run_time_is_refused(running, node):
    running.get(node)
    msg = ParameterMsg(name="no_such_parameter")
    msg.value.type, msg.value.double_value = ParameterType.PARAMETER_DOUBLE, 1.0
    future = running.client.call_async(SetParameters.Request(parameters=[msg]))
    assert spin_until(running.executor, future.done, 10.0)
    result = future.result().results[0]
    assert not result.successful and "undeclared parameter" in result.reason  # (rclpy's text omits the name)
