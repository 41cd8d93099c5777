"""fault_injector in-process: each invalid request gets its code; a position trigger
fires once, at the right place, and the plant (waiting for the injector) applies it."""
from __future__ import annotations

import math

import pytest
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Header

from conftest import spin_until
from usv_common.geometry import time_to_ns
from usv_common.qos import LATCHED, RELIABLE
from usv_core.errors import ConfigError
from usv_interfaces.msg import FaultStatus, ThrusterCommand, ThrusterFault
from usv_interfaces.srv import InjectFault
from usv_sim_pkg.fault_injector_node import FaultInjectorNode
from usv_sim_pkg.plant_simulator_node import PlantSimulatorNode

R = InjectFault.Response
F = ThrusterFault


class Graph:
    def __init__(self, ctx, schedule=(), with_plant=False):
        self.injector = FaultInjectorNode(context=ctx, parameter_overrides=[
            Parameter("schedule", Parameter.Type.STRING_ARRAY, list(schedule))] if schedule else [])
        self.peer = Node("fault_test_peer", context=ctx)
        self.status: list[FaultStatus] = []
        self.peer.create_subscription(FaultStatus, "/usv/fault", self.status.append, LATCHED)
        self.client = self.peer.create_client(InjectFault, "/inject_fault")
        self.executor = SingleThreadedExecutor(context=ctx)
        self.nodes = [self.injector, self.peer]
        self.plant = None
        if with_plant:
            self.plant = PlantSimulatorNode(context=ctx, parameter_overrides=[
                Parameter("disturbance_enabled", value=False), Parameter("command_timeout", value=30.0),
                Parameter("initial_state", value=[0.0, 5.0, 0.0, 0.5, 0.0, 0.0]),
                Parameter("wait_for_injector", value=True)])
            self.nodes.append(self.plant)
        for n in self.nodes:
            self.executor.add_node(n)

    def call(self, fault=None, clear_all=False) -> InjectFault.Response:
        assert self.client.wait_for_service(timeout_sec=10.0)
        req = InjectFault.Request(fault=fault or F(), clear_all=clear_all)
        future = self.client.call_async(req)
        self.executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.done()
        return future.result()

    def close(self):
        self.executor.shutdown()
        for n in self.nodes:
            n.destroy_node()


@pytest.fixture
def graph(ros_context):
    g = Graph(ros_context)
    yield g
    g.close()


@pytest.mark.parametrize("fault, code, word", [
    (F(thruster=2, kind=F.PROPORTIONAL, effectiveness=0.5), R.INVALID_THRUSTER, "thruster"),
    (F(thruster=255, kind=F.NONE), R.INVALID_THRUSTER, "thruster"),
    (F(thruster=F.RIGHT, kind=3, effectiveness=0.5), R.INVALID_KIND, "kind"),
    (F(thruster=F.RIGHT, kind=F.PROPORTIONAL, effectiveness=1.01), R.INVALID_EFFECTIVENESS, "lambda"),
    (F(thruster=F.RIGHT, kind=F.PROPORTIONAL, effectiveness=-0.5), R.INVALID_EFFECTIVENESS, "lambda"),
    (F(thruster=F.LEFT, kind=F.PROPORTIONAL, effectiveness=math.nan), R.INVALID_EFFECTIVENESS, "lambda"),
    (F(thruster=F.RIGHT, kind=F.LIMITING, max_thrust=0.0), R.INVALID_MAX_THRUST, "max_thrust"),
    (F(thruster=F.RIGHT, kind=F.LIMITING, max_thrust=100.0), R.INVALID_MAX_THRUST, "max_thrust"),
    (F(thruster=F.RIGHT, kind=F.LIMITING, max_thrust=-20.0), R.INVALID_MAX_THRUST, "max_thrust"),
    (F(thruster=F.LEFT, kind=F.LIMITING, max_thrust=math.inf), R.INVALID_MAX_THRUST, "max_thrust"),
])
def test_each_invalid_request_gets_its_code(graph, fault, code, word):
    resp = graph.call(fault)
    assert resp.error_code == code
    assert word in resp.error_msg
    assert graph.injector.injector.state.faults == []  # nothing changed
    assert len(graph.injector.published) == 1        # only the healthy status at start


