"""recorder in-process: QoS adaptation, topic selection, late topics, best-effort publishers."""
from __future__ import annotations

import contextlib
import threading
import time

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import String

from conftest import spin_until
from usv_common.qos import CLOCK, LATCHED, RELIABLE
from usv_core.recording.reader import BagReader
from usv_common.topics import subscription_qos
from usv_sim_pkg.recorder_node import RecorderNode

BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)


def test_subscription_qos_matches_every_publisher():
    q = subscription_qos([LATCHED, LATCHED], 100)
    assert (q.reliability, q.durability, q.depth) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, 100)
    q = subscription_qos([LATCHED, BEST_EFFORT], 100)  # one best-effort volatile publisher: adapt down
    assert (q.reliability, q.durability) == (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
    q = subscription_qos([RELIABLE], 5)
    assert (q.reliability, q.durability) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)


@contextlib.contextmanager
def recording(ros_context, bag, topics, *peer_names, **settings):
    """A recorder of `topics` into `bag` (discovery every 0.1 s, `settings` as parameters) and
    peer nodes, on one executor; the recorder is shut down (its bag closed) on the way out."""
    peers = [Node(name, context=ros_context) for name in peer_names]
    overrides = [Parameter("output", value=str(bag)), Parameter("topics", value=topics),
                 Parameter("discovery_period", value=0.1)]
    recorder = RecorderNode(context=ros_context, parameter_overrides=overrides + [
        Parameter(name, value=value) for name, value in settings.items()])
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (*peers, recorder):
        executor.add_node(node)
    try:
        yield recorder, executor, peers
    finally:
        recorder.on_shutdown()
        executor.shutdown()
        for node in (*peers, recorder):
            node.destroy_node()


def test_selected_topics_late_publishers_and_best_effort(ros_context, tmp_path):
    bag = tmp_path / "bag"
    with recording(ros_context, bag, ["/wanted", "/late"], "recorder_peer") as (recorder, executor, (peer,)):
        wanted = peer.create_publisher(String, "/wanted", BEST_EFFORT)
        ignored = peer.create_publisher(String, "/ignored", RELIABLE)
        assert spin_until(executor, lambda: "/wanted" in recorder.subscribed and wanted.get_subscription_count() >= 1)
        late = peer.create_publisher(String, "/late", RELIABLE)  # appears after the recorder started
        assert spin_until(executor, lambda: "/late" in recorder.subscribed and late.get_subscription_count() >= 1)
        for i in range(20):
            wanted.publish(String(data=f"w{i}"))
            ignored.publish(String(data=f"i{i}"))
            late.publish(String(data=f"l{i}"))
            executor.spin_once(timeout_sec=0.01)
        assert spin_until(executor, lambda: recorder.writer.topics["/late"].message_count == 20
                          and recorder.writer.topics["/wanted"].message_count >= 15)
    with BagReader(bag) as r:
        topics = r.topics()
        late_msgs = [m.data for _, _, m in r.decoded(["/late"])]
    assert set(topics) == {"/wanted", "/late"}
    assert topics["/wanted"].qos_profiles[0]["reliability"] == "best_effort"
    assert late_msgs == [f"l{i}" for i in range(20)]


def test_a_later_publisher_with_an_incompatible_qos_is_named(ros_context, tmp_path):
    """A best-effort publisher joining a reliable recording is not recorded: the recorder says so
    once, naming the topic and the node."""
    warnings = []
    with recording(ros_context, tmp_path / "bag", ["/mixed"], "recorder_peer", "late_best_effort") \
            as (recorder, executor, (peer, other)):
        recorder.get_logger().warning = lambda text, **kw: warnings.append(text)
        reliable = peer.create_publisher(String, "/mixed", RELIABLE)
        assert spin_until(executor, lambda: "/mixed" in recorder.subscribed
                          and reliable.get_subscription_count() >= 1)
        other.create_publisher(String, "/mixed", BEST_EFFORT)
        assert spin_until(executor, lambda: any("/mixed" in w for w in warnings))
        spin_until(executor, lambda: False, timeout=0.5)   # more polls: still one warning
    assert len(warnings) == 1, warnings
    assert "not recording /mixed from /late_best_effort" in warnings[0] and "best_effort" in warnings[0]


