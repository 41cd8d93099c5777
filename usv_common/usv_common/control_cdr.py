"""The controller's two per-step messages, usv_interfaces/ThrusterCommand and ControllerStatus,
serialized by hand for publishing raw: the bytes rclpy would serialize, without building a Python
message of 17 fields and converting it (a struct pack per message; test_control_cdr); and the
command read from its bytes, as the plant takes it.

Layout: plain CDR (XCDR1, usv_common.cdr), every field aligned to its size relative to the end of
the 4-byte encapsulation header; a string is a uint32 length including its NUL, then the bytes.
"""
from __future__ import annotations

import functools
import struct

from usv_common.cdr import LITTLE_ENDIAN_HEADER, Layout, align, byte_order
from usv_common.geometry import MessageError

#: ThrusterCommand with an empty frame_id (its NUL alone): the header, then left and right (N)
_COMMAND = Layout().stamped(1).field("d", 8, 2).struct()


def serialize_thruster_command(stamp_ns: int, left: float, right: float) -> bytes:
    """A usv_interfaces/ThrusterCommand stamped `stamp_ns` (ns), frame_id '', thrusts in N."""
    return LITTLE_ENDIAN_HEADER + _COMMAND.pack(*divmod(int(stamp_ns), 1_000_000_000), 1, b"\x00",
                                                float(left), float(right))


def read_thruster_command(raw) -> tuple[int, float, float]:
    """(stamp ns, left N, right N) of the serialized usv_interfaces/ThrusterCommand `raw` (any
    frame_id, either byte order); MessageError naming the problem if its bytes are not one."""
    order = byte_order(raw, MessageError)
    body = memoryview(raw)[4:]
    try:
        sec, nanosec, frame_len = struct.unpack_from(order + "iII", body, 0)
        thrust_at = align(12 + frame_len, 8)
        if frame_len < 1 or thrust_at + 16 != len(body):
            raise MessageError(f"malformed usv_interfaces/ThrusterCommand: {len(raw)} bytes for a frame id "
                               f"of {frame_len} bytes (expected {4 + thrust_at + 16})")
        left, right = struct.unpack_from(order + "2d", body, thrust_at)
    except struct.error as exc:
        raise MessageError(f"malformed usv_interfaces/ThrusterCommand: truncated ({exc})") from None
    return sec * 1_000_000_000 + nanosec, left, right


@functools.lru_cache(maxsize=64)
def _status_struct(frame: int, mode: int, message: int, solver_status: int) -> struct.Struct:
    """The layout of a ControllerStatus whose strings take these byte counts (NUL included)."""
    return (Layout().stamped(frame).string(mode)
            .field("?", 1).string(message)                # ok, message
            .field("d", 8, 5)          # solve_time, cost, cross_track_error, heading_error, nn_residual
            .string(solver_status).field("B", 1)          # solver_status, fallback
            .field("d", 8).field("?", 1)                  # progress, goal_reached
            .field("d", 8, 3)                             # commanded_left, commanded_right, lag
            .struct())


def serialize_controller_status(stamp_ns: int, frame_id: str, mode: str, ok: bool, message: str,
                                solve_time: float, cost: float, cross_track_error: float,
                                heading_error: float, nn_residual: float, solver_status: str,
                                fallback: int, progress: float, goal_reached: bool,
                                commanded_left: float, commanded_right: float, lag: float) -> bytes:
    """A usv_interfaces/ControllerStatus with these fields (units as in its .msg)."""
    strings = [s.encode() + b"\x00" for s in (frame_id, mode, message, solver_status)]
    frame, mode_b, message_b, status_b = strings
    layout = _status_struct(*(len(s) for s in strings))
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return LITTLE_ENDIAN_HEADER + layout.pack(
        sec, nanosec, len(frame), frame, len(mode_b), mode_b, bool(ok), len(message_b), message_b,
        float(solve_time), float(cost), float(cross_track_error), float(heading_error),
        float(nn_residual), len(status_b), status_b, int(fallback), float(progress),
        bool(goal_reached), float(commanded_left), float(commanded_right), float(lag))
