"""plant_simulator in-process: the lock-step protocol, bad commands, timeouts, faults, /map, realtime."""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rcl_interfaces.msg import Log
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header
from geometry_msgs.msg import WrenchStamped
from tf2_msgs.msg import TFMessage

from conftest import spin_until
from usv_common.geometry import time_to_ns
from usv_common.map_msgs import map_to_grid
from usv_common.qos import CLOCK, LATCHED, RELIABLE
from usv_core.errors import ConfigError
from usv_core.maps.occupancy import OccupancyMap
from usv_core.vessel import DEFAULT_VESSEL_CONFIG
from usv_interfaces.msg import CollisionStatus, FaultEstimatorStatus, FaultStatus, ThrusterCommand, ThrusterFault
from usv_sim_pkg.plant_simulator_node import PlantSimulatorNode
from nav_msgs.msg import OccupancyGrid

PERIOD_NS = 100_000_000


class Harness:
    """The plant plus a test node that sees every output and sends commands."""

    def __init__(self, ctx, **params):
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        self.finished = []
        self.plant = PlantSimulatorNode(context=ctx, parameter_overrides=overrides,
                                        on_finished=lambda: self.finished.append(True))
        self.node = Node("plant_test_peer", context=ctx)
        self.odom: list[Odometry] = []
        self.actual: list[ThrusterCommand] = []
        self.clock: list[int] = []
        self.collision: list[CollisionStatus] = []
        self.node.create_subscription(Odometry, "/usv/odom", self.odom.append, RELIABLE)
        self.node.create_subscription(ThrusterCommand, "/usv/thrust_actual", self.actual.append, RELIABLE)
        self.node.create_subscription(Clock, "/clock", lambda m: self.clock.append(time_to_ns(m.clock)), CLOCK)
        self.node.create_subscription(CollisionStatus, "/usv/collision", self.collision.append, RELIABLE)
        self.logs: list[str] = []   # the plant's /rosout lines
        self.node.create_subscription(Log, "/rosout", lambda m: m.name == self.plant.get_name() and
                                      self.logs.append(m.msg), RELIABLE)
        self.cmd_pub = self.node.create_publisher(ThrusterCommand, "/usv/thrust_cmd", RELIABLE)
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.plant)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout=10.0):
        return spin_until(self.executor, predicate, timeout)

    def command(self, stamp_ns: int, left: float, right: float):
        msg = ThrusterCommand()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        msg.left, msg.right = left, right
        self.cmd_pub.publish(msg)

    def stamps(self, msgs):
        return [time_to_ns(m.header.stamp) for m in msgs]

    def close(self):
        self.executor.shutdown()
        self.plant.destroy_node()
        self.node.destroy_node()


@pytest.fixture
def harness(ros_context, request):
    h = Harness(ros_context, **getattr(request, "param", {}))
    yield h
    h.close()


@pytest.mark.parametrize("harness", [dict(odom_republish_period=0.05, command_timeout=30.0)], indirect=True)
def test_lockstep_protocol(harness):
    h = harness
    # before any command: the odometry of t0 is republished
    assert h.spin_until(lambda: len(h.odom) >= 3)
    assert set(h.stamps(h.odom)) == {0}
    assert h.odom[0].header.frame_id == "map" and h.odom[0].child_frame_id == "base_link"
    h.odom.clear()
    # a stale command (wrong stamp) is ignored
    h.command(5 * PERIOD_NS, 80.0, 80.0)
    h.spin_until(lambda: False, timeout=0.3)
    assert h.plant.steps == 0
    # each command stamped t_k advances exactly one period
    for k in range(20):
        h.command(k * PERIOD_NS, 80.0, 80.0)
        assert h.spin_until(lambda: h.plant.steps == k + 1 and any(time_to_ns(o.header.stamp) == (k + 1) * PERIOD_NS
                                                                  for o in h.odom))
    assert h.spin_until(lambda: len(h.actual) == 20)
    assert h.stamps(h.actual) == [k * PERIOD_NS for k in range(20)]
    assert all(a.left == 80.0 and a.right == 80.0 for a in h.actual)
    odom_stamps = [s for s in h.stamps(h.odom) if s > 0]
    assert odom_stamps == [k * PERIOD_NS for k in range(1, 21)]  # no republication after the first command
    assert h.spin_until(lambda: 20 * PERIOD_NS in h.clock)
    assert h.clock == sorted(h.clock) and set(range(0, 21 * PERIOD_NS, PERIOD_NS)) == set(h.clock)
    last = h.odom[-1]
    assert last.twist.twist.linear.x > 0.3 and last.pose.pose.position.x > 0.2
    assert h.plant.timeouts == 0


