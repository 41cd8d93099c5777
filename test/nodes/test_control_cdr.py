"""usv_common.control_cdr: the hand-serialized ThrusterCommand and ControllerStatus are the messages
rclpy would serialize (its deserialization of our bytes gives the message, in as many bytes)."""
from __future__ import annotations

import math

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from usv_common.control_cdr import serialize_controller_status, serialize_thruster_command
from usv_common.geometry import ns_to_time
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
