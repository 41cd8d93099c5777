"""Sim time for a node that reads its clock only now and then (the planner, the map loader, the
mission manager, the lock-step controller).

With `use_sim_time`, rclpy subscribes every node to /clock and runs a Python callback for each
message: the plant publishes /clock at every step, ~1,700 times per wall second at 17x real time,
and a node on a multi-threaded executor spends about half a core doing nothing else. A
`SampledSimClock` removes that subscription from the node and reads /clock with a `ClockReader`
instead (a hidden node that is never spun: a best-effort depth-1 reader keeps only the latest
sample, and `now()` takes it), so no Python runs per /clock message. Stamps are the latest sim time, as before; without
`use_sim_time` `now()` is the node's own clock.
"""
from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rosgraph_msgs.msg import Clock

CLOCK_TOPIC = "/clock"


class ClockReader:
    """The latest /clock sample, on demand: a hidden node (no rosout, no parameter services) with a
    best-effort depth-1 /clock subscription that is never spun. Call `destroy()` when done."""

    def __init__(self, name: str, context=None, namespace: str | None = None):
        self._node = Node(name, namespace=namespace, context=context, enable_rosout=False,
                          start_parameter_services=False, use_global_arguments=False)
        qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.BEST_EFFORT)
        self._sub = self._node.create_subscription(Clock, CLOCK_TOPIC, lambda _msg: None, qos)

    def latest(self) -> Time | None:
        """The newest sim time received since the last call (None: none)."""
        latest = None
        while (taken := self._sub.handle.take_message(Clock, False)) is not None:
            latest = taken[0]
        return Time.from_msg(latest.clock) if latest is not None else None

    def destroy(self) -> None:
        self._node.destroy_node()


class SampledSimClock:
    """See the module docstring. Call `destroy()` before the node is destroyed."""

    def __init__(self, node: Node):
        self._clock = node.get_clock()
        self._reader = None
        if not node.get_parameter("use_sim_time").value:
            return
        for sub in list(node.subscriptions):
            if sub.topic_name == CLOCK_TOPIC:
                node.destroy_subscription(sub)
        self._reader = ClockReader(f"_{node.get_name()}_clock", node.context, node.get_namespace())

    def now(self) -> Time:
        """The latest sim time on /clock (0 before the first), or the node's clock without sim time."""
        if self._reader is not None and (latest := self._reader.latest()) is not None:
            self._clock.set_ros_time_override(latest)
        return self._clock.now()

    def destroy(self) -> None:
        if self._reader is not None:
            self._reader.destroy()
            self._reader = None
