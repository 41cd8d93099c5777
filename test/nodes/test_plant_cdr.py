"""usv_common.plant_cdr: the plant's hand-serialized /clock, /tf, /usv/disturbance and
/usv/collision are the messages rclpy would serialize (its deserialization of our bytes gives the
message the plant built before, in as many bytes)."""
from __future__ import annotations

import math

import pytest
from geometry_msgs.msg import TransformStamped, WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage

from usv_common.geometry import ns_to_time, yaw_to_quaternion
from usv_common.plant_cdr import (serialize_clock, serialize_collision_status,
                                  serialize_planar_transform, serialize_planar_wrench)
from usv_interfaces.msg import CollisionStatus

STAMPS = (0, 1, 999_999_999, 1_000_000_000, 2_213_300_000_000, 2**31 * 1_000_000_000 - 1)
FRAMES = ("map", "base_link", "", "ü", "odom_0")


def _same(raw: bytes, msg) -> None:
    assert len(raw) == len(serialize_message(msg))
    assert deserialize_message(raw, type(msg)) == msg


@pytest.mark.parametrize("stamp_ns", STAMPS)
def test_a_clock_is_rclpys(stamp_ns):
    _same(serialize_clock(stamp_ns), Clock(clock=ns_to_time(stamp_ns)))


@pytest.mark.parametrize("stamp_ns", STAMPS[::2])
@pytest.mark.parametrize("frames", [("map", "base_link"), ("", "b"), ("ab", "abc"), ("ü", "")])
@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (1234.5, -0.25, 3.0), (-1e-9, 7.0, -math.pi)])
def test_a_transform_is_rclpys(stamp_ns, frames, pose):
    x, y, psi = pose
    tf = TransformStamped()
    tf.header.stamp, (tf.header.frame_id, tf.child_frame_id) = ns_to_time(stamp_ns), frames
    tf.transform.translation.x, tf.transform.translation.y = x, y
    tf.transform.rotation = yaw_to_quaternion(psi)
    _same(serialize_planar_transform(stamp_ns, *frames, x, y, psi), TFMessage(transforms=[tf]))


@pytest.mark.parametrize("stamp_ns", STAMPS[::2])
@pytest.mark.parametrize("frame", FRAMES)
@pytest.mark.parametrize("wrench", [(0.0, 0.0, 0.0), (12.5, -3.25, 0.75), (-1e300, math.inf, -0.0)])
def test_a_wrench_is_rclpys(stamp_ns, frame, wrench):
    w = WrenchStamped()
    w.header.stamp, w.header.frame_id = ns_to_time(stamp_ns), frame
    w.wrench.force.x, w.wrench.force.y, w.wrench.torque.z = wrench
    _same(serialize_planar_wrench(stamp_ns, frame, *wrench), w)


@pytest.mark.parametrize("stamp_ns", STAMPS[::2])
@pytest.mark.parametrize("frame", FRAMES)
@pytest.mark.parametrize("status", [(False, math.inf, 0), (True, -0.4, 3), (False, 2.5, 2**32 - 1)])
def test_a_collision_status_is_rclpys(stamp_ns, frame, status):
    c = CollisionStatus()
    c.header.stamp, c.header.frame_id = ns_to_time(stamp_ns), frame
    c.in_collision, c.clearance, c.collision_count = status
    _same(serialize_collision_status(stamp_ns, frame, *status), c)
