"""nav_msgs/Path as received raw (serialized CDR) -> the frame and an (n, 2) array of positions,
without rclpy building a Python object per pose.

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

import struct

import numpy as np

from usv_core.errors import UsvError

_ORDER = {b"\x00\x00": ">", b"\x00\x01": "<"}   # CDR_BE, CDR_LE


class PathMessageError(UsvError, ValueError):
    """A serialized nav_msgs/Path that is malformed or longer than allowed; the message says which."""


def _align(offset: int, n: int) -> int:
    return (offset + n - 1) // n * n


def path_points(raw: bytes, max_poses: int) -> tuple[str, np.ndarray]:
    """(header.frame_id, positions (n, 2) in m) of the serialized nav_msgs/Path `raw`.

    PathMessageError if it has more than `max_poses` poses (checked before anything else is read),
    an encapsulation other than plain CDR, or bytes that do not add up to a Path.
    """
    order = _ORDER.get(bytes(raw[:2]))
    if order is None:
        raise PathMessageError(f"unsupported CDR encapsulation 0x{bytes(raw[:2]).hex()} (plain CDR expected)")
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
        offset = _align(offset, 4)
        count = u32.unpack_from(body, offset)[0]
        offset += 4
        if count > max_poses:
            raise PathMessageError(f"a path of {count} poses is longer than the {max_poses} accepted")
        points = np.empty((count, 2))
        done = 0
        while done < count:
            if _uniform(body, offset, order, points[done:]):   # the rest equally spaced: one read
                offset = len(body)
                break
            xy = _align(string_end(_align(offset, 4) + 8), 8)   # after this pose's stamp and frame_id
            points[done] = struct.unpack_from(order + "2d", body, xy)
            offset, done = xy + 56, done + 1
    except struct.error as exc:
        raise PathMessageError(f"malformed nav_msgs/Path: truncated ({exc})") from None
    if offset > len(body):
        raise PathMessageError(f"malformed nav_msgs/Path: truncated, its {count} poses need {offset - len(body)} "
                               "bytes more")
    if offset < len(body):
        raise PathMessageError(f"malformed nav_msgs/Path: {len(body) - offset} bytes after its {count} poses")
    return frame, points


def _uniform(body, offset: int, order: str, out: np.ndarray) -> bool:
    """Read len(out) poses from `offset` into `out` if they start 8-aligned, are equally spaced
    (every frame_id of one length) and end exactly at the end of `body`; else False, nothing read."""
    if offset % 8 or offset + 12 > len(body):
        return False
    flen = struct.unpack_from(order + "I", body, offset + 8)[0]
    xy = _align(12 + flen, 8)
    stride = xy + 56
    if offset + len(out) * stride != len(body):
        return False
    if np.any(np.ndarray((len(out),), order + "u4", body, offset + 8, (stride,)) != flen):
        return False
    out[:] = np.ndarray((len(out), 2), order + "f8", body, offset + xy, (stride, 8))
    return True
