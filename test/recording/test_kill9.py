"""kill -9 drill: the recorder (started with `ros2 run`) is killed while a 200 Hz stream is recorded;
the recovery command then yields a valid bag missing at most the last 0.5 s."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Header

from conftest import spin_until
from usv_common.qos import RELIABLE
from usv_core.recording.errors import RecordingError
from usv_core.recording.reader import BagReader

RATE_HZ = 200.0
MAX_LOSS_S = 0.5


def test_kill9_then_recover_loses_at_most_half_a_second(ros_context, ros_env, tmp_path):
    bag = tmp_path / "bag"
    log = open(tmp_path / "recorder.log", "w")
    proc = subprocess.Popen(["ros2", "run", "usv_sim_pkg", "recorder", "--ros-args", "-p", f"output:={bag}",
                             "-p", "topics:=['/beat']", "-p", "discovery_period:=0.1"],
                            env=ros_env, stdout=log, stderr=subprocess.STDOUT)
    node = Node("beat_source", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    try:
        pub = node.create_publisher(Header, "/beat", RELIABLE)
        assert spin_until(executor, lambda: pub.get_subscription_count() >= 1, timeout=30.0), \
            (tmp_path / "recorder.log").read_text()
        sent = []

        def beat():
            msg = Header(frame_id=str(len(sent)))
            ns = time.time_ns()
            msg.stamp.sec, msg.stamp.nanosec = divmod(ns, 1_000_000_000)
            pub.publish(msg)
            sent.append(ns)

        node.create_timer(1.0 / RATE_HZ, beat)
        spin_until(executor, lambda: len(sent) >= 2.0 * RATE_HZ, timeout=20.0)
        os.kill(proc.pid, signal.SIGKILL)
        kill_ns = time.time_ns()
        assert proc.wait(timeout=10) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        log.close()
        executor.shutdown()
        node.destroy_node()

    assert not (bag / "metadata.yaml").exists()  # the killed recorder could not close the bag
    with pytest.raises(RecordingError, match="is not a rosbag2 bag \\(no metadata.yaml\\)"):
        BagReader(bag)
    out = subprocess.run([sys.executable, "-m", "usv_core.recording.recover", str(bag)], env=ros_env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    with BagReader(bag) as r:
        msgs = [m for _, _, m in r.decoded(["/beat"])]
    seq = [int(m.frame_id) for m in msgs]
    assert seq == list(range(len(seq))), "recovered messages must be the contiguous start of the stream"
    last_ns = msgs[-1].stamp.sec * 1_000_000_000 + msgs[-1].stamp.nanosec
    loss_s = (kill_ns - last_ns) * 1e-9
    print(f"kill -9 after {len(sent)} messages: recovered {len(seq)}, last one {loss_s:.3f} s before the kill")
    assert loss_s <= MAX_LOSS_S