def test_injection_clearing_and_publication_on_change(graph):
    assert spin_until(graph.executor, lambda: len(graph.status) == 1)
    assert graph.status[0].faults == []  # healthy, once at start
    resp = graph.call(F(thruster=F.RIGHT, kind=F.PROPORTIONAL, effectiveness=0.5))
    assert (resp.error_code, resp.error_msg) == (R.SUCCESS, "")
    resp = graph.call(F(thruster=F.LEFT, kind=F.LIMITING, max_thrust=50.0))
    assert resp.error_code == R.SUCCESS
    assert spin_until(graph.executor, lambda: len(graph.status) == 3)
    faults = {(f.thruster, f.kind): f for f in graph.status[-1].faults}
    assert faults[(F.RIGHT, F.PROPORTIONAL)].effectiveness == 0.5
    assert faults[(F.LEFT, F.LIMITING)].max_thrust == 50.0
    # the same fault again: success, but no new publication
    assert graph.call(F(thruster=F.LEFT, kind=F.LIMITING, max_thrust=50.0)).error_code == R.SUCCESS
    assert graph.call(F(thruster=F.RIGHT, kind=F.NONE)).error_code == R.SUCCESS  # clear one
    assert spin_until(graph.executor, lambda: len(graph.status) == 4)
    assert [(f.thruster, f.kind) for f in graph.status[-1].faults] == [(F.LEFT, F.LIMITING)]
    assert graph.call(clear_all=True).error_code == R.SUCCESS
    assert spin_until(graph.executor, lambda: len(graph.status) == 5)
    assert graph.status[-1].faults == []
    assert len(graph.injector.published) == 5


def test_a_position_trigger_fires_once_at_the_right_place_and_the_plant_applies_it(ros_context):
    g = Graph(ros_context, schedule=["right proportional 0.5 x>=3"], with_plant=True)
    odom: dict[int, float] = {}
    actual: list[ThrusterCommand] = []
    heard: list[int] = []
    cmd_pub = g.peer.create_publisher(ThrusterCommand, "/usv/thrust_cmd", RELIABLE)
    g.peer.create_subscription(Header, "/fault_injector/heard", lambda m: heard.append(time_to_ns(m.stamp)), RELIABLE)

    def respond(msg: Odometry):
        odom[time_to_ns(msg.header.stamp)] = msg.pose.pose.position.x
        cmd = ThrusterCommand()
        cmd.header.stamp = msg.header.stamp
        cmd.left = cmd.right = 60.0
        cmd_pub.publish(cmd)

    g.peer.create_subscription(Odometry, "/usv/odom", respond, RELIABLE)
    g.peer.create_subscription(ThrusterCommand, "/usv/thrust_actual", actual.append, RELIABLE)
    try:
        assert spin_until(g.executor, lambda: g.plant.plant.time >= 8.0, timeout=60.0)
        assert spin_until(g.executor, lambda: len(g.status) == 2, timeout=5.0)
    finally:
        g.close()
    assert g.status[0].faults == []
    assert len(g.injector.published) == 2  # healthy at start, then exactly one change
    fault_msg = g.status[1]
    assert [(f.thruster, f.kind, f.effectiveness) for f in fault_msg.faults] == [(F.RIGHT, F.PROPORTIONAL, 0.5)]
    onset = time_to_ns(fault_msg.header.stamp)             # announced for decided + activation_delay
    decided = onset - 500_000_000
    stamps = sorted(odom)
    i = stamps.index(decided)
    assert odom[decided] >= 3.0 and odom[stamps[i - 1]] < 3.0  # decided at the first odometry past x = 3 m
    # the plant delivers half thrust on the right from exactly the announced period on
    first_half = min(time_to_ns(a.header.stamp) for a in actual if a.right == 30.0)
    assert first_half == onset
    assert all(a.right == 30.0 for a in actual if time_to_ns(a.header.stamp) > first_half)
    assert all(a.right == 60.0 for a in actual if time_to_ns(a.header.stamp) < onset)
    # the injector reported hearing every odometry; the plant, waiting for it, never stepped without
    assert set(heard) >= set(stamps) - {stamps[-1]} and g.plant.peer_timeouts == {"injector": 0}


@pytest.mark.parametrize("schedule, match", [
    (["right proportional 2 x>=75"], r"schedule\[0\].*effectiveness"),
    (["right proportional 0.5 x>=75", "left limiting 500 t>=3"], r"schedule\[1\].*max_thrust"),
    (["right sometimes"], r"schedule\[0\].*cannot parse"),
])
def test_a_bad_schedule_is_refused_at_start(ros_context, schedule, match):
    with pytest.raises(ConfigError, match=match):
        FaultInjectorNode(context=ros_context, parameter_overrides=[
            Parameter("schedule", Parameter.Type.STRING_ARRAY, schedule)])
