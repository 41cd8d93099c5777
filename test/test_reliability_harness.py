"""The matrices' harness: a bad message whose rejection never arrived is published once more,
visibly; a node that rejects nothing, or warns of something else, still fails."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest
from rclpy.node import Node
from std_msgs.msg import String

from usv_common.qos import RELIABLE

sys.path.insert(0, str(Path(__file__).resolve().parent / "reliability"))
from reliability_harness import Peer, module_context  # noqa: E402, F401


class DeafOnce(Node):
    """Refuses every /words message with a log line, except the first `deaf` it ignores (with a
    warning about something else if `other`)."""

    def __init__(self, ctx, deaf: int, other: bool = False):
        super().__init__("deaf_once", context=ctx)
        self.deaf, self.other, self.heard = deaf, other, 0
        self.create_subscription(String, "/words", self._on_words, RELIABLE)

    def _on_words(self, msg: String) -> None:
        self.heard += 1
        if self.deaf > 0:
            self.deaf -= 1
            if self.other:
                self.get_logger().warning("the disk is nearly full")
            return
        self.get_logger().error(f"/words refused: {msg.data!r} is not a word")


@pytest.fixture
def harness(module_context, request):
    deaf, other = request.param
    h = Peer(DeafOnce(module_context, deaf, other), "harness_peer")
    h.pub = h.node.create_publisher(String, "/words", RELIABLE)
    assert h.spin_until(lambda: h.pub.get_subscription_count() > 0 and h.node.count_publishers("/rosout") >= 2)
    yield h
    h.close()


@pytest.mark.parametrize("harness", [(1, False)], indirect=True)
def test_a_message_that_went_unanswered_is_published_again_with_a_warning(harness):
    with pytest.warns(UserWarning, match="published again"):
        text = harness.publish_until_rejection(lambda: harness.pub.publish(String(data="xq")), "not a word",
                                               timeout=1.0)
    assert "'xq'" in text


@pytest.mark.parametrize("harness", [(2, False)], indirect=True)
def test_a_node_that_never_rejects_fails(harness):
    with pytest.warns(UserWarning, match="published again"), pytest.raises(AssertionError, match="no rejection"):
        harness.publish_until_rejection(lambda: harness.pub.publish(String(data="xq")), "not a word", timeout=1.0)


@pytest.mark.parametrize("harness", [(1, True)], indirect=True)
def test_a_node_that_warned_of_something_else_fails_without_a_second_message(harness):
    with pytest.raises(AssertionError, match="the disk is nearly full"):
        harness.publish_until_rejection(lambda: harness.pub.publish(String(data="xq")), "not a word", timeout=1.0)
    assert harness.under_test.heard == 1
