"""A recorder that stalls (SIGSTOP, as under a CPU or disk hiccup) for 1 s while ten 200 Hz
streams (2,000 msg/s) are published with the graph's RELIABLE QoS loses nothing: every sample is
repaired from the writers' history once it runs again (with a history of 50, ~9 % were lost)."""
from __future__ import annotations

import signal
import subprocess
import time

from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from conftest import spin_until
from usv_common.qos import RELIABLE
from usv_core.recording.reader import BagReader

TOPICS = [f"/stream{i}" for i in range(10)]
RATE_HZ = 200.0      # per topic
STALL_S = 1.0


def test_a_one_second_recorder_stall_loses_nothing(ros_context, ros_env, tmp_path):
    bag = tmp_path / "bag"
    log = open(tmp_path / "recorder.log", "w")
    proc = subprocess.Popen(["ros2", "run", "usv_sim_pkg", "recorder", "--ros-args", "-p", f"output:={bag}",
                             "-p", f"topics:={TOPICS}", "-p", "discovery_period:=0.1"],
                            env=ros_env, stdout=log, stderr=subprocess.STDOUT)
    node = Node("stream_source", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    sent = {t: 0 for t in TOPICS}
    try:
        pubs = {t: node.create_publisher(Odometry, t, RELIABLE) for t in TOPICS}
        assert spin_until(executor, lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()),
                          timeout=30.0), (tmp_path / "recorder.log").read_text()

        def publish_all():
            for topic, pub in pubs.items():
                msg = Odometry()
                msg.child_frame_id = str(sent[topic])
                pub.publish(msg)
                sent[topic] += 1

        timer = node.create_timer(1.0 / RATE_HZ, publish_all)
        spin_until(executor, lambda: sent[TOPICS[0]] >= RATE_HZ, timeout=20.0)     # 1 s of traffic
        proc.send_signal(signal.SIGSTOP)
        stall_end = time.monotonic() + STALL_S
        spin_until(executor, lambda: time.monotonic() >= stall_end, timeout=STALL_S + 5.0)
        proc.send_signal(signal.SIGCONT)
        target = sent[TOPICS[0]] + RATE_HZ                                           # 1 s more
        spin_until(executor, lambda: sent[TOPICS[0]] >= target, timeout=20.0)
        node.destroy_timer(timer)
        executor.spin_once(timeout_sec=0.5)   # let the last samples go out and be acknowledged
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0, (tmp_path / "recorder.log").read_text()
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGCONT)
            proc.kill()
            proc.wait()
        log.close()
        executor.shutdown()
        node.destroy_node()

    with BagReader(bag) as r:
        got = {t: [] for t in TOPICS}
        for topic, _, msg in r.decoded(TOPICS):
            got[topic].append(int(msg.child_frame_id))
    for topic in TOPICS:
        assert got[topic] == list(range(sent[topic])), \
            f"{topic}: recorded {len(got[topic])} of {sent[topic]} (first gap at " \
            f"{next((i for i, s in enumerate(got[topic]) if s != i), len(got[topic]))})"
