#!/usr/bin/env python3
"""Benchmark: what the plant's per-step /tf costs, beside the rest of its per-step publishing.

A plant_simulator node (lock-step, never stepped) in this process; a raw subscriber to /tf,
/usv/odom and /clock in another process (as the recorder listens), on a domain of its own.
Each call is timed alone, the two kinds alternating, `--gap` ms apart (a lock-step run steps a
few hundred times a second, so the subscriber keeps up as it does in a run):
  with     PlantSimulatorNode._publish_state(): /clock, /usv/odom and /tf, as every step does;
  without  the same call with the /tf publisher swapped for one that drops the message (the
           TransformStamped is still filled in).
Prints the 10th / 50th / 90th percentile of the microseconds per call of both, and the
difference of the medians: what publishing /tf adds to a step.

    source scripts/env.sh && python scripts/benchmark_tf.py [--calls 2000] [--gap 2]
"""
from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import time

from usv_common import transport

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
transport.select_profile()  # loopback transports, the listener too (it inherits the environment)

LISTENER = """
import rclpy, sys
from rclpy.node import Node
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage
from usv_common.qos import CLOCK, RELIABLE
rclpy.init()
n = Node("tf_benchmark_listener")
for cls, topic, qos in ((TFMessage, "/tf", RELIABLE), (Odometry, "/usv/odom", RELIABLE), (Clock, "/clock", CLOCK)):
    n.create_subscription(cls, topic, lambda data: None, qos, raw=True)
print("ready", flush=True)
try:
    rclpy.spin(n)
except KeyboardInterrupt:
    pass
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--gap", type=float, default=2.0, help="ms between calls")
    args = ap.parse_args()
    import domain_coordinator
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from usv_sim_pkg.plant_simulator_node import PlantSimulatorNode

    with domain_coordinator.domain_id() as domain:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
        listener = subprocess.Popen([sys.executable, "-c", LISTENER], env=env, stdout=subprocess.PIPE, text=True)
        assert listener.stdout.readline().strip() == "ready"
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain)
        plant = PlantSimulatorNode(context=ctx, parameter_overrides=[Parameter("odom_republish_period", value=60.0)])
        deadline = time.monotonic() + 10.0
        while plant.count_subscribers("/tf") < 1 and time.monotonic() < deadline:
            time.sleep(0.05)

        class Dropped:
            def publish(self, _msg):
                pass

        real, dropped = plant._tf_pub, Dropped()

        def without_tf():
            plant._tf_pub = dropped
            plant._publish_state()
            plant._tf_pub = real

        times = {"with": [], "without": []}
        for _ in range(args.calls):
            for name, fn in (("with", plant._publish_state), ("without", without_tf)):
                t0 = time.perf_counter()
                fn()
                times[name].append((time.perf_counter() - t0) * 1e6)
                time.sleep(args.gap * 1e-3)
        plant.destroy_node()
        rclpy.try_shutdown(context=ctx)
        listener.send_signal(signal.SIGINT)
        listener.wait(timeout=10)
    load = os.getloadavg()[0]
    print(f"/tf benchmark: {args.calls} calls each, {args.gap:g} ms apart, a raw subscriber in another "
          f"process; load {load:.2f}")
    medians = {}
    for name, label in (("with", "/clock + /usv/odom + /tf (_publish_state)"),
                        ("without", "the same, /tf not published")):
        p10, p50, p90 = (statistics.quantiles(times[name], n=10)[i] for i in (0, 4, 8))
        medians[name] = p50
        print(f"  {label:42s} p10 {p10:6.1f}  p50 {p50:6.1f}  p90 {p90:6.1f} us per call")
    print(f"  /tf adds {medians['with'] - medians['without']:.1f} us per step "
          f"({medians['with'] / medians['without']:.2f} x the publishing without it)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
