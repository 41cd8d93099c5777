#!/usr/bin/env python3
"""Benchmark: recorder throughput and loss.

1. writer  — usv_core.recording.BagWriter alone (no ROS): messages/s and MB/s it can write
             (zstd chunks, flushed every 0.1 s as the recorder does).
2. graph   — the recorder started with `ros2 run usv_sim_pkg recorder` (its own process) records
             `--topics` topics that this process publishes (nav_msgs/Odometry, ~0.7 kB, QoS
             usv_common.qos.RELIABLE like the graph's streams) at an aggregate rate of R msg/s for
             `--duration` s; then SIGINT, and the bag is read back: loss = sent - recorded.

    source scripts/env.sh && python scripts/benchmark_recorder.py [--rates 2000 5000 10000 12000] [--duration 5]

Target: no loss at 2,000 msg/s aggregate.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from usv_common import transport

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
transport.select_profile()  # loopback transports (unless the caller opted into the network)
TICK_HZ = 500.0


def _odometry(seq: int):
    from nav_msgs.msg import Odometry
    msg = Odometry()
    msg.header.frame_id = "map"
    msg.child_frame_id = str(seq)
    msg.pose.pose.position.x = float(seq)
    return msg


def bench_writer(tmp: Path, count: int) -> tuple[float, float]:
    from rclpy.serialization import serialize_message
    from usv_core.recording.writer import BagWriter
    data = serialize_message(_odometry(0))
    with BagWriter(tmp / "writer_bag", flush_period=0.1) as w:
        w.add_topic("/odom", "nav_msgs/msg/Odometry")
        t0 = time.perf_counter()
        for i in range(count):
            w.write("/odom", 1_000_000 + i * 1000, data)
        wall = time.perf_counter() - t0
    return count / wall, count * len(data) / wall / 1e6


def bench_graph(tmp: Path, rate: float, duration: float, n_topics: int, domain: int) -> dict:
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from usv_common.qos import RELIABLE
    from usv_core.recording.reader import BagReader

    topics = [f"/bench/t{i}" for i in range(n_topics)]
    bag = tmp / f"graph_{int(rate)}"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    topic_list = "[" + ", ".join(f"'{t}'" for t in topics) + "]"
    proc = subprocess.Popen(["ros2", "run", "usv_sim_pkg", "recorder", "--ros-args", "-p", f"output:={bag}",
                             "-p", f"topics:={topic_list}", "-p", "discovery_period:=0.1",
                             "--log-level", "warn"], env=env)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = Node("bench_source", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    pubs = [node.create_publisher(Odometry, t, RELIABLE) for t in topics]
    sent = [0] * n_topics
    try:
        deadline = time.monotonic() + 60
        while not all(p.get_subscription_count() >= 1 for p in pubs):
            if time.monotonic() > deadline or proc.poll() is not None:
                raise SystemExit("the recorder did not subscribe to the benchmark topics")
            executor.spin_once(timeout_sec=0.05)
        total = int(rate * duration)
        t_start = time.perf_counter()

        def tick():
            # catch up on the schedule: messages due by now, round-robin over the topics
            due = min(total, int((time.perf_counter() - t_start) * rate))
            while sum(sent) < due:
                i = sum(sent) % n_topics
                pubs[i].publish(_odometry(sent[i]))
                sent[i] += 1

        timer = node.create_timer(1.0 / TICK_HZ, tick)
        while sum(sent) < total and time.perf_counter() - t_start < duration * 3 + 10:
            executor.spin_once(timeout_sec=0.01)
        pub_wall = time.perf_counter() - t_start
        timer.cancel()
        drain_until = time.monotonic() + 1.0
        while time.monotonic() < drain_until:  # let the recorder empty its queues
            executor.spin_once(timeout_sec=0.05)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    with BagReader(bag) as r:
        counts = {t: info.message_count for t, info in r.topics().items()}
        gaps = 0
        for t in topics:
            seq = [int(m.child_frame_id) for _, _, m in r.decoded([t])]
            gaps += sum(1 for a, b in zip(seq, seq[1:]) if b != a + 1)
    recorded = sum(counts.get(t, 0) for t in topics)
    return {"sent": sum(sent), "recorded": recorded, "achieved_rate": sum(sent) / pub_wall, "gaps": gaps,
            "bag_mb": sum(f.stat().st_size for f in bag.iterdir()) / 1e6}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rates", type=float, nargs="+", default=[2000.0, 5000.0, 10000.0, 12000.0],
                        help="aggregate publish rates, msg/s (default 2000 5000 10000 12000)")
    parser.add_argument("--duration", type=float, default=5.0, help="seconds per rate (default 5)")
    parser.add_argument("--topics", type=int, default=10, help="number of topics (default 10)")
    parser.add_argument("--writer-count", type=int, default=200_000, help="messages for the writer-only run")
    args = parser.parse_args()
    import domain_coordinator
    print(f"recorder benchmark; machine load now {os.getloadavg()[0]:.2f} (2 cores shared: numbers are indicative)")
    with tempfile.TemporaryDirectory(prefix="usv-bench-rec-") as tmp:
        tmp = Path(tmp)
        mps, mbs = bench_writer(tmp, args.writer_count)
        print(f"  writer alone: {mps:,.0f} msg/s ({mbs:.1f} MB/s) of nav_msgs/Odometry (~0.7 kB), zstd, flush 0.1 s")
        for rate in args.rates:
            with domain_coordinator.domain_id() as domain:
                r = bench_graph(tmp, rate, args.duration, args.topics, domain)
            loss = r["sent"] - r["recorded"]
            print(f"  graph {rate:6.0f} msg/s target on {args.topics} topics: published {r['sent']} at "
                  f"{r['achieved_rate']:,.0f} msg/s, recorded {r['recorded']}, lost {loss} "
                  f"({100.0 * loss / max(1, r['sent']):.2f} %), sequence gaps {r['gaps']}, bag {r['bag_mb']:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
