"""What the hand-written CDR readers and writers (usv_common.path_cdr, usv_common.odometry_cdr)
share: plain CDR (XCDR1) as rmw_fastrtps writes ROS messages, a 4-byte encapsulation header and
every field aligned to its size relative to the end of that header."""
from __future__ import annotations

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
