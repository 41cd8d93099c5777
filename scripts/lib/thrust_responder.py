#!/usr/bin/env python3
"""A minimal lock-step partner for plant_simulator: answers every /usv/odom with a constant
/usv/thrust_cmd carrying the same stamp (the demo's stand-in for the controller).

    python scripts/lib/thrust_responder.py [--left 60] [--right 60] [--min-subscribers 2]

It starts answering once its /usv/thrust_cmd publisher has `--min-subscribers` matched
subscriptions (the plant, plus the recorder), so a recorder started first sees the whole run.
Exits 0 on Ctrl-C / SIGTERM (usv_common.node_main.run_node).
"""
from __future__ import annotations

import argparse
import math
import os
import sys

# DDS discovery stays on this host whoever starts us (set before rclpy creates a participant);
# the domain is the graph's we answer (scripts/lib/graph.sh holds one).
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.node import Node  # noqa: E402

from usv_common.node_main import run_node  # noqa: E402
from usv_common.qos import RELIABLE  # noqa: E402
from usv_interfaces.msg import ThrusterCommand  # noqa: E402

NAME = "thrust_responder"


class ThrustResponder(Node):
    def __init__(self, left: float, right: float, min_subscribers: int, **kwargs):
        super().__init__(NAME, **kwargs)
        self.left, self.right, self.min_subscribers = left, right, min_subscribers
        self.answers = 0
        self._pub = self.create_publisher(ThrusterCommand, "/usv/thrust_cmd", RELIABLE)
        self.create_subscription(Odometry, "/usv/odom", self._on_odom, RELIABLE)
        self.get_logger().info(f"answering /usv/odom with left {left} N, right {right} N once "
                               f"{min_subscribers} subscriber(s) listen on /usv/thrust_cmd")

    def _on_odom(self, msg: Odometry) -> None:
        if self._pub.get_subscription_count() < self.min_subscribers:
            return
        cmd = ThrusterCommand()
        cmd.header.stamp = msg.header.stamp
        cmd.left, cmd.right = self.left, self.right
        self._pub.publish(cmd)
        self.answers += 1


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--left", type=float, default=60.0, help="left thrust, N (default 60)")
    parser.add_argument("--right", type=float, default=60.0, help="right thrust, N (default 60)")
    parser.add_argument("--min-subscribers", type=int, default=2,
                        help="matched /usv/thrust_cmd subscriptions before answering (default 2)")
    args, ros_args = parser.parse_known_args(argv)
    if not (math.isfinite(args.left) and math.isfinite(args.right)):
        parser.error("--left and --right must be finite")
    return run_node(lambda: ThrustResponder(args.left, args.right, args.min_subscribers), NAME,
                    [sys.argv[0], *ros_args])


if __name__ == "__main__":
    sys.exit(main())
