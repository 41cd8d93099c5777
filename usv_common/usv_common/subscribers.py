"""Whether a named node hears a publisher: the node is listed among the topic's subscribers and
the publisher is matched with every listed subscriber that can match it (the graph's list and
DDS's matching update separately; either alone can run ahead of the other)."""
from __future__ import annotations

from typing import Callable

from rclpy.exceptions import InvalidNamespaceException, InvalidNodeNameException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.validate_namespace import validate_namespace
from rclpy.validate_node_name import validate_node_name

from usv_core.errors import ConfigError


def node_matcher(value: str, parameter: str) -> Callable[[object], bool]:
    """A test on endpoint infos for the node `value` names: bare ('recorder', in any namespace)
    or fully qualified ('/ns/recorder'); ConfigError naming `parameter` if it is neither."""
    namespace, name = value.rsplit("/", 1) if value.startswith("/") else (None, value)
    try:
        validate_node_name(name)
        if namespace is not None:
            namespace = namespace or "/"
            validate_namespace(namespace)
    except (InvalidNodeNameException, InvalidNamespaceException) as exc:
        raise ConfigError(f"parameter '{parameter}': {value!r} is not a node name: "
                          f"{str(exc).splitlines()[0]}") from None
    return lambda info: info.node_name == name and namespace in (None, info.node_namespace)


def type_name(msg_type) -> str:
    """'pkg/msg/Type' of a generated message class."""
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def can_match(offered: QoSProfile, requested: QoSProfile) -> bool:
    """Whether a subscription's QoS can match a publisher's, in reliability and durability (the
    graph's endpoint QoS reports unset deadlines and lease durations as values that
    rclpy.qos.qos_check_compatible refuses)."""
    return not ((requested.reliability == ReliabilityPolicy.RELIABLE
                 and offered.reliability == ReliabilityPolicy.BEST_EFFORT)
                or (requested.durability == DurabilityPolicy.TRANSIENT_LOCAL
                    and offered.durability == DurabilityPolicy.VOLATILE))


def not_heard(node, publisher, is_named: Callable[[object], bool]) -> str:
    """'' once the named node hears `publisher` (see the module docstring), else what is missing.
    Subscribers of another type or of an incompatible QoS never match and are not waited for."""
    kind = type_name(publisher.msg_type)
    listed = [info for info in node.get_subscriptions_info_by_topic(publisher.topic_name)
              if info.topic_type == kind and can_match(publisher.qos_profile, info.qos_profile)]
    matched = publisher.get_subscription_count()
    if not any(is_named(info) for info in listed):
        return f"{publisher.topic_name}: not subscribed"
    if matched < len(listed):
        return f"{publisher.topic_name}: {matched} of {len(listed)} subscribers matched"
    return ""


def unheard(node, publishers, is_named: Callable[[object], bool]) -> list[str]:
    """What is missing (not_heard) for each of `publishers` the named node does not hear yet."""
    return [why for why in (not_heard(node, pub, is_named) for pub in publishers) if why]
