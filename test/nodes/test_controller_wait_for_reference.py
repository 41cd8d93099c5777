"""controller `wait_for_reference` (used by S5): in lock-step, odometry is not answered until a
reference path is known, so the plant keeps republishing t_0 instead of stepping with zero thrust."""
from __future__ import annotations

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path

from test_controller_node import Harness  # the controller + a peer playing the plant

PATH_PARAMS = {"reference.source": "path", "use_sim_time": True}


def _path(points) -> Path:
    msg = Path()
    msg.header.frame_id = "map"
    for x, y in points:
        ps = PoseStamped()
        ps.header.frame_id = "map"
        ps.pose.position.x, ps.pose.position.y = float(x), float(y)
        ps.pose.orientation.w = 1.0
        msg.poses.append(ps)
    return msg


def test_waits_for_the_path_then_answers_the_republished_odometry(ros_context):
    h = Harness(ros_context, wait_for_reference=True, **PATH_PARAMS)
    try:
        h.odom(0)
        # a bounded spin that must NOT see an answer: the controller has no path yet
        assert not h.spin_until(lambda: len(h.cmds) > 0, timeout=1.5)
        h.path_pub.publish(_path([(0.0, 0.0), (100.0, 0.0)]))
        assert h.spin_until(lambda: h.ctrl.core.has_path, timeout=10.0)
        h.odom(0)  # the plant's republication of t_0
        assert h.answered(1)
        assert (h.cmds[0].header.stamp.sec, h.cmds[0].header.stamp.nanosec) == (0, 0)
        assert h.status[0].ok and h.cmds[0].left > 0.0  # a real command on the path, not the zero fallback
    finally:
        h.close()


def test_without_waiting_odometry_before_the_path_gets_zero_thrust(ros_context):
    h = Harness(ros_context, **PATH_PARAMS)
    try:
        h.odom(0)
        assert h.answered(1)
        assert (h.cmds[0].left, h.cmds[0].right) == (0.0, 0.0)
        assert not h.status[0].ok and "no reference path" in h.status[0].message
    finally:
        h.close()
