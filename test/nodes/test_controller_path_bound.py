"""The cost of a path update is bounded: a /usv/reference_path of 10^6 poses (more than
usv_core.limits.MAX_PATH_POSES) is refused with an error naming the limit before it is converted,
and one of MAX_PATH_POSES poses is read straight from its bytes (usv_common.path_cdr) - in both
cases the controller, its own process, keeps answering odometry that arrives at the control rate
(10 Hz) while the path arrives; the longest gap between two answers (the stall) is printed.
Before the bound, rclpy's deserialisation of a 10^6-pose path held the executor 77 s (measured
with this test's harness on the old controller, a loaded 2-core machine).
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path as FsPath

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message

from conftest import spin_until
from path_publisher import path_cdr
from usv_common.path_cdr import PathMessageError, path_points
from usv_common.qos import LATCHED, RELIABLE
from usv_core.limits import MAX_PATH_POSES
from usv_interfaces.msg import ThrusterCommand

PUBLISHER = FsPath(__file__).resolve().parent / "path_publisher.py"
PERIOD_S = 0.1          # the control period: odometry at 10 Hz
#: s, longest allowed gap between two answers while a path arrives: what remains is the
#: middleware's copy of the raw bytes into the controller (~0.6 s for the 72 MB of 10^6 poses on
#: an idle 2-core machine, a few times that under load); before the bound a 10^6-pose path held
#: the controller 77 s.
MAX_STALL_S = 5.0


def _rclpy_path(xy, frames=("map",)) -> Path:
    p = Path()
    p.header.frame_id = frames[0]
    for i, (x, y) in enumerate(xy):
        ps = PoseStamped()
        ps.header.frame_id = frames[i % len(frames)]
        ps.pose.position.x, ps.pose.position.y = float(x), float(y)
        ps.pose.orientation.w = 1.0
        p.poses.append(ps)
    return p


@pytest.mark.parametrize("n", [0, 1, 2, 7])
@pytest.mark.parametrize("frames", [("map",), ("",), ("map", "base_link"), ("odom", "", "a_longer_frame")],
                         ids=["map", "empty", "two-frames", "three-frames"])
def test_path_cdr_reads_what_rclpy_writes(n, frames):
    xy = np.random.default_rng(n).normal(size=(n, 2)) * 1e3
    frame, points = path_points(serialize_message(_rclpy_path(xy, frames)), max_poses=10)
    assert frame == frames[0] and np.array_equal(points, xy.reshape(-1, 2))


def test_path_cdr_the_test_publisher_writes_a_path_rclpy_reads():
    xy = np.random.default_rng(1).normal(size=(5, 2))
    msg = deserialize_message(path_cdr(xy), Path)
    assert msg.header.frame_id == "map" and [p.header.frame_id for p in msg.poses] == ["map"] * 5
    assert np.array_equal([(p.pose.position.x, p.pose.position.y) for p in msg.poses], xy)


def test_path_cdr_refuses_without_converting():
    raw = serialize_message(_rclpy_path(np.zeros((11, 2)) + np.arange(11)[:, None]))
    with pytest.raises(PathMessageError, match="a path of 11 poses is longer than the 10 accepted"):
        path_points(raw, max_poses=10)
    for bad, message in ((raw[:-5], "truncated"), (raw + b"\0" * 8, "8 bytes after its 11 poses"),
                         (b"\x00\x06" + raw[2:], "unsupported CDR encapsulation 0x0006"),
                         (raw[:18], "a string of length 4 at byte 8"), (raw[:12], "truncated")):
        with pytest.raises(PathMessageError, match=message):
            path_points(bad, max_poses=100)


def _stall(ros_env, domain_id, tmp_path, poses: int, expect_in_log: str) -> tuple[float, int, str]:
    """Controller process + odometry at 10 Hz; a second process publishes a `poses`-pose path.
    Return (longest gap between two answers from 1 s before the path until the controller logged
    `expect_in_log` and 2 s more, answers in that window, the controller's log)."""
    log = tmp_path / "controller.log"
    ctrl = subprocess.Popen(["ros2", "run", "usv_control_pkg", "controller", "--ros-args", "-p", "mode:=traditional"],
                            env=ros_env, stdout=open(log, "w"), stderr=subprocess.STDOUT)
    import rclpy
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    peer = Node("path_bound_peer", context=ctx)
    answers: list[float] = []
    peer.create_subscription(ThrusterCommand, "/usv/thrust_cmd", lambda _: answers.append(time.monotonic()), RELIABLE)
    odom_pub = peer.create_publisher(Odometry, "/usv/odom", RELIABLE)
    path_pub = peer.create_publisher(Path, "/usv/reference_path", LATCHED)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(peer)
    publisher = None
    k = [0]

    def tick():
        odom = Odometry()
        odom.header.stamp.sec, odom.header.stamp.nanosec = divmod(k[0] * 100_000_000, 1_000_000_000)
        odom.header.frame_id, odom.child_frame_id = "map", "base_link"
        odom.pose.pose.position.y, odom.pose.pose.orientation.w = 1.0, 1.0
        odom.twist.twist.linear.x = 0.8
        odom_pub.publish(odom)
        k[0] += 1

    def run(seconds, until=lambda: False):
        end, next_tick = time.monotonic() + seconds, 0.0
        while time.monotonic() < end and not until():
            if time.monotonic() >= next_tick:
                tick()
                next_tick = time.monotonic() + PERIOD_S
            executor.spin_once(timeout_sec=0.005)
            assert ctrl.poll() is None, log.read_text()[-3000:]

    try:
        assert spin_until(executor, lambda: odom_pub.get_subscription_count() > 0
                          and path_pub.get_subscription_count() > 0, timeout=30), log.read_text()
        path_pub.publish(_rclpy_path(np.column_stack([np.arange(101.0), np.zeros(101)])))  # a short path first
        run(30, until=lambda: "tracking a 101-pose path" in log.read_text() and len(answers) > 10)
        assert "tracking a 101-pose path" in log.read_text(), log.read_text()
        start = time.monotonic()
        run(1.0)
        publisher = subprocess.Popen([sys.executable, str(PUBLISHER), "--domain", str(domain_id),
                                      "--poses", str(poses)], env=ros_env, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)
        run(90, until=lambda: expect_in_log in log.read_text())
        assert expect_in_log in log.read_text(), log.read_text()[-3000:]
        run(2.0)
        end = time.monotonic()
    finally:
        if publisher is not None:
            publisher.communicate("\n", timeout=30)
        executor.shutdown()
        peer.destroy_node()
        rclpy.try_shutdown(context=ctx)
        ctrl.terminate()
        ctrl.wait(timeout=20)
    window = [t for t in answers if start <= t <= end]
    gaps = np.diff([start, *window, end])
    return float(gaps.max()), len(window), log.read_text()


def test_controller_refuses_a_path_of_a_million_poses_and_keeps_answering(ros_env, domain_id, tmp_path):
    stall, answered, log = _stall(ros_env, domain_id, tmp_path, 1_000_000, "refused: a path of 1000000 poses")
    print(f"10^6-pose path refused: longest gap between answers {stall * 1e3:.0f} ms, {answered} answers")
    assert (f"/usv/reference_path refused: a path of 1000000 poses is longer than the {MAX_PATH_POSES} accepted "
            f"(usv_core.limits.MAX_PATH_POSES = {MAX_PATH_POSES}): no reference, zero thrust") in log
    assert stall < MAX_STALL_S, f"the controller stalled {stall:.2f} s"


def test_controller_takes_a_path_of_the_maximum_length_without_stalling(ros_env, domain_id, tmp_path):
    stall, answered, log = _stall(ros_env, domain_id, tmp_path, MAX_PATH_POSES,
                                  f"tracking a {MAX_PATH_POSES}-pose path")
    print(f"{MAX_PATH_POSES}-pose path taken: longest gap between answers {stall * 1e3:.0f} ms, {answered} answers")
    assert stall < MAX_STALL_S, f"the controller stalled {stall:.2f} s"