@pytest.mark.parametrize("harness", [dict(wait_for_estimator=True, command_timeout=1.0)], indirect=True)
def test_with_wait_for_estimator_a_step_waits_for_the_estimators_status_of_its_time(harness):
    """After the first step the command of t_k is held until /fault_estimator/status stamped t_k
    arrives; a silent estimator delays a step by command_timeout at most (the command is kept)."""
    h = harness
    status_pub = h.node.create_publisher(FaultEstimatorStatus, "/fault_estimator/status", RELIABLE)

    def status(stamp_ns):
        msg = FaultEstimatorStatus()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        status_pub.publish(msg)

    assert h.spin_until(lambda: len(h.odom) >= 1)
    h.command(0, 50.0, 50.0)                      # t0: the estimator has heard nothing yet to wait for
    assert h.spin_until(lambda: h.plant.steps == 1)
    for k in range(1, 4):
        h.command(k * PERIOD_NS, 60.0 + k, 60.0)
        h.spin_until(lambda: False, timeout=0.2)
        assert h.plant.steps == k                  # held: no status of t_k yet
        status((k - 1) * PERIOD_NS)                # an older status does not release it
        h.spin_until(lambda: False, timeout=0.1)
        assert h.plant.steps == k
        status(k * PERIOD_NS)
        assert h.spin_until(lambda: h.plant.steps == k + 1)
    h.command(4 * PERIOD_NS, 70.0, 70.0)           # the estimator falls silent
    assert h.spin_until(lambda: h.plant.steps == 5, timeout=5.0)
    assert h.plant.peer_timeouts == {"estimator": 1} and h.plant.timeouts == 0
    assert h.spin_until(lambda: len(h.actual) == 5)
    assert [(a.left, a.right) for a in h.actual] == [(50.0, 50.0), (61.0, 60.0), (62.0, 60.0), (63.0, 60.0),
                                                     (70.0, 70.0)]


@pytest.mark.parametrize("harness", [dict(wait_for_estimator=True, wait_for_injector=True, command_timeout=1.0)],
                         indirect=True)
def test_with_both_peers_a_step_waits_for_the_injector_and_the_estimator(harness):
    """A held step goes on only once every peer has heard t_k; a silent injector is named and
    counted on its own."""
    h = harness
    status_pub = h.node.create_publisher(FaultEstimatorStatus, "/fault_estimator/status", RELIABLE)
    heard_pub = h.node.create_publisher(Header, "/fault_injector/heard", RELIABLE)

    def report(pub, msg, stamp_ns):
        header = msg if isinstance(msg, Header) else msg.header
        header.stamp.sec, header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        pub.publish(msg)

    assert h.spin_until(lambda: len(h.odom) >= 1 and heard_pub.get_subscription_count() > 0)
    h.command(0, 50.0, 50.0)
    assert h.spin_until(lambda: h.plant.steps == 1)
    h.command(PERIOD_NS, 60.0, 60.0)
    report(status_pub, FaultEstimatorStatus(), PERIOD_NS)   # the estimator has heard t_1, the injector not
    h.spin_until(lambda: False, timeout=0.3)
    assert h.plant.steps == 1
    report(heard_pub, Header(), PERIOD_NS)
    assert h.spin_until(lambda: h.plant.steps == 2)
    h.command(2 * PERIOD_NS, 70.0, 70.0)                   # now only the estimator reports
    report(status_pub, FaultEstimatorStatus(), 2 * PERIOD_NS)
    log_since = len(h.logs)
    assert h.spin_until(lambda: h.plant.steps == 3, timeout=5.0)
    assert h.plant.peer_timeouts == {"estimator": 0, "injector": 1} and h.plant.timeouts == 0
    assert h.spin_until(lambda: any("/fault_injector/heard" in m for m in h.logs[log_since:]))
    assert not any("/fault_estimator/status" in m for m in h.logs[log_since:])
    # no command and no injector report for t_3: a zero-thrust step that went on without the injector too
    report(status_pub, FaultEstimatorStatus(), 3 * PERIOD_NS)
    assert h.spin_until(lambda: h.plant.steps == 4, timeout=5.0)
    assert h.plant.peer_timeouts == {"estimator": 0, "injector": 2} and h.plant.timeouts == 1
    assert h.spin_until(lambda: any("no command or /fault_injector/heard for t = 0.30 s" in m for m in h.logs))


