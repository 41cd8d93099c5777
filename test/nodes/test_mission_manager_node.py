"""mission_manager in-process with the real planner: the first plan, a replan for an announced
fault (switch announced, then the path stamped with it, planned for the degraded vessel), and the
bad inputs - a fault message with an unknown thruster, a fault that leaves no feasible plan, an
unreachable goal, a planner busy with another request, no planner at all: each a defined status
with its code, a stop reference where a plan failed, nothing stuck."""
from __future__ import annotations

import sys
from pathlib import Path as FsPath

import numpy as np
import pytest
from nav_msgs.msg import Odometry, Path
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from conftest import spin_until
from usv_common.geometry import time_to_ns, yaw_to_quaternion
from usv_common.map_msgs import map_to_grid
from usv_common.qos import LATCHED, RELIABLE
from usv_core.control.reference import planned_top_speed
from usv_core.faults import FaultKind, FaultState, Thruster, ThrusterFault as CoreFault
from usv_core.planning.vessel_limits import degraded_limits
from usv_core.vessel import load_vessel_config
from usv_interfaces.msg import FaultStatus, MissionStatus, ReferenceSwitch, ThrusterFault
from usv_interfaces.srv import PlanPath
from usv_planner_pkg.mission_manager_node import MissionManagerNode
from usv_planner_pkg.planner_node import PlannerNode

sys.path.insert(0, str(FsPath(__file__).resolve().parents[1] / "planning"))
from planning_checks import synthetic_map  # noqa: E402

S = 1_000_000_000
VESSEL = load_vessel_config()
MISSION = {"goal": [150.0, 110.0], "max_iterations": 1200, "seed": 3, "replan_delay": 1.0,
           "use_sim_time": False}


class Harness:
    def __init__(self, ctx, mission=None, planner=True, kind="blocks"):
        self.nodes = []
        if planner:
            self.planner = PlannerNode(context=ctx, parameter_overrides=[Parameter("default_max_iterations", value=1200)],
                                       cli_args=["--ros-args", "-r", "/usv/reference_path:=/planner/path"])
            self.nodes.append(self.planner)
        params = {**MISSION, **(mission or {})}
        self.manager = MissionManagerNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        self.peer = Node("mission_test_peer", context=ctx)
        self.nodes += [self.manager, self.peer]
        self.map_pub = self.peer.create_publisher(type(map_to_grid(synthetic_map())), "/map", LATCHED)
        self.odom_pub = self.peer.create_publisher(Odometry, "/usv/odom", RELIABLE)
        self.fault_pub = self.peer.create_publisher(FaultStatus, "/usv/fault", LATCHED)
        self.paths, self.switches, self.status = [], [], []
        self.peer.create_subscription(Path, "/usv/reference_path", self.paths.append, LATCHED)
        self.peer.create_subscription(ReferenceSwitch, "/usv/reference_switch", self.switches.append, RELIABLE)
        self.peer.create_subscription(MissionStatus, "/mission_manager/status", self.status.append, RELIABLE)
        self.executor = MultiThreadedExecutor(num_threads=4, context=ctx)
        for n in self.nodes:
            self.executor.add_node(n)
        if planner:
            self.map_pub.publish(map_to_grid(synthetic_map(kind)))
            assert self.spin_until(lambda: self.planner._planning is not None)
        assert self.spin_until(lambda: self.odom_pub.get_subscription_count() > 0
                               and self.fault_pub.get_subscription_count() > 0)

    def spin_until(self, predicate, timeout=60.0):
        return spin_until(self.executor, predicate, timeout)

    def odom(self, t_ns, x=10.0, y=10.0, yaw=0.3, u=0.0, r=0.0):
        msg = Odometry()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), S)
        msg.header.frame_id, msg.child_frame_id = "map", "base_link"
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
        msg.pose.pose.orientation = yaw_to_quaternion(yaw)
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = float(u), float(r)
        self.odom_pub.publish(msg)

    def fault(self, activation_ns, thruster=ThrusterFault.RIGHT, kind=ThrusterFault.LIMITING, value=30.0):
        msg = FaultStatus()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(activation_ns), S)
        msg.faults = [ThrusterFault(thruster=thruster, kind=kind, effectiveness=value if kind == 1 else 0.0,
                                    max_thrust=value if kind == 2 else 0.0)]
        self.fault_pub.publish(msg)

    def latest(self, predicate, timeout=60.0):
        """The newest status satisfying predicate (waits for it)."""
        assert self.spin_until(lambda: any(predicate(s) for s in self.status), timeout), \
            [(s.state, s.error_code, s.message) for s in self.status[-3:]]
        return [s for s in self.status if predicate(s)][-1]

    def close(self):
        self.executor.shutdown()
        for n in self.nodes:
            n.destroy_node()


@pytest.fixture
def harness(ros_context, request):
    h = Harness(ros_context, **getattr(request, "param", {}))
    yield h
    h.close()


def first_plan(h):
    h.odom(0)
    assert h.spin_until(lambda: h.paths)
    assert time_to_ns(h.paths[0].header.stamp) == 0
    return h.latest(lambda s: s.state == MissionStatus.TRACKING)


