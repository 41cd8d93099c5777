"""nav_msgs/Odometry as received raw (serialized CDR) -> the fields a node reads, and the reverse for
the plant's planar odometry (`OdometryWriter`: the bytes rclpy would serialize, for publishing raw).

rclpy turns a received Odometry into ~20 Python objects and two 36-element numpy covariance
arrays: ~190 us per message on the 2-core machine, at every control step in the controller, the
fault injector, the fault estimator and the mission manager, which read 13 numbers of it. Read
from the bytes with struct, they cost ~7 us; built the same way, the plant's message costs a
struct pack instead of a Python Odometry and its conversion.

Layout (plain CDR, XCDR1, as rmw_fastrtps writes ROS messages; usv_common.cdr): a 4-byte
encapsulation header, then, aligned relative to its end: header.stamp (int32 sec, uint32 nanosec),
header.frame_id and child_frame_id (each a uint32 length including the NUL, then the bytes, the
length aligned to 4), then, aligned to 8, pose.pose (position x y z, orientation x y z w), the
pose covariance (36 float64), twist.twist (linear x y z, angular x y z) and the twist covariance
(36 float64): 85 float64 in all.
"""
from __future__ import annotations

import math
import struct
from typing import NamedTuple

from usv_common.cdr import LITTLE_ENDIAN_HEADER, align, byte_order
from usv_common.geometry import MessageError

_DOUBLES = 7 + 36 + 6 + 36                       # pose, its covariance, twist, its covariance
_TWIST = 8 * (7 + 36)                            # twist.twist's offset from pose.pose's


class Quat(NamedTuple):
    x: float
    y: float
    z: float
    w: float


class RawOdometry(NamedTuple):
    """The fields of a nav_msgs/Odometry the nodes read (lengths m, angles rad, speeds m/s, rad/s)."""

    stamp_ns: int          # header.stamp
    frame_id: str          # header.frame_id
    child_frame_id: str
    x: float               # pose.pose.position
    y: float
    orientation: Quat      # pose.pose.orientation
    u: float               # twist.twist.linear.x (body frame: surge)
    v: float               # twist.twist.linear.y (sway)
    r: float               # twist.twist.angular.z (yaw rate)


def read_odometry(raw: bytes) -> RawOdometry:
    """The stamp, frames, planar pose and body velocities of the serialized nav_msgs/Odometry `raw`;
    MessageError naming the problem if it is not plain CDR or its bytes do not add up to one."""
    order = byte_order(raw, MessageError)
    body = memoryview(raw)[4:]
    try:
        sec, nanosec, frame_len = struct.unpack_from(order + "iII", body, 0)
        child_at = align(12 + frame_len, 4)
        child_len = struct.unpack_from(order + "I", body, child_at)[0]
        pose_at = align(child_at + 4 + child_len, 8)
        if frame_len < 1 or child_len < 1 or pose_at + 8 * _DOUBLES != len(body):
            raise MessageError(f"malformed nav_msgs/Odometry: {len(raw)} bytes for frame ids of "
                               f"{frame_len} and {child_len} bytes (expected {4 + pose_at + 8 * _DOUBLES})")
        x, y, _, qx, qy, qz, qw = struct.unpack_from(order + "7d", body, pose_at)
        u, v, _, _, _, r = struct.unpack_from(order + "6d", body, pose_at + _TWIST)
    except struct.error as exc:
        raise MessageError(f"malformed nav_msgs/Odometry: truncated ({exc})") from None
    return RawOdometry(sec * 1_000_000_000 + nanosec,
                       bytes(body[12:12 + frame_len - 1]).decode("utf-8", "replace"),
                       bytes(body[child_at + 4:child_at + 3 + child_len]).decode("utf-8", "replace"),
                       x, y, Quat(qx, qy, qz, qw), u, v, r)


class OdometryWriter:
    """Serialized planar nav_msgs/Odometry messages with fixed frames: the plain little-endian CDR
    rclpy would serialize (covariances zero, z, roll, pitch and the other twist components 0), in
    as many bytes, with zero padding (test_odometry_cdr)."""

    def __init__(self, frame_id: str, child_frame_id: str):
        frame, child = frame_id.encode() + b"\x00", child_frame_id.encode() + b"\x00"
        child_at = align(12 + len(frame), 4)
        self._pose_at = align(child_at + 4 + len(child), 8)
        body = bytearray(self._pose_at + 8 * _DOUBLES)
        struct.pack_into(f"<I{len(frame)}s", body, 8, len(frame), frame)
        struct.pack_into(f"<I{len(child)}s", body, child_at, len(child), child)
        self._message = bytearray(LITTLE_ENDIAN_HEADER) + body
        self._stamp = struct.Struct("<iI")
        self._pose = struct.Struct("<2d24x2d")      # x, y, (z, orientation x, y), orientation z, w
        self._twist = struct.Struct("<2d24x1d")     # u, v, (linear z, angular x, y), r

    def serialize(self, stamp_ns: int, x: float, y: float, psi: float, u: float, v: float, r: float) -> bytes:
        """The message at `stamp_ns` (ns) of pose (x, y, psi) (m, m, rad; the orientation as
        usv_common.geometry.yaw_to_quaternion) and body velocities u, v (m/s), r (rad/s)."""
        m = self._message
        self._stamp.pack_into(m, 4, *divmod(int(stamp_ns), 1_000_000_000))
        self._pose.pack_into(m, 4 + self._pose_at, x, y, math.sin(0.5 * psi), math.cos(0.5 * psi))
        self._twist.pack_into(m, 4 + self._pose_at + _TWIST, u, v, r)
        return bytes(m)
