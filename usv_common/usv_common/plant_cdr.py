"""The plant simulator's per-step messages serialized by hand for publishing raw: the bytes rclpy
would serialize, in as many bytes, without a Python message built and converted per step (a
struct pack each; test_plant_cdr). Its odometry is usv_common.odometry_cdr's, its delivered thrust
usv_common.control_cdr's ThrusterCommand.

Layouts: plain CDR (XCDR1, usv_common.cdr), every field aligned to its size relative to the end
of the 4-byte encapsulation header; a string is a uint32 length including its NUL, then the
bytes; a sequence a uint32 count, then its elements.
"""
from __future__ import annotations

import functools
import math
import struct

from usv_common.cdr import LITTLE_ENDIAN_HEADER, Layout

_CLOCK = struct.Struct("<iI")                  # rosgraph_msgs/Clock: clock.sec, clock.nanosec


def _encoded(name: str) -> bytes:
    return name.encode() + b"\x00"


@functools.lru_cache(maxsize=16)
def _transform_struct(frame: int, child: int) -> struct.Struct:
    """tf2_msgs/TFMessage of one TransformStamped whose frame ids take these byte counts (NUL
    included): the count, the header, child_frame_id, translation x y z, rotation x y z w."""
    return Layout().field("I", 4).stamped(frame).string(child).field("d", 8, 7).struct()


@functools.lru_cache(maxsize=16)
def _wrench_struct(frame: int) -> struct.Struct:
    """geometry_msgs/WrenchStamped: the header, force x y z, torque x y z."""
    return Layout().stamped(frame).field("d", 8, 6).struct()


@functools.lru_cache(maxsize=16)
def _collision_struct(frame: int) -> struct.Struct:
    """usv_interfaces/CollisionStatus: the header, in_collision, clearance, collision_count."""
    return Layout().stamped(frame).field("?", 1).field("d", 8).field("I", 4).struct()


def serialize_clock(stamp_ns: int) -> bytes:
    """A rosgraph_msgs/Clock at `stamp_ns` (ns)."""
    return LITTLE_ENDIAN_HEADER + _CLOCK.pack(*divmod(int(stamp_ns), 1_000_000_000))


def serialize_planar_transform(stamp_ns: int, frame_id: str, child_frame_id: str,
                               x: float, y: float, psi: float) -> bytes:
    """A tf2_msgs/TFMessage of the one transform frame_id -> child_frame_id at `stamp_ns` (ns):
    translation (x, y, 0) m, a rotation by `psi` rad about z (as
    usv_common.geometry.yaw_to_quaternion)."""
    frame, child = _encoded(frame_id), _encoded(child_frame_id)
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return LITTLE_ENDIAN_HEADER + _transform_struct(len(frame), len(child)).pack(
        1, sec, nanosec, len(frame), frame, len(child), child,
        float(x), float(y), 0.0, 0.0, 0.0, math.sin(0.5 * psi), math.cos(0.5 * psi))


def serialize_planar_wrench(stamp_ns: int, frame_id: str, fx: float, fy: float, tz: float) -> bytes:
    """A geometry_msgs/WrenchStamped at `stamp_ns` (ns) in `frame_id`: force (fx, fy, 0) N and
    torque (0, 0, tz) N m."""
    frame = _encoded(frame_id)
    return LITTLE_ENDIAN_HEADER + _wrench_struct(len(frame)).pack(
        *divmod(int(stamp_ns), 1_000_000_000), len(frame), frame,
        float(fx), float(fy), 0.0, 0.0, 0.0, float(tz))


def serialize_collision_status(stamp_ns: int, frame_id: str, in_collision: bool, clearance: float,
                               collision_count: int) -> bytes:
    """A usv_interfaces/CollisionStatus at `stamp_ns` (ns) in `frame_id` (clearance in m)."""
    frame = _encoded(frame_id)
    return LITTLE_ENDIAN_HEADER + _collision_struct(len(frame)).pack(
        *divmod(int(stamp_ns), 1_000_000_000), len(frame), frame,
        bool(in_collision), float(clearance), int(collision_count))
