"""Small message <-> number conversions shared by the nodes (REP-103 yaw, ROS time, odometry) and the
checks of the fields they read."""
from __future__ import annotations

import math

import numpy as np

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion

from usv_core.errors import UsvError

#: A quaternion whose norm differs from 1 by more than this is not a rotation (tf2 refuses such
#: transforms with the same tolerance).
QUATERNION_TOLERANCE = 0.01
MAP_FRAME, BASE_FRAME = "map", "base_link"


class MessageError(UsvError, ValueError):
    """A message field a node refuses (non-finite, not a unit quaternion, wrong frame...)."""


def yaw_to_quaternion(yaw: float) -> Quaternion:
    """Quaternion of a rotation by `yaw` (rad) about z."""
    q = Quaternion()
    q.z = math.sin(0.5 * yaw)
    q.w = math.cos(0.5 * yaw)
    return q


def quaternion_to_yaw(q: Quaternion) -> float:
    """Yaw (rad, counter-clockwise about z) of a quaternion (of its normalised rotation: the
    formula is scale-invariant, so |q| != 1 does not distort the angle)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), q.w * q.w + q.x * q.x - q.y * q.y - q.z * q.z)


def unit_quaternion_yaw(q: Quaternion, what: str = "orientation") -> float:
    """Yaw (rad) of `q` after checking that it is a finite unit quaternion (within
    QUATERNION_TOLERANCE, tf2's); MessageError naming `what` otherwise."""
    components = (q.x, q.y, q.z, q.w)
    if not all(math.isfinite(c) for c in components):
        raise MessageError(f"{what} must be a finite unit quaternion, got {components}")
    norm = math.sqrt(sum(c * c for c in components))
    if not abs(norm - 1.0) <= QUATERNION_TOLERANCE:
        raise MessageError(f"{what} is not a unit quaternion: |q| = {norm:.6g} for {components}")
    return quaternion_to_yaw(q)


def seconds_to_time(t: float) -> Time:
    """builtin_interfaces/Time of `t` seconds (t >= 0), rounded to the nanosecond."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def ns_to_time(ns: int) -> Time:
    """builtin_interfaces/Time of `ns` nanoseconds (exact)."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def time_to_seconds(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def time_to_ns(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def odometry_state(odom) -> np.ndarray:
    """[X, Y, psi, u, v, r] of a received odometry (usv_common.odometry_cdr.RawOdometry) in `map` /
    `base_link` (empty frames are taken as those); MessageError naming a wrong frame or an
    orientation that is not a unit quaternion. (Finiteness and plausibility of the numbers are the
    core's checks.)"""
    if odom.frame_id not in ("", MAP_FRAME):
        raise MessageError(f"frame '{odom.frame_id}' is not '{MAP_FRAME}'")
    if odom.child_frame_id not in ("", BASE_FRAME):
        raise MessageError(f"child frame '{odom.child_frame_id}' is not '{BASE_FRAME}'")
    psi = unit_quaternion_yaw(odom.orientation, "orientation")
    return np.array([odom.x, odom.y, psi, odom.u, odom.v, odom.r])