def test_with_sim_time_log_times_are_the_latest_clock(ros_context, tmp_path):
    """use_sim_time: the recorder's own thread reads /clock (rclpy's executor does not), and each
    message's log time is the latest clock it has read; the executor never runs a recording."""
    bag = tmp_path / "bag"
    with recording(ros_context, bag, ["/data"], "clock_peer", use_sim_time=True) \
            as (recorder, executor, (peer,)):
        clock = peer.create_publisher(ClockMsg, "/clock", CLOCK)
        data = peer.create_publisher(String, "/data", RELIABLE)
        assert spin_until(executor, lambda: "/data" in recorder.subscribed and data.get_subscription_count() >= 1
                          and clock.get_subscription_count() >= 1)
        for k in range(1, 6):
            clock.publish(ClockMsg(clock=Time(sec=100 * k)))
            assert spin_until(executor, lambda: recorder.get_clock().now().nanoseconds == k * 100 * 10**9)
            data.publish(String(data=f"d{k}"))
            assert spin_until(executor, lambda: recorder.writer.topics["/data"].message_count == k)
        assert all(sub.callback_group.can_execute(sub) is False for sub in recorder.subscriptions
                   if sub.topic_name in ("/data", "/clock"))
    with BagReader(bag) as r:
        logged = [(t, m.data) for _, t, m in r.decoded(["/data"])]
    assert logged == [(k * 100 * 10**9, f"d{k}") for k in range(1, 6)]


def test_topics_found_while_messages_are_written_leave_every_record_whole(ros_context, tmp_path):
    """The drain thread writes messages while the executor adds newly found topics to the bag;
    both go into the same chunk, so they take turns: with a topic added mid-stream the bag still
    decodes message by message, each /busy message in its 200 bytes."""
    bag = tmp_path / "bag"
    late = [f"/late_{k}" for k in range(40)]
    stop = threading.Event()
    with recording(ros_context, bag, ["/busy", *late], "busy_peer") as (recorder, executor, (peer,)):
        busy = peer.create_publisher(String, "/busy", RELIABLE)
        assert spin_until(executor, lambda: "/busy" in recorder.subscribed and busy.get_subscription_count() >= 1)

        def flood():
            while not stop.is_set():
                busy.publish(String(data="b" * 192))
        thread = threading.Thread(target=flood)
        thread.start()
        written = recorder.writer.topics["/busy"]
        try:
            assert spin_until(executor, lambda: written.message_count > 0)
            before = written.message_count
            for topic in late:  # each found by the recorder while /busy flows
                pub = peer.create_publisher(String, topic, RELIABLE)
                assert spin_until(executor, lambda: topic in recorder.subscribed and pub.get_subscription_count() >= 1)
                pub.publish(String(data=topic))
            during = written.message_count - before
        finally:
            stop.set()
            thread.join()
        # /busy went into the bag while the topics were added (the publisher may outrun the
        # recorder: reliable keep-last drops what a slow reader has not taken, so no count is due)
        assert during >= 1000, during
        last = [-1, 0.0]   # the count and when it last changed

        def settled():  # no /busy message written for 0.5 s
            count = written.message_count
            if count != last[0]:
                last[:] = [count, time.monotonic()]
                return False
            return time.monotonic() - last[1] > 0.5
        assert spin_until(executor, settled, 30.0)
        recorded = written.message_count
    with BagReader(bag) as r:
        lengths = {len(m.data) for m in r.raw(["/busy"])}
        decoded = [(topic, m.data) for topic, _, m in r.decoded()]
    assert len(lengths) == 1, lengths   # one size: no message record holding another record
    assert dict(item for item in decoded if item[0] != "/busy") == {topic: topic for topic in late}
    assert sum(topic == "/busy" for topic, _ in decoded) == recorded