@pytest.mark.parametrize("harness", [dict(wait_for_injector=True, command_timeout=1.0)], indirect=True)
def test_a_peer_report_from_the_future_is_refused_and_the_plant_still_waits(harness):
    """A report stamped beyond the plant's time (another graph, a replay) would release every
    later step unheard: it is refused with a warning, and the next step still waits."""
    h = harness
    heard_pub = h.node.create_publisher(Header, "/fault_injector/heard", RELIABLE)

    def heard(stamp_ns):
        msg = Header()
        msg.stamp.sec, msg.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        heard_pub.publish(msg)

    assert h.spin_until(lambda: len(h.odom) >= 1 and heard_pub.get_subscription_count() > 0)
    h.command(0, 50.0, 50.0)
    assert h.spin_until(lambda: h.plant.steps == 1)
    heard(1000 * PERIOD_NS)
    assert h.spin_until(lambda: any("later than the plant's" in m for m in h.logs))
    h.command(PERIOD_NS, 60.0, 60.0)
    h.spin_until(lambda: False, timeout=0.3)
    assert h.plant.steps == 1                                # still held for the injector's t_1
    heard(PERIOD_NS)
    assert h.spin_until(lambda: h.plant.steps == 2)
    assert h.plant.peer_timeouts == {"injector": 0}


@pytest.mark.parametrize("harness", [dict(command_timeout=30.0)], indirect=True)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_command_is_rejected_with_zero_thrust_and_the_plant_keeps_running(harness, bad):
    h = harness
    assert h.spin_until(lambda: len(h.odom) >= 1)
    h.command(0, 50.0, 50.0)
    assert h.spin_until(lambda: h.plant.steps == 1)
    h.command(PERIOD_NS, bad, 50.0)
    assert h.spin_until(lambda: h.plant.steps == 2 and len(h.actual) == 2)
    assert h.plant.rejected_commands == 1
    assert (h.actual[1].left, h.actual[1].right) == (0.0, 0.0)
    h.command(2 * PERIOD_NS, 50.0, 50.0)  # and the next good command is applied
    assert h.spin_until(lambda: len(h.actual) == 3)
    assert (h.actual[2].left, h.actual[2].right) == (50.0, 50.0)
    assert all(math.isfinite(v) for o in h.odom for v in (o.pose.pose.position.x, o.twist.twist.linear.x))


@pytest.mark.parametrize("harness", [dict(command_timeout=0.1, max_sim_time=0.6)], indirect=True)
def test_a_silent_controller_never_hangs_the_plant(harness):
    h = harness
    assert h.spin_until(lambda: len(h.odom) >= 1)
    h.command(0, 100.0, 100.0)  # one command, then silence
    assert h.spin_until(lambda: bool(h.finished), timeout=10.0)
    assert h.plant.steps == 6 and h.plant.timeouts == 5
    assert h.spin_until(lambda: len(h.actual) == 6)
    assert [(a.left, a.right) for a in h.actual] == [(100.0, 100.0)] + [(0.0, 0.0)] * 5
    assert h.plant.plant.time_ns == 6 * PERIOD_NS


@pytest.mark.parametrize("harness", [dict(first_command_timeout=0.2, command_timeout=0.05, max_sim_time=0.3)],
                         indirect=True)
def test_first_command_timeout_starts_without_a_controller(harness):
    h = harness
    assert h.spin_until(lambda: bool(h.finished), timeout=10.0)
    assert h.plant.steps == 3


