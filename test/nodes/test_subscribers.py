"""usv_common.subscribers: which node a name means, and when a named node hears a publisher."""
from types import SimpleNamespace

import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from conftest import spin_until
from rclpy.executors import SingleThreadedExecutor
from usv_common.subscribers import node_matcher, not_heard
from usv_core.errors import ConfigError
from usv_interfaces.msg import ThrusterCommand

VOLATILE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def test_a_bare_name_matches_in_any_namespace_a_qualified_one_in_its_own():
    info = lambda ns, name: SimpleNamespace(node_namespace=ns, node_name=name)  # noqa: E731
    bare, qualified, root = node_matcher("recorder", "p"), node_matcher("/usv/recorder", "p"), node_matcher("/recorder", "p")
    assert bare(info("/", "recorder")) and bare(info("/usv", "recorder")) and not bare(info("/", "recorder2"))
    assert qualified(info("/usv", "recorder")) and not qualified(info("/", "recorder"))
    assert root(info("/", "recorder")) and not root(info("/usv", "recorder"))
    for bad in ("record er", "/usv/", "/us v/recorder", "9lives"):
        with pytest.raises(ConfigError, match=r"parameter 'p': .* is not a node name"):
            node_matcher(bad, "p")


def test_the_named_node_is_waited_for_and_a_subscriber_that_cannot_match_is_not(ros_context):
    """Another node's subscription does not stand in for the named one; a subscriber that can
    never match (transient-local against a volatile publisher) is not waited for."""
    talker, named, other = (Node(n, context=ros_context) for n in ("talker", "named", "other"))
    executor = SingleThreadedExecutor(context=ros_context)
    for n in (talker, named, other):
        executor.add_node(n)
    try:
        pub = talker.create_publisher(ThrusterCommand, "/cmd", VOLATILE)
        is_named = node_matcher("named", "p")
        assert not_heard(talker, pub, is_named) == "/cmd: not subscribed"
        other.create_subscription(ThrusterCommand, "/cmd", lambda m: None, VOLATILE)
        other.create_subscription(ThrusterCommand, "/cmd", lambda m: None, LATCHED)   # incompatible QoS
        assert spin_until(executor, lambda: pub.get_subscription_count() == 1)
        assert not_heard(talker, pub, is_named) == "/cmd: not subscribed"
        named.create_subscription(ThrusterCommand, "/cmd", lambda m: None, VOLATILE)
        assert spin_until(executor, lambda: not_heard(talker, pub, is_named) == "", timeout=10.0)
        assert pub.get_subscription_count() == 2
    finally:
        executor.shutdown()
        for n in (talker, named, other):
            n.destroy_node()
