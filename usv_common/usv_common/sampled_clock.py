"""Sim time for a node that reads its clock only now and then (the planner, the map loader).

With `use_sim_time`, rclpy subscribes every node to /clock and runs a Python callback for each
message: the plant publishes /clock at every step, ~1,700 times per wall second at 17x real time,
and a node on a multi-threaded executor spends about half a core doing nothing else. A
`SampledSimClock` removes that subscription from the node and reads /clock from a hidden node that
is never spun instead: a best-effort depth-1 reader keeps only the latest sample, and `now()` takes
it, so no Python runs per /clock message. Stamps are the latest sim time, as before; without
`use_sim_time` `now()` is the node's own clock.
"""
from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rosgraph_msgs.msg import Clock

CLOCK_TOPIC = "/clock"


class SampledSimClock:
    """See the module docstring. Call `destroy()` before the node is destroyed."""

    def __init__(self, node: Node):
        self._clock = node.get_clock()
        self._reader = None
        self._sub = None
        if not node.get_parameter("use_sim_time").value:
            return
        for sub in list(node.subscriptions):
            if sub.topic_name == CLOCK_TOPIC:
                node.destroy_subscription(sub)
        self._reader = Node(f"_{node.get_name()}_clock", namespace=node.get_namespace(),
                            context=node.context, enable_rosout=False,
                            start_parameter_services=False, use_global_arguments=False)
        qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.BEST_EFFORT)
        self._sub = self._reader.create_subscription(Clock, CLOCK_TOPIC, lambda _msg: None, qos)

    def now(self) -> Time:
        """The latest sim time on /clock (0 before the first), or the node's clock without sim time."""
        if self._sub is not None:
            latest = None
            while (taken := self._sub.handle.take_message(Clock, False)) is not None:
                latest = taken[0]
            if latest is not None:
                self._clock.set_ros_time_override(Time.from_msg(latest.clock))
        return self._clock.now()

    def destroy(self) -> None:
        if self._reader is not None:
            self._reader.destroy_node()
            self._reader, self._sub = None, None
