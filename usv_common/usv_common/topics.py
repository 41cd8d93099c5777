"""What the graph's generic listeners (recorder, foxglove_bridge) share: the message class of a
type name, a subscription QoS every publisher matches, and the `topics` parameter's check."""
from __future__ import annotations

import importlib
from typing import Iterable

from rclpy.exceptions import NameValidationException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.validate_full_topic_name import validate_full_topic_name

from usv_core.errors import ConfigError


def message_class(type_name: str):
    """The Python class of 'pkg/msg/Type' (ImportError / AttributeError if not installed)."""
    pkg, sub, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{sub}"), name)


def subscription_qos(offered: list[QoSProfile], depth: int) -> QoSProfile:
    """A subscription QoS that matches every offered profile (rosbag2's adaptation rule)."""
    reliable = bool(offered) and all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    latched = bool(offered) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def is_hidden(topic: str) -> bool:
    """ROS hides names with a part starting with '_'."""
    return any(part.startswith("_") for part in topic.split("/"))


def check_topic_names(topics: Iterable[str], parameter: str = "topics") -> None:
    """ConfigError naming the first entry of `parameter` that is not a full topic name (a name
    that can never match would select nothing)."""
    for topic in sorted(topics):
        try:
            validate_full_topic_name(topic)
        except NameValidationException as exc:
            raise ConfigError(f"parameter '{parameter}': {topic!r} is not a topic name: "
                              f"{str(exc).splitlines()[0]}") from None


class TopicDiscovery:
    """The graph poll a generic listener runs: `new_topics()` yields (topic, type name, the
    publishers' offered QoS profiles) for each topic not yet in `taken` (the listener's own
    record of what it took), not hidden, in `selected` (empty = all), with one type and at least
    one publisher; a topic with several types, or one the listener `skip`s, is warned about
    once ("not <verb> <topic>: <reason>") and never offered again."""

    def __init__(self, node, selected: set[str], verb: str, taken):
        self._node, self._selected, self._verb, self._taken = node, selected, verb, taken
        self._skipped: set[str] = set()

    def new_topics(self):
        for topic, types in self._node.get_topic_names_and_types():
            if topic in self._taken or topic in self._skipped or is_hidden(topic):
                continue
            if self._selected and topic not in self._selected:
                continue
            if len(types) != 1:
                self.skip(topic, f"it has {len(types)} types {types}")
                continue
            offered = [info.qos_profile for info in self._node.get_publishers_info_by_topic(topic)]
            if offered:  # subscribers only so far: offered again when a publisher appears
                yield topic, types[0], offered

    def skip(self, topic: str, reason: str) -> None:
        self._skipped.add(topic)
        self._node.get_logger().warning(f"not {self._verb} {topic}: {reason}")