def test_first_plan_and_a_replan_for_an_announced_fault(harness):
    h = harness
    st = first_plan(h)
    assert st.plans == 1 and st.faults == "healthy" and st.trigger == "start"
    path = h.paths[0].poses
    x, y = path[20].pose.position.x, path[20].pose.position.y
    h.fault(5 * S)                                               # right limiting 30 N from t = 5 s
    assert h.spin_until(lambda: h.switches)
    assert time_to_ns(h.switches[0].header.stamp) == 6 * S and h.switches[0].reason == "fault change"
    h.odom(5 * S, x, y, 0.3, 0.8, 0.01)                          # the odometry at the activation
    assert h.spin_until(lambda: len(h.paths) >= 2)
    new = h.paths[-1]
    assert time_to_ns(new.header.stamp) == 6 * S
    pts = [(p.pose.position.x, p.pose.position.y) for p in new.poses]
    lim = degraded_limits(VESSEL, FaultState().with_fault(CoreFault(Thruster.RIGHT, FaultKind.LIMITING, max_thrust=30.0)))
    speed = planned_top_speed(pts, [time_to_ns(p.header.stamp) * 1e-9 for p in new.poses])
    assert speed <= lim.v_max + 1e-6                             # planned for the degraded vessel
    assert np.hypot(pts[0][0] - x, pts[0][1] - y) < 1.0           # from where the vessel was
    st = h.latest(lambda s: s.plans == 2)
    assert st.state == MissionStatus.TRACKING and st.trigger == "fault change" and "right limiting" in st.faults
    assert st.limits.v_max == pytest.approx(lim.v_max) and st.limits.w_min == pytest.approx(lim.w_min)
    assert 0.0 < st.latency < 60.0 and st.error_code == MissionStatus.OK


def test_a_fault_message_with_an_unknown_thruster_is_rejected(harness):
    h = harness
    first_plan(h)
    h.fault(5 * S, thruster=7)
    st = h.latest(lambda s: s.error_code == MissionStatus.FAULT_REJECTED)
    assert "thruster" in st.message and st.state == MissionStatus.TRACKING
    assert not h.spin_until(lambda: h.switches, timeout=1.0)     # no replan for it
    h.fault(5 * S)                                               # a valid one is still taken
    assert h.spin_until(lambda: h.switches)


def test_a_fault_that_leaves_no_feasible_plan_stops_the_vessel(harness):
    h = harness
    first_plan(h)
    h.fault(5 * S, thruster=ThrusterFault.LEFT, kind=ThrusterFault.PROPORTIONAL, value=0.0)   # dead left thruster
    assert h.spin_until(lambda: h.switches)
    h.odom(5 * S, 20.0, 12.0, 0.3, 0.8)
    st = h.latest(lambda s: s.state == MissionStatus.STOPPED)
    assert st.error_code == MissionStatus.PLAN_FAILED and st.plan_error_code == PlanPath.Response.UNCONTROLLABLE
    assert len(h.paths) == 1                                     # the stop waits for the switch time
    h.odom(6 * S, 20.8, 12.2, 0.3, 0.8)
    assert h.spin_until(lambda: len(h.paths) == 2)
    stop = h.paths[-1]
    assert time_to_ns(stop.header.stamp) == 6 * S and len(stop.poses) == 2
    assert stop.poses[0].pose.position.x == 20.8


@pytest.mark.parametrize("harness", [{"kind": "walled"}], indirect=True)
def test_an_unreachable_goal_is_reported_and_the_vessel_stops(harness):
    h = harness
    h.odom(0)
    st = h.latest(lambda s: s.state == MissionStatus.STOPPED)
    assert st.error_code == MissionStatus.PLAN_FAILED and st.plan_error_code == PlanPath.Response.NO_VALID_PATH
    assert h.spin_until(lambda: h.paths) and len(h.paths[-1].poses) == 2    # the stop reference, at once


def test_a_busy_planner_is_asked_again_until_it_answers(harness):
    h = harness
    client = h.peer.create_client(PlanPath, "/plan_path")
    assert client.wait_for_service(timeout_sec=10.0)
    from test_planner_node import plan_request
    busy = client.call_async(plan_request(max_iterations=200_000, time_limit=3.0))    # occupies the planner
    assert h.spin_until(lambda: h.planner._busy.locked(), 10.0)
    h.odom(0)
    assert h.spin_until(busy.done, 30.0)
    st = h.latest(lambda s: s.state == MissionStatus.TRACKING)
    assert st.plans == 1 and h.paths


@pytest.mark.parametrize("harness", [{"planner": False, "mission": {"plan_timeout": 1.0, "retry_period": 0.1}}],
                         indirect=True)
def test_without_a_planner_the_plan_times_out_and_the_vessel_stops(harness):
    h = harness
    h.odom(0)
    st = h.latest(lambda s: s.state == MissionStatus.STOPPED, timeout=20.0)
    assert st.error_code == MissionStatus.PLANNER_UNAVAILABLE and "plan_timeout" in st.message
    assert h.spin_until(lambda: h.paths) and len(h.paths[-1].poses) == 2