@pytest.mark.parametrize("harness", [dict(command_timeout=30.0, disturbance_enabled=False)], indirect=True)
def test_faults_on_usv_fault_shape_the_delivered_thrust(harness):
    h = harness
    fault_pub = h.node.create_publisher(FaultStatus, "/usv/fault", LATCHED)
    status = FaultStatus()
    status.faults = [ThrusterFault(thruster=ThrusterFault.RIGHT, kind=ThrusterFault.PROPORTIONAL, effectiveness=0.5),
                     ThrusterFault(thruster=ThrusterFault.LEFT, kind=ThrusterFault.LIMITING, max_thrust=40.0)]
    fault_pub.publish(status)  # stamp 0: from the next period on
    assert h.spin_until(lambda: h.plant.fault_input.timeline.pending and len(h.odom) >= 1)
    h.command(0, 90.0, 90.0)
    assert h.spin_until(lambda: len(h.actual) == 1)
    assert (h.actual[0].left, h.actual[0].right) == (40.0, 45.0)
    assert len(h.plant.plant.faults.faults) == 2
    # an invalid fault message is refused and the previous faults stay
    bad = FaultStatus()
    bad.faults = [ThrusterFault(thruster=ThrusterFault.RIGHT, kind=ThrusterFault.PROPORTIONAL, effectiveness=1.5)]
    fault_pub.publish(bad)
    h.spin_until(lambda: False, timeout=0.3)
    assert len(h.plant.fault_input.timeline.state_at(h.plant.plant.time_ns).faults) == 2
    # announced for a later period: healthy from t = 0.3 s, not before
    healthy = FaultStatus()
    healthy.header.stamp.nanosec = 3 * PERIOD_NS
    fault_pub.publish(healthy)
    assert h.spin_until(lambda: h.plant.fault_input.timeline.pending[-1][0] == 3 * PERIOD_NS)
    for k in (1, 2, 3):
        h.command(k * PERIOD_NS, 90.0, 90.0)
        assert h.spin_until(lambda: len(h.actual) == k + 1)
    assert [(a.left, a.right) for a in h.actual] == [(40.0, 45.0)] * 3 + [(90.0, 90.0)]


@pytest.mark.parametrize("harness", [dict(command_timeout=30.0, disturbance_enabled=False,
                                          initial_state=[5.0, 10.0, 0.0, 0.9, 0.0, 0.0])], indirect=True)
def test_collisions_against_the_map_are_reported(harness):
    h = harness
    occ = np.zeros((40, 80), dtype=bool)
    occ[:, 16:18] = True  # a wall at x in [8, 9) m, 0.5 m cells
    grid_pub = h.node.create_publisher(OccupancyGrid, "/map", LATCHED)
    grid_pub.publish(map_to_grid(OccupancyMap(occ, 0.5)))
    assert h.spin_until(lambda: h.plant.plant.occupancy is not None and len(h.odom) >= 1)
    k = 0
    while h.plant.plant.time < 8.0:
        h.command(k * PERIOD_NS, 50.0, 50.0)
        k += 1
        assert h.spin_until(lambda: h.plant.steps == k)
    assert h.spin_until(lambda: len(h.collision) == k)
    assert h.collision[0].clearance > 0 and not h.collision[0].in_collision
    assert any(c.in_collision for c in h.collision)
    assert h.collision[-1].collision_count == 1


@pytest.mark.parametrize("harness", [dict(odom_republish_period=0.05, command_timeout=30.0, wait_for_map=True)],
                         indirect=True)
def test_with_wait_for_map_the_first_step_waits_for_a_map(harness):
    h = harness
    assert h.spin_until(lambda: len(h.odom) >= 1)
    for _ in range(3):  # answers to the republished odometry of t = 0, all held back
        h.command(0, 80.0, 80.0)
        h.spin_until(lambda: False, timeout=0.1)
    assert h.plant.steps == 0 and any("waiting for a /map" in m for m in h.logs)
    grid_pub = h.node.create_publisher(OccupancyGrid, "/map", LATCHED)
    grid_pub.publish(map_to_grid(OccupancyMap(np.zeros((40, 80), dtype=bool), 0.5)))
    assert h.spin_until(lambda: h.plant.plant.occupancy is not None)
    h.command(0, 80.0, 80.0)  # the next answer to t = 0 is taken
    assert h.spin_until(lambda: h.plant.steps == 1)
    assert h.spin_until(lambda: len(h.collision) == 1)  # checked from the first step
    h.command(PERIOD_NS, 80.0, 80.0)
    assert h.spin_until(lambda: h.plant.steps == 2)


@pytest.mark.parametrize("harness", [dict(odom_republish_period=0.05, command_timeout=0.05, wait_for_map=True,
                                          first_command_timeout=0.3, max_sim_time=0.2)], indirect=True)
