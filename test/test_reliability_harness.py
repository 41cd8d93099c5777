"""The matrices' harness: a bad message whose rejection never arrived is published once more,
visibly, and a node that rejects nothing still fails."""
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
    """Refuses every /words message with a log line, except the first `deaf` it ignores."""

    def __init__(self, ctx, deaf: int):
        super().__init__("deaf_once", context=ctx)
        self.deaf = deaf
        self.create_subscription(String, "/words", self._on_words, RELIABLE)

    def _on_words(self, msg: String) -> None:
        if self.deaf > 0:
            self.deaf -= 1
            return
        self.get_logger().error(f"/words refused: {msg.data!r} is not a word")


@pytest.fixture
def harness(module_context, request):
    h = Peer(DeafOnce(module_context, request.param), "harness_peer")
    h.pub = h.node.create_publisher(String, "/words", RELIABLE)
    assert h.spin_until(lambda: h.pub.get_subscription_count() > 0 and h.node.count_publishers("/rosout") > 0)
    yield h
    h.close()


@pytest.mark.parametrize("harness", [1], indirect=True)
def test_a_message_that_went_unanswered_is_published_again_with_a_warning(harness):
    with pytest.warns(UserWarning, match="published again"):
        text = harness.publish_until_rejection(lambda: harness.pub.publish(String(data="xq")), "not a word",
                                               timeout=1.0)
    assert "'xq'" in text


@pytest.mark.parametrize("harness", [2], indirect=True)
def test_a_node_that_never_rejects_fails(harness):
    with pytest.warns(UserWarning, match="published again"), pytest.raises(AssertionError, match="no rejection"):
        harness.publish_until_rejection(lambda: harness.pub.publish(String(data="xq")), "not a word", timeout=1.0)
