"""Publish one long nav_msgs/Path on /usv/reference_path (latched) from its own process, built
straight as CDR bytes with numpy (rclpy would need seconds to build 10^6 PoseStamped objects).

    python path_publisher.py --domain D --poses N [--spacing M]

The path runs along +x from the origin, a pose every `spacing` m, frame "map". Prints
"published" once the controller's subscription is matched and the path is out, then waits for a
line on stdin (or EOF) and exits.
"""
from __future__ import annotations

import argparse
import struct
import sys
import time

import numpy as np

# the nav_msgs/Path layout of usv_common.path_cdr: poses after the first are 72 bytes each
_POSE = np.dtype([("sec", "<i4"), ("nanosec", "<u4"), ("frame_len", "<u4"), ("frame", "S4"),
                  ("pose", "<f8", (7,))])


def path_cdr(xy: np.ndarray) -> bytes:
    """The plain-CDR (little-endian) bytes rmw_fastrtps sends for a nav_msgs/Path in frame "map"
    whose poses (each in frame "map", stamp 0, orientation w = 1) are at the points `xy` (n, 2)."""
    n = len(xy)
    head = b"\x00\x01\x00\x00" + struct.pack("<iiI4sI", 0, 0, 4, b"map\0", n)
    if n == 0:
        return head
    first = struct.pack("<iiI4s4x7d", 0, 0, 4, b"map\0", xy[0, 0], xy[0, 1], 0.0, 0.0, 0.0, 0.0, 1.0)
    rest = np.zeros(n - 1, _POSE)
    rest["frame_len"], rest["frame"] = 4, b"map\0"
    rest["pose"][:, :2] = xy[1:]
    rest["pose"][:, 6] = 1.0
    return head + first + rest.tobytes()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--poses", type=int, required=True)
    ap.add_argument("--spacing", type=float, default=0.05)
    a = ap.parse_args(argv)
    import rclpy
    from nav_msgs.msg import Path
    from rclpy.context import Context
    from rclpy.node import Node
    from usv_common.qos import LATCHED
    ctx = Context()
    rclpy.init(context=ctx, domain_id=a.domain)
    node = Node("long_path_publisher", context=ctx)
    pub = node.create_publisher(Path, "/usv/reference_path", LATCHED)
    xy = np.zeros((a.poses, 2))
    xy[:, 0] = np.arange(a.poses) * a.spacing
    raw = path_cdr(xy)
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    pub.publish(raw)
    print(f"published {a.poses} poses ({len(raw)} bytes)", flush=True)
    sys.stdin.readline()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    return 0


if __name__ == "__main__":
    sys.exit(main())