def test_first_command_timeout_starts_without_the_map_it_waits_for_and_says_so(harness):
    h = harness
    assert h.spin_until(lambda: len(h.odom) >= 1)
    h.command(0, 80.0, 80.0)   # held back: no map
    assert h.spin_until(lambda: h.plant.steps >= 1, timeout=5.0)
    assert h.spin_until(lambda: len(h.actual) >= 1) and (h.actual[0].left, h.actual[0].right) == (0.0, 0.0)
    assert h.spin_until(lambda: any("advancing with zero thrust, without a /map" in m for m in h.logs)), h.logs


@pytest.mark.parametrize("harness", [dict(odom_republish_period=0.05, command_timeout=30.0,
                                          wait_for_subscriber="plant_test_listener")], indirect=True)
def test_with_wait_for_subscriber_the_first_step_waits_until_that_node_hears_every_output(harness, ros_context):
    h = harness
    assert h.spin_until(lambda: len(h.odom) >= 1)
    h.command(0, 80.0, 80.0)
    h.spin_until(lambda: False, timeout=0.2)
    assert h.plant.steps == 0   # the harness's own node hears everything, but it is not the one named
    assert any("waiting for /clock: not subscribed" in m for m in h.logs)
    listener = Node("plant_test_listener", context=ros_context)
    heard = []
    for msg_type, topic, qos in ((Clock, "/clock", CLOCK), (Odometry, "/usv/odom", RELIABLE),
                                 (TFMessage, "/tf", RELIABLE), (ThrusterCommand, "/usv/thrust_actual", RELIABLE),
                                 (WrenchStamped, "/usv/disturbance", RELIABLE)):
        listener.create_subscription(msg_type, topic, heard.append, qos)
    h.executor.add_node(listener)
    h.spin_until(lambda: False, timeout=0.3)
    h.command(0, 80.0, 80.0)
    h.spin_until(lambda: False, timeout=0.2)
    assert h.plant.steps == 0 and any("/usv/collision: not subscribed" in m for m in h.logs)
    listener.create_subscription(CollisionStatus, "/usv/collision", heard.append, RELIABLE)
    for _ in range(50):  # the controller's answers to the republished odometry of t = 0
        h.command(0, 80.0, 80.0)
        if h.spin_until(lambda: h.plant.steps == 1, timeout=0.1):
            break
    assert h.plant.steps == 1
    h.command(PERIOD_NS, 80.0, 80.0)   # from then on every command steps, without a check
    assert h.spin_until(lambda: h.plant.steps == 2)
    h.executor.remove_node(listener)
    listener.destroy_node()


@pytest.mark.parametrize("harness", [dict(timing="realtime", rate_factor=10.0, command_timeout=5.0)], indirect=True)
def test_realtime_mode_advances_on_its_own_with_the_latest_command(harness):
    h = harness
    assert h.spin_until(lambda: len(h.odom) >= 1)
    h.command(0, 60.0, 60.0)  # realtime: the stamp does not matter
    assert h.spin_until(lambda: h.plant.steps >= 15, timeout=10.0)
    assert h.spin_until(lambda: any(a.left == 60.0 for a in h.actual))
    stamps = h.stamps(h.odom)
    assert stamps == sorted(stamps) and stamps[-1] >= 10 * PERIOD_NS


@pytest.mark.parametrize("params, name", [
    (dict(control_period=0.0), "control_period"),
    (dict(control_period=-0.1), "control_period"),
    (dict(control_period=math.nan), "control_period"),
    (dict(integration_rate=10.0), "integration_rate"),
    (dict(initial_state=[0.0, 0.0, math.nan, 0.0, 0.0, 0.0]), "initial_state"),
    (dict(initial_state=[0.0, 0.0]), "initial_state"),
    (dict(timing="fast"), "timing"),
    (dict(command_timeout=0.0), "command_timeout"),
])
def test_invalid_parameters_are_refused_at_start_naming_the_parameter(ros_context, params, name):
    with pytest.raises(Exception, match=name) as info:
        PlantSimulatorNode(context=ros_context,
                           parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    assert isinstance(info.value, (ValueError, ConfigError)) or "Parameter" in type(info.value).__name__


@pytest.mark.parametrize("key", ["m11", "m33"])
def test_non_positive_mass_in_the_vessel_file_is_refused(ros_context, tmp_path, key):
    raw = yaml.safe_load(DEFAULT_VESSEL_CONFIG.read_text())
    raw["real_plant"][key] = -5.0
    path = tmp_path / "vessel.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match=f"real_plant.{key}"):
        PlantSimulatorNode(context=ros_context, parameter_overrides=[Parameter("vessel_config", value=str(path))])
