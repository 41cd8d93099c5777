"""nav_msgs/Path as received raw (serialized CDR) -> its frame and stamp, an (n, 2) array of
positions and the (n,) pose stamps, without rclpy building a Python object per pose; and the
reverse for a planar path (`serialize_planar_path`: the message rclpy would serialize, packed with
struct, for publishing raw).

rclpy's deserialisation of a Path costs ~30 us per pose (a 300,000-pose path held a controller's
executor for more than 8 s); reading the positions straight out of the bytes with numpy costs
well under a microsecond per pose, and the pose count is read first, so a path longer than the
caller's limit is refused before any conversion.

Layout (plain CDR, XCDR1, as rmw_fastrtps writes ROS messages): a 4-byte encapsulation header
(0x0001 little-endian, 0x0000 big-endian), then, aligned relative to the end of that header:
header.stamp (int32 sec, uint32 nanosec), header.frame_id (uint32 length incl. NUL, bytes), the
pose count (uint32), and per pose a Header the same way and 7 float64 (position x y z,
orientation x y z w) aligned to 8. When every pose's frame_id has the same length (the usual case:
all "map" or all ""), the poses after the first are equally spaced and read as one strided array;
otherwise they are walked one by one.
"""
from __future__ import annotations

import functools
import math
import struct
from typing import NamedTuple

import numpy as np

from usv_common.cdr import LITTLE_ENDIAN_HEADER, align, byte_order
from usv_core.errors import UsvError


class PathMessageError(UsvError, ValueError):
    """A serialized nav_msgs/Path that is malformed or longer than allowed; the message says which."""


class PathArrays(NamedTuple):
    frame: str             # header.frame_id
    stamp_ns: int          # header.stamp, ns
    points: np.ndarray     # (n, 2) pose positions, m
    stamps_ns: np.ndarray  # (n,) int64 pose header stamps, ns


def path_points(raw: bytes, max_poses: int) -> PathArrays:
    """The frame, stamp, positions and pose stamps of the serialized nav_msgs/Path `raw`.

    PathMessageError if it has more than `max_poses` poses (checked before anything else is read),
    an encapsulation other than plain CDR, or bytes that do not add up to a Path.
    """
    order = byte_order(raw, PathMessageError)
    body = memoryview(raw)[4:]
    u32 = struct.Struct(order + "I")

    def string_end(offset: int) -> int:                        # the offset after the string at `offset`
        length = u32.unpack_from(body, offset)[0]
        if length < 1 or offset + 4 + length > len(body):
            raise PathMessageError(f"malformed nav_msgs/Path: a string of length {length} at byte {offset}")
        return offset + 4 + length

    try:
        offset = string_end(8)                                 # after header.stamp: header.frame_id
        frame = bytes(body[12:offset - 1]).decode("utf-8", "replace")
        sec, nanosec = struct.unpack_from(order + "iI", body, 0)
        offset = align(offset, 4)
        count = u32.unpack_from(body, offset)[0]
        offset += 4
        if count > max_poses:
            raise PathMessageError(f"a path of {count} poses is longer than the {max_poses} accepted")
        points, stamps = np.empty((count, 2)), np.empty(count, np.int64)
        done = 0
        while done < count:
            if _uniform(body, offset, order, points[done:], stamps[done:]):   # the rest equally spaced
                offset = len(body)
                break
            offset = align(offset, 4)
            pose_sec, pose_nanosec = struct.unpack_from(order + "iI", body, offset)
            stamps[done] = pose_sec * 1_000_000_000 + pose_nanosec
            xy = align(string_end(offset + 8), 8)              # after this pose's stamp and frame_id
            points[done] = struct.unpack_from(order + "2d", body, xy)
            offset, done = xy + 56, done + 1
    except struct.error as exc:
        raise PathMessageError(f"malformed nav_msgs/Path: truncated ({exc})") from None
    if offset > len(body):
        raise PathMessageError(f"malformed nav_msgs/Path: truncated, its {count} poses need {offset - len(body)} "
                               "bytes more")
    if offset < len(body):
        raise PathMessageError(f"malformed nav_msgs/Path: {len(body) - offset} bytes after its {count} poses")
    return PathArrays(frame, sec * 1_000_000_000 + nanosec, points, stamps)


def _uniform(body, offset: int, order: str, out: np.ndarray, stamps: np.ndarray) -> bool:
    """Read len(out) poses from `offset` into `out` (positions) and `stamps` (ns) if they start
    8-aligned, are equally spaced (every frame_id of one length) and end exactly at the end of
    `body`; else False, nothing read."""
    if offset % 8 or offset + 12 > len(body):
        return False
    flen = struct.unpack_from(order + "I", body, offset + 8)[0]
    xy = align(12 + flen, 8)
    stride = xy + 56
    if offset + len(out) * stride != len(body):
        return False
    if np.any(np.ndarray((len(out),), order + "u4", body, offset + 8, (stride,)) != flen):
        return False
    out[:] = np.ndarray((len(out), 2), order + "f8", body, offset + xy, (stride, 8))
    stamps[:] = (np.ndarray((len(out),), order + "i4", body, offset, (stride,)).astype(np.int64) * 1_000_000_000
                 + np.ndarray((len(out),), order + "u4", body, offset + 4, (stride,)))
    return True


@functools.lru_cache(maxsize=16)
def _planar_path_struct(name: bytes, n: int) -> struct.Struct:
    """The layout of a Path of n poses all in the frame `name` (NUL included) as one struct: the
    header, the pose count, then per pose its header and its 7 float64, with the padding between."""
    header = 12 + len(name)                           # stamp, frame_id length, frame_id
    fmt = f"<iII{len(name)}s{align(header, 4) - header}xI"
    offset = align(header, 4) + 4
    for _ in range(n):
        xy_at = align(offset + header, 8)
        fmt += f"iII{len(name)}s{xy_at - offset - header}x7d"
        offset = xy_at + 56
    return struct.Struct(fmt)


def serialize_planar_path(frame: str, stamp_ns: int, stamps_ns, xy, yaw) -> bytes:
    """The plain little-endian CDR of a nav_msgs/Path whose poses all have `frame`, stamps
    `stamps_ns` (ns), positions `xy` ((n, 2), m; z = 0) and yaw `yaw` (rad; orientation
    (0, 0, sin(yaw / 2), cos(yaw / 2)), as usv_common.geometry.yaw_to_quaternion): the message
    rclpy would serialize, in as many bytes, with zero padding (test_path_cdr); one struct pack."""
    name = frame.encode() + b"\x00"
    values = [*divmod(int(stamp_ns), 1_000_000_000), len(name), name, len(xy)]
    for t, (x, y), a in zip(np.asarray(stamps_ns).tolist(), np.asarray(xy, float).tolist(),
                            np.asarray(yaw, float).tolist()):
        values += (*divmod(int(t), 1_000_000_000), len(name), name, x, y, 0.0, 0.0, 0.0,
                   math.sin(0.5 * a), math.cos(0.5 * a))
    return LITTLE_ENDIAN_HEADER + _planar_path_struct(name, len(xy)).pack(*values)
