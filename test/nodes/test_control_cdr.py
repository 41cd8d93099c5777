"""usv_common.control_cdr: the hand-serialized ThrusterCommand and ControllerStatus are the messages
rclpy would serialize (its deserialization of our bytes gives the message, in as many bytes), and
a command read from its bytes gives rclpy's fields."""
from __future__ import annotations

import math
import struct

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from usv_common.cdr import read_stamp_ns
from usv_common.control_cdr import (read_thruster_command, serialize_controller_status,
                                    serialize_thruster_command)
from usv_common.geometry import MessageError, ns_to_time
from usv_interfaces.msg import ControllerStatus, ThrusterCommand

STAMPS = (0, 1, 999_999_999, 1_000_000_000, 2_213_300_000_000, 2**31 * 1_000_000_000 - 1)


@pytest.mark.parametrize("stamp_ns", STAMPS)
@pytest.mark.parametrize("thrust", [(0.0, 0.0), (37.25, -12.5), (math.inf, -0.0), (1e-300, 100.0)])
def test_a_thruster_command_is_rclpys(stamp_ns, thrust):
    msg = ThrusterCommand()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.left, msg.right = thrust
    raw = serialize_thruster_command(stamp_ns, *thrust)
    assert len(raw) == len(serialize_message(msg))
    assert deserialize_message(raw, ThrusterCommand) == msg


STRINGS = [("map", "rbf_ftc", "", "success"),
           ("", "traditional", "stale odometry: stamp 1.000 s is older than the last answered 2.000 s",
            "ACADOS_MAXITER"),
           ("map", "rbf", "ü — non-ASCII", "x"),
           ("a" * 3, "b" * 4, "c" * 5, "d" * 6)]


@pytest.mark.parametrize("stamp_ns", STAMPS[::2])
@pytest.mark.parametrize("strings", STRINGS)
@pytest.mark.parametrize("flags", [(True, 0, False), (False, 2, True), (False, 1, False)])
def test_a_controller_status_is_rclpys(stamp_ns, strings, flags):
    frame, mode, message, solver_status = strings
    ok, fallback, goal = flags
    numbers = dict(solve_time=0.000183, cost=12.5, cross_track_error=-0.25, heading_error=3.1,
                   nn_residual=math.nan, progress=1674.7, commanded_left=50.0,
                   commanded_right=-7.75, lag=math.inf)
    msg = ControllerStatus()
    msg.header.stamp, msg.header.frame_id = ns_to_time(stamp_ns), frame
    msg.mode, msg.ok, msg.message, msg.solver_status = mode, ok, message, solver_status
    msg.fallback, msg.goal_reached = fallback, goal
    for name, value in numbers.items():
        setattr(msg, name, value)
    raw = serialize_controller_status(stamp_ns, frame, mode, ok, message,
                                      numbers["solve_time"], numbers["cost"],
                                      numbers["cross_track_error"], numbers["heading_error"],
                                      numbers["nn_residual"], solver_status, fallback,
                                      numbers["progress"], goal, numbers["commanded_left"],
                                      numbers["commanded_right"], numbers["lag"])
    assert len(raw) == len(serialize_message(msg))
    back = deserialize_message(raw, ControllerStatus)
    assert math.isnan(back.nn_residual)
    back.nn_residual = msg.nn_residual = 0.0   # NaN != NaN
    assert back == msg


@pytest.mark.parametrize("stamp_ns", STAMPS[::2])
@pytest.mark.parametrize("frame", ["", "base_link", "ü", "abcdefgh"])
@pytest.mark.parametrize("thrust", [(0.0, -0.0), (37.25, -12.5), (-math.inf, 1e-300)])
def test_a_thruster_command_is_read_from_rclpys_bytes(stamp_ns, frame, thrust):
    msg = ThrusterCommand()
    msg.header.stamp, msg.header.frame_id = ns_to_time(stamp_ns), frame
    msg.left, msg.right = thrust
    assert read_thruster_command(serialize_message(msg)) == (stamp_ns, *thrust)
    assert read_stamp_ns(serialize_message(msg), MessageError) == stamp_ns


def test_a_big_endian_thruster_command_is_read():
    frame = b"map\x00"
    raw = b"\x00\x00\x00\x00" + struct.pack(">iII4s2d", 7, 250_000_000, len(frame), frame, 12.5, -3.0)
    assert read_thruster_command(raw) == (7_250_000_000, 12.5, -3.0)
    assert read_stamp_ns(raw, MessageError) == 7_250_000_000


@pytest.mark.parametrize("raw, words", [
    (serialize_thruster_command(5, 1.0, 2.0)[:-1], "ThrusterCommand"),        # one byte short
    (serialize_thruster_command(5, 1.0, 2.0) + b"\x00" * 8, "expected 36"),  # another message's bytes
    (b"\x00\x01\x00\x00\x00", "truncated"),
    (b"\x00\x03\x00\x00" + bytes(24), "encapsulation"),                     # not plain CDR
])
def test_bytes_that_are_no_thruster_command_are_refused_by_name(raw, words):
    with pytest.raises(MessageError, match=words):
        read_thruster_command(raw)


def test_a_stamp_needs_its_bytes():
    with pytest.raises(MessageError, match="truncated message: 9 bytes"):
        read_stamp_ns(b"\x00\x01\x00\x00" + bytes(5), MessageError)
