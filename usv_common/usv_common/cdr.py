"""What the hand-written CDR readers and writers (usv_common.path_cdr, odometry_cdr, control_cdr,
plant_cdr) share: plain CDR (XCDR1) as rmw_fastrtps writes ROS messages, a 4-byte encapsulation
header and every field aligned to its size relative to the end of that header."""
from __future__ import annotations

import struct

#: the encapsulation header of plain little-endian CDR, as rclpy serializes
LITTLE_ENDIAN_HEADER = b"\x00\x01\x00\x00"
_ORDER = {b"\x00\x00": ">", b"\x00\x01": "<"}   # CDR_BE, CDR_LE


def align(offset: int, n: int) -> int:
    """`offset` rounded up to a multiple of `n`."""
    return (offset + n - 1) // n * n


def byte_order(raw, error: type[Exception]) -> str:
    """The struct byte-order character of the serialized message `raw`; `error` if its
    encapsulation is not plain CDR."""
    order = _ORDER.get(bytes(raw[:2]))
    if order is None:
        raise error(f"unsupported CDR encapsulation 0x{bytes(raw[:2]).hex()} (plain CDR expected)")
    return order


def read_stamp_ns(raw, error: type[Exception]) -> int:
    """The header stamp (ns) of the serialized message `raw`, one that begins with a std_msgs/Header
    or is one; `error` naming the problem if it is not plain CDR or too short for a stamp."""
    order = byte_order(raw, error)
    try:
        sec, nanosec = struct.unpack_from(order + "iI", raw, 4)
    except struct.error:
        raise error(f"truncated message: {len(raw)} bytes, a header stamp needs 12") from None
    return sec * 1_000_000_000 + nanosec


class Layout:
    """A message's plain-CDR struct format, built field by field in declaration order (little
    endian; offsets relative to the end of the encapsulation header, each field aligned to its
    size, the padding zero when packed)."""

    def __init__(self):
        self.fmt, self.offset = "<", 0

    def field(self, code: str, size: int, count: int = 1) -> Layout:
        """`count` fields of the struct code `code`, `size` bytes each."""
        start = align(self.offset, size)
        self.fmt += f"{start - self.offset}x{count}{code}" if start > self.offset else f"{count}{code}"
        self.offset = start + size * count
        return self

    def string(self, length: int) -> Layout:
        """A string of `length` bytes, its NUL included: a uint32 length, then the bytes."""
        self.field("I", 4)
        self.fmt += f"{length}s"
        self.offset += length
        return self

    def stamped(self, frame_length: int) -> Layout:
        """A std_msgs/Header: the stamp (int32 sec, uint32 nanosec), then the frame_id."""
        return self.field("i", 4).field("I", 4).string(frame_length)

    def struct(self) -> struct.Struct:
        return struct.Struct(self.fmt)
