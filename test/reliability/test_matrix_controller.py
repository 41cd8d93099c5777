"""Bad-input matrix of the controller: /usv/odom, /usv/reference_path and /usv/fault.

Lock-step contract: EVERY odometry gets exactly one /usv/thrust_cmd with its stamp. A bad one
is answered with zero thrust and an error /controller/status naming the problem (plus a
throttled warning in the log); the next good odometry gets an MPC answer (status ok, finite
thrust within the thruster bounds). Bad references and faults are refused with a logged
reason; a refused reference leaves no reference (zero thrust), a refused fault message keeps
the previous faults. Fields the controller does not read are ignored (asserted as such).
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.parameter import Parameter

from reliability_harness import (BAD_NUMBERS, FAULT_CASES, GOOD_FAULT, PERIOD_NS, THRUSTERS, Peer,  # noqa: F401
                                 fault, ids, module_context, publish_faults, set_field)
from usv_common.geometry import time_to_ns, yaw_to_quaternion
from usv_common.qos import LATCHED, RELIABLE
from usv_control_pkg.controller_node import ControllerNode
from usv_interfaces.msg import ControllerStatus, FaultStatus, ThrusterCommand, ThrusterFault


class ControllerHarness(Peer):
    """The controller plus a peer playing the plant (odometry in, commands out)."""

    def __init__(self, ctx, params):
        self.ctrl = ControllerNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        super().__init__(self.ctrl, "controller_matrix_peer")
        node = self.node
        self.cmds: list[ThrusterCommand] = []
        self.status: list[ControllerStatus] = []
        node.create_subscription(ThrusterCommand, "/usv/thrust_cmd", self.cmds.append, RELIABLE)
        node.create_subscription(ControllerStatus, "/controller/status", self.status.append, RELIABLE)
        self.odom_pub = node.create_publisher(Odometry, "/usv/odom", RELIABLE)
        self.fault_pub = node.create_publisher(FaultStatus, "/usv/fault", LATCHED)
        self.path_pub = node.create_publisher(Path, "/usv/reference_path", LATCHED)
        self._stamps = itertools.count(1)
        self.last_stamp = 0
        # every input matched before the first case (a latched sample sent before the match can
        # be missed on a loaded machine)
        path_mode = params.get("reference.source") == "path"
        assert self.spin_until(lambda: self.odom_pub.get_subscription_count() > 0
                               and self.fault_pub.get_subscription_count() > 0
                               and (not path_mode or self.path_pub.get_subscription_count() > 0)
                               and node.count_publishers("/usv/thrust_cmd") > 0
                               and node.count_publishers("/rosout") > 0)

    def next_stamp(self) -> int:
        self.last_stamp = next(self._stamps) * PERIOD_NS
        return self.last_stamp

    def odometry(self, stamp_ns: int, state=(0.0, 0.3, 0.0, 0.8, 0.0, 0.0)) -> Odometry:
        msg = Odometry()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        msg.header.frame_id, msg.child_frame_id = "map", "base_link"
        x, y, psi, u, v, r = state
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
        msg.pose.pose.orientation = yaw_to_quaternion(psi)
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = float(u), float(v)
        msg.twist.twist.angular.z = float(r)
        return msg

    def answer(self, msg: Odometry) -> tuple[ThrusterCommand, ControllerStatus]:
        """Publish `msg`; the one command and status answering it (asserted: exactly one)."""
        n_cmd, n_status = len(self.cmds), len(self.status)
        self.odom_pub.publish(msg)
        stamp = time_to_ns(msg.header.stamp)
        assert self.spin_until(lambda: len(self.cmds) > n_cmd and len(self.status) > n_status), \
            f"no answer to the odometry stamped {stamp} ns"
        self.settle(0.05)
        new_cmds, new_status = self.cmds[n_cmd:], self.status[n_status:]
        assert [time_to_ns(c.header.stamp) for c in new_cmds] == [stamp], "exactly one command per odometry"
        assert [time_to_ns(s.header.stamp) for s in new_status] == [stamp]
        return new_cmds[0], new_status[0]

    def assert_good_answer(self, state=(0.0, 0.3, 0.0, 0.8, 0.0, 0.0)) -> None:
        """The next good odometry gets a real MPC answer."""
        cmd, status = self.answer(self.odometry(self.next_stamp(), state))
        assert status.ok and status.fallback == ControllerStatus.FALLBACK_NONE, status.message
        for t in (cmd.left, cmd.right):
            assert math.isfinite(t) and THRUSTERS.min_thrust - 1e-6 <= t <= THRUSTERS.max_thrust + 1e-6


def assert_zero_answer(cmd, status, *texts):
    assert (cmd.left, cmd.right) == (0.0, 0.0)
    assert not status.ok and status.fallback == ControllerStatus.FALLBACK_ZERO
    for text in texts:
        assert text in status.message, status.message


# --- /usv/odom ----------------------------------------------------------------------------------------------
@pytest.fixture(scope="class")
def line(module_context):
    h = ControllerHarness(module_context, {"reference.source": "line", "mode": "rbf_ftc"})
    h.assert_good_answer()
    yield h
    h.close()


#: field -> (what the status says for NaN / inf, what it says for a huge value); None = ignored.
ODOM_FIELDS = {
    "pose.pose.position.x": ("invalid state", "implausible state"),
    "pose.pose.position.y": ("invalid state", "implausible state"),
    "pose.pose.orientation.x": ("unit quaternion", "unit quaternion"),
    "pose.pose.orientation.y": ("unit quaternion", "unit quaternion"),
    "pose.pose.orientation.z": ("unit quaternion", "unit quaternion"),
    "pose.pose.orientation.w": ("unit quaternion", "unit quaternion"),
    "twist.twist.linear.x": ("invalid state", "implausible state"),
    "twist.twist.linear.y": ("invalid state", "implausible state"),
    "twist.twist.angular.z": ("invalid state", "implausible state"),
    "pose.pose.position.z": None,   # 3-DOF: heave, roll, pitch and their rates are not used
    "twist.twist.linear.z": None,
    "twist.twist.angular.x": None,
    "twist.twist.angular.y": None,
}
ODOM_CASES = [(f"{field}={name}", field, value) for field in ODOM_FIELDS for name, value in BAD_NUMBERS.items()]


class TestOdometry:
    """/usv/odom: every odometry is answered; bad ones with zero thrust and the reason."""

    @pytest.mark.parametrize("case, field, value", ODOM_CASES, ids=ids(ODOM_CASES))
    def test_message_odometry_bad_number(self, line, case, field, value):
        msg = line.odometry(line.next_stamp())
        set_field(msg, field, value)
        cmd, status = line.answer(msg)
        expected = ODOM_FIELDS[field]
        if expected is None:
            assert status.ok, f"{field} is not used by the controller, yet: {status.message}"
        else:
            assert_zero_answer(cmd, status, expected[1] if value == 1e300 else expected[0])
        line.assert_good_answer()

    def test_message_odometry_denormalised_quaternion(self, line):
        msg = line.odometry(line.next_stamp())
        q = msg.pose.pose.orientation
        q.z, q.w = 0.6, 0.6     # |q| = 0.85: not a rotation
        cmd, status = line.answer(msg)
        assert_zero_answer(cmd, status, "unit quaternion")
        line.assert_good_answer()

    def test_message_odometry_older_stamp_is_stale(self, line):
        line.assert_good_answer()
        cmd, status = line.answer(line.odometry(line.last_stamp - 5 * PERIOD_NS))
        assert_zero_answer(cmd, status, "stale odometry")
        line.assert_good_answer()

    def test_message_odometry_republished_stamp_gets_the_same_answer(self, line):
        msg = line.odometry(line.next_stamp())
        first, _ = line.answer(msg)
        again, status = line.answer(msg)
        assert (again.left, again.right) == (first.left, first.right) and status.ok

    @pytest.mark.parametrize("frame, child, text", [
        ("odom", "base_link", "frame 'odom'"),
        ("map", "base_footprint", "child frame 'base_footprint'"),
        ("", "", None),   # unset frames are taken as the defaults (map, base_link)
    ], ids=["frame=odom", "child=base_footprint", "frames-empty"])
    def test_message_odometry_frame_ids(self, line, frame, child, text):
        msg = line.odometry(line.next_stamp())
        msg.header.frame_id, msg.child_frame_id = frame, child
        cmd, status = line.answer(msg)
        if text is None:
            assert status.ok, status.message
        else:
            assert_zero_answer(cmd, status, text)
        line.assert_good_answer()


# --- /usv/fault ---------------------------------------------------------------------------------------------
def apply_good_faults(h, core_faults):
    """Publish GOOD_FAULT and wait until the node holds it."""
    publish_faults(h, GOOD_FAULT)
    assert h.spin_until(lambda: core_faults().left is not None and core_faults().left.max_thrust == 60.0
                        and core_faults().right is None)


class TestFault:
    """/usv/fault: refused messages keep the previous faults."""

    @pytest.mark.parametrize("case, faults, text", FAULT_CASES, ids=ids(FAULT_CASES))
    def test_message_fault_refused_keeps_the_previous_faults(self, line, case, faults, text):
        core = lambda: line.ctrl.fault_input.timeline.state_at(2 ** 62)  # noqa: E731 - what the next step uses
        apply_good_faults(line, core)
        before = core()
        line.publish_until_rejection(lambda: publish_faults(line, faults), "/usv/fault rejected", text)
        assert core() == before
        publish_faults(line, [])  # the next good message is applied
        assert line.spin_until(lambda: not core().faults)
        line.assert_good_answer()

    def test_message_fault_unused_field_is_ignored(self, line):
        """A limiting fault's effectiveness (and a proportional one's max_thrust) is not read."""
        core = lambda: line.ctrl.fault_input.timeline.state_at(2 ** 62)  # noqa: E731 - what the next step uses
        publish_faults(line, [fault(kind=ThrusterFault.LIMITING, max_thrust=40.0, effectiveness=math.nan),
                              fault(ThrusterFault.LEFT, effectiveness=0.7, max_thrust=math.inf)])
        assert line.spin_until(lambda: core().right is not None and core().right.max_thrust == 40.0
                               and core().left is not None and core().left.effectiveness == 0.7)
        line.assert_good_answer()
        publish_faults(line, [])
        assert line.spin_until(lambda: not core().faults)


# --- /usv/reference_path --------------------------------------------------------------------------------------
@pytest.fixture(scope="class")
def tracker(module_context):
    """A path-following controller (one controller at a time: the line one is gone by now)."""
    h = ControllerHarness(module_context, {"reference.source": "path", "mode": "traditional"})
    yield h
    h.close()


def path_msg(points, frame="map"):
    path = Path()
    path.header.frame_id = frame
    for k, (x, y) in enumerate(points):
        ps = PoseStamped()
        ps.header.frame_id = frame
        ps.header.stamp.sec = k
        ps.pose.position.x, ps.pose.position.y = float(x), float(y)
        ps.pose.orientation.w = 1.0
        path.poses.append(ps)
    return path


GOOD_PATH = [(float(x), 0.0) for x in np.linspace(0.0, 40.0, 9)]


def set_good_path(h):
    h.path_pub.publish(path_msg(GOOD_PATH))
    assert h.spin_until(lambda: h.ctrl.core.has_path and h.ctrl.core.path_length() == pytest.approx(40.0))


def _bad_point(value, axis):
    pts = list(GOOD_PATH)
    pts[4] = (value, 0.0) if axis == "x" else (20.0, value)
    return pts


PATH_CASES = [
    ("empty", path_msg([]), "empty /usv/reference_path"),
    ("single-pose", path_msg([(5.0, 0.0)]), "at least two distinct points"),
    ("repeated-pose", path_msg([(5.0, 0.0)] * 4), "at least two distinct points"),
    ("frame=odom", path_msg(GOOD_PATH, frame="odom"), "frame 'odom'"),
] + [(f"pose.position.{axis}={n}", path_msg(_bad_point(v, axis)),
      "implausible" if v == 1e300 else "must be finite")
     for axis in ("x", "y") for n, v in BAD_NUMBERS.items()]


class TestReferencePath:
    """/usv/reference_path: refused paths leave no reference (zero thrust)."""

    @pytest.mark.parametrize("case, msg, text", PATH_CASES, ids=ids(PATH_CASES))
    def test_message_reference_path_refused_leaves_no_reference(self, tracker, case, msg, text):
        set_good_path(tracker)
        tracker.assert_good_answer()
        since = tracker.mark()
        tracker.path_pub.publish(msg)
        tracker.wait_rejection(since, text)
        assert tracker.spin_until(lambda: not tracker.ctrl.core.has_path)
        cmd, status = tracker.answer(tracker.odometry(tracker.next_stamp()))
        assert_zero_answer(cmd, status, "no reference path")
        set_good_path(tracker)      # the next good path is tracked
        tracker.assert_good_answer()

    @pytest.mark.parametrize("case, mutate", [
        ("pose-stamps-non-monotonic", lambda p: [setattr(ps.header.stamp, "sec", 100 - k) for k, ps in enumerate(p.poses)]),
        ("pose-orientation=nan", lambda p: [setattr(ps.pose.orientation, "z", math.nan) for ps in p.poses]),
        ("pose.position.z=nan", lambda p: [setattr(ps.pose.position, "z", math.nan) for ps in p.poses]),
    ], ids=lambda c: c if isinstance(c, str) else "")
    def test_message_reference_path_unused_fields_are_ignored(self, tracker, case, mutate):
        """The controller tracks the positions with its own speed profile: pose stamps, orientations
        and z are not read."""
        tracker.path_pub.publish(path_msg([(0.0, 5.0), (1.0, 5.0)]))   # a different path first
        assert tracker.spin_until(lambda: tracker.ctrl.core.path_length() == pytest.approx(1.0))
        msg = path_msg(GOOD_PATH)
        mutate(msg)
        tracker.path_pub.publish(msg)
        assert tracker.spin_until(lambda: tracker.ctrl.core.path_length() == pytest.approx(40.0))
        tracker.assert_good_answer()
