"""usv_common.odometry_cdr: an Odometry read from its bytes has rclpy's fields, and the plant's
odometry serialized by hand is the message rclpy would serialize."""
from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message

from usv_common.geometry import MessageError, ns_to_time, odometry_state, yaw_to_quaternion
from usv_common.odometry_cdr import OdometryWriter, read_odometry

FRAMES = [("map", "base_link"), ("", ""), ("odom", "a_longer_child_frame"), ("m", "bl"), ("world_frame", "x")]


def reference(frame, child, stamp_ns, x, y, psi, u, v, r) -> Odometry:
    """The plant's odometry as a Python message (what it published before it published raw)."""
    odom = Odometry()
    odom.header.stamp, odom.header.frame_id = ns_to_time(stamp_ns), frame
    odom.child_frame_id = child
    odom.pose.pose.position.x, odom.pose.pose.position.y = x, y
    odom.pose.pose.orientation = yaw_to_quaternion(psi)
    odom.twist.twist.linear.x, odom.twist.twist.linear.y = u, v
    odom.twist.twist.angular.z = r
    return odom


def samples(seed, n=20):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        stamp = int(rng.integers(0, 4_000_000_000_000))
        x, y = rng.normal(scale=500.0, size=2)
        psi = rng.uniform(-7.0, 7.0)
        u, v, r = rng.normal(scale=2.0, size=3)
        yield stamp, float(x), float(y), float(psi), float(u), float(v), float(r)


@pytest.mark.parametrize("frame, child", FRAMES)
def test_the_plants_odometry_is_serialized_as_rclpy_does(frame, child):
    writer = OdometryWriter(frame, child)
    for fields in samples(len(frame) + 7 * len(child)):
        raw = writer.serialize(*fields)
        expected = reference(frame, child, *fields)
        # every field, the floats bit for bit, in as many bytes (rclpy's padding bytes are whatever
        # its buffer held, ours are zero)
        assert deserialize_message(raw, Odometry) == expected
        assert len(raw) == len(serialize_message(expected))


@pytest.mark.parametrize("frame, child", FRAMES)
def test_an_odometry_reads_back_from_rclpys_bytes(frame, child):
    rng = np.random.default_rng(3)
    for stamp, x, y, psi, u, v, r in samples(len(child)):
        msg = reference(frame, child, stamp, x, y, psi, u, v, r)
        # fields the plant leaves 0, set here so that a read at a wrong offset shows
        msg.pose.pose.position.z, msg.twist.twist.linear.z = rng.normal(size=2)
        msg.twist.twist.angular.x, msg.twist.twist.angular.y = rng.normal(size=2)
        msg.pose.covariance = rng.normal(size=36)
        msg.twist.covariance = rng.normal(size=36)
        msg.pose.pose.orientation.x, msg.pose.pose.orientation.y = rng.normal(size=2)
        odom = read_odometry(serialize_message(msg))
        q = msg.pose.pose.orientation
        assert odom.stamp_ns == stamp and (odom.frame_id, odom.child_frame_id) == (frame, child)
        assert (odom.x, odom.y, odom.u, odom.v, odom.r) == (x, y, u, v, r)
        assert tuple(odom.orientation) == (q.x, q.y, q.z, q.w)


def test_the_state_of_a_read_odometry():
    fields = (5_000_000_000, 12.5, -3.25, 2.0, 0.8, -0.05, 0.01)
    odom = read_odometry(OdometryWriter("map", "base_link").serialize(*fields))
    state = odometry_state(odom)
    np.testing.assert_allclose(state, [12.5, -3.25, 2.0, 0.8, -0.05, 0.01], rtol=0, atol=1e-15)
    with pytest.raises(MessageError, match="frame 'odom' is not 'map'"):
        odometry_state(read_odometry(OdometryWriter("odom", "base_link").serialize(*fields)))
    with pytest.raises(MessageError, match="child frame 'gps' is not 'base_link'"):
        odometry_state(read_odometry(OdometryWriter("map", "gps").serialize(*fields)))
    msg = reference("map", "base_link", *fields)
    msg.pose.pose.orientation.w = 2.0
    with pytest.raises(MessageError, match="not a unit quaternion"):
        odometry_state(read_odometry(serialize_message(msg)))


def test_big_endian_bytes_read_as_well():
    frame, child = b"map\x00", b"base_link\x00"
    body = struct.pack(">iII4sI10s", 7, 250, 4, frame, 10, child) + b"\x00\x00"
    doubles = [0.0] * 85
    doubles[0], doubles[1], doubles[5], doubles[6] = 1.5, -2.5, math.sin(0.25), math.cos(0.25)
    doubles[43], doubles[44], doubles[48] = 0.7, 0.1, -0.02
    raw = b"\x00\x00\x00\x00" + body + struct.pack(">85d", *doubles)
    odom = read_odometry(raw)
    assert (odom.stamp_ns, odom.frame_id, odom.child_frame_id) == (7_000_000_250, "map", "base_link")
    assert (odom.x, odom.y, odom.u, odom.v, odom.r) == (1.5, -2.5, 0.7, 0.1, -0.02)
    assert odometry_state(odom)[2] == pytest.approx(0.5)


@pytest.mark.parametrize("mangle, match", [
    (lambda raw: raw[:-8], "malformed nav_msgs/Odometry: 708 bytes"),
    (lambda raw: raw + b"\x00" * 8, "malformed nav_msgs/Odometry: 724 bytes"),
    (lambda raw: raw[:10], "truncated"),
    (lambda raw: b"\x00\x02" + raw[2:], "unsupported CDR encapsulation 0x0002"),
    (lambda raw: raw[:12] + struct.pack("<I", 10_000) + raw[16:], "malformed nav_msgs/Odometry"),
    (lambda raw: raw[:12] + struct.pack("<I", 0) + raw[16:], "malformed nav_msgs/Odometry"),
])
def test_bytes_that_are_no_odometry_are_refused_with_what_is_wrong(mangle, match):
    raw = OdometryWriter("map", "base_link").serialize(1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert len(raw) == 716
    with pytest.raises(MessageError, match=match):
        read_odometry(mangle(raw))
