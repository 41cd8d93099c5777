"""usv_common.path_cdr: a planar Path serialized by hand is rclpy's message, and reads back."""
from __future__ import annotations

import numpy as np
import pytest
from nav_msgs.msg import Path
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import deserialize_message, serialize_message

from usv_common.geometry import ns_to_time, yaw_to_quaternion
from usv_common.path_cdr import path_points, serialize_planar_path


def reference(frame, stamp_ns, stamps, xy, yaw) -> Path:
    path = Path()
    path.header.frame_id, path.header.stamp = frame, ns_to_time(stamp_ns)
    for t, (x, y), a in zip(stamps, xy, yaw):
        ps = PoseStamped()
        ps.header.frame_id, ps.header.stamp = frame, ns_to_time(int(t))
        ps.pose.position.x, ps.pose.position.y = float(x), float(y)
        ps.pose.orientation = yaw_to_quaternion(float(a))
        path.poses.append(ps)
    return path


@pytest.mark.parametrize("frame, n", [("map", 21), ("", 3), ("odom", 1), ("a_longer_frame", 5), ("map", 0)])
def test_a_planar_path_is_serialized_as_rclpy_does(frame, n):
    rng = np.random.default_rng(n)
    stamp = 1_234_567_890_123
    stamps = stamp + np.arange(n) * 100_000_000
    xy, yaw = rng.normal(scale=100.0, size=(n, 2)), rng.uniform(-4, 4, n)
    raw = serialize_planar_path(frame, stamp, stamps, xy, yaw)
    expected = reference(frame, stamp, stamps, xy, yaw)
    # the same message (every field, the floats bit for bit) in as many bytes; rclpy's padding
    # bytes are whatever its buffer held, ours are zero
    assert deserialize_message(raw, Path) == expected
    assert len(raw) == len(serialize_message(expected))
    back = path_points(raw, 100)
    assert (back.frame, back.stamp_ns) == (frame, stamp)
    np.testing.assert_array_equal(back.points, xy.reshape(n, 2))
    np.testing.assert_array_equal(back.stamps_ns, stamps)
