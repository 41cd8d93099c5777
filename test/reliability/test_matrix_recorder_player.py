"""Bad-input matrix of the recorder and the bag_player.

recorder: it does not interpret what it records, so every payload - NaN, inf, huge numbers,
non-monotonic header stamps - is written as it came off the wire (log times stay monotonic: the
receive times); a topic it cannot record (two types on one name) is skipped with a warning while
the others are recorded; hidden topics are not recorded.
bag_player: a missing bag, a killed recorder's bag (no metadata), a damaged file and unknown
topics are refused at start with the reason; a bag damaged in the middle is played up to the
damage, then the player logs the error and stops - no duplicated message, no loop over it.
"""
from __future__ import annotations

import math

import pytest
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import Header, String

from reliability_harness import BAD_NUMBERS, Peer, ids, module_context  # noqa: F401
from usv_common.qos import RELIABLE
from usv_core.errors import ConfigError
from usv_core.recording.errors import RecordingError
from usv_core.recording.metadata import qos_dict
from usv_core.recording.reader import BagReader
from usv_core.recording.writer import BagWriter
from usv_interfaces.msg import ThrusterCommand
from usv_sim_pkg.bag_player_node import BagPlayerNode
from usv_sim_pkg.recorder_node import RecorderNode

TS = get_typestore(Stores.ROS2_JAZZY)


class RecorderHarness(Peer):
    def __init__(self, ctx, bag):
        self.recorder = RecorderNode(context=ctx, parameter_overrides=[
            Parameter("output", value=str(bag)), Parameter("discovery_period", value=0.05)])
        super().__init__(self.recorder, "recorder_matrix_peer")
        node = self.node
        self.bag = bag
        self.written: list[tuple[str, bytes]] = []   # what reached the bag writer, in order
        write = self.recorder.writer.write

        def spy(topic, log_time, data, *args):
            self.written.append((topic, bytes(data)))
            return write(topic, log_time, data, *args)
        self.recorder.writer.write = spy
        self.cmd_pub = node.create_publisher(ThrusterCommand, "/usv/thrust_cmd", RELIABLE)
        self.odom_pub = node.create_publisher(Odometry, "/usv/odom", RELIABLE)
        self.beat_pub = node.create_publisher(Header, "/beat", RELIABLE)
        self.types = {"/usv/thrust_cmd": ThrusterCommand, "/usv/odom": Odometry, "/beat": Header}
        self.sent: dict[str, list[str]] = {topic: [] for topic in self.types}
        assert self.spin_until(lambda: all(p.get_subscription_count() > 0 for p in
                                           (self.cmd_pub, self.odom_pub, self.beat_pub)))

    def on(self, topic: str) -> list[bytes]:
        return [data for t, data in self.written if t == topic]

    def send(self, pub, topic, msg):
        n = len(self.on(topic))
        pub.publish(msg)
        self.sent[topic].append(repr(msg))
        assert self.spin_until(lambda: len(self.on(topic)) > n)
        assert len(self.on(topic)) == n + 1
        assert self.canonical(topic, self.on(topic)[-1]) == self.sent[topic][-1], "recorded as sent"

    def canonical(self, topic: str, data: bytes) -> str:
        """The message the CDR bytes hold, as text (exact float reprs, NaN equal to NaN): CDR
        padding bytes are undefined on the wire, so the bytes themselves are not comparable."""
        return repr(deserialize_message(data, self.types[topic]))

    def close(self):
        self.recorder.on_shutdown()
        super().close()


@pytest.fixture(scope="module")
def recorder(module_context, tmp_path_factory):
    h = RecorderHarness(module_context, tmp_path_factory.mktemp("rec") / "bag")
    yield h
    if not h.recorder.writer.closed:
        h.close()


PAYLOAD_CASES = [(f"thrust_cmd.{side}={n}", side, v) for side in ("left", "right") for n, v in BAD_NUMBERS.items()]


@pytest.mark.parametrize("case, side, value", PAYLOAD_CASES, ids=ids(PAYLOAD_CASES))
def test_message_payload_recorded_as_sent(recorder, case, side, value):
    msg = ThrusterCommand(left=1.0, right=2.0)
    setattr(msg, side, value)
    recorder.send(recorder.cmd_pub, "/usv/thrust_cmd", msg)


@pytest.mark.parametrize("field", ["position.x", "orientation.w"])
def test_message_odometry_nan_recorded_as_sent(recorder, field):
    msg = Odometry()
    part, axis = field.split(".")
    setattr(getattr(msg.pose.pose, part), axis, math.nan)
    recorder.send(recorder.odom_pub, "/usv/odom", msg)


def test_message_non_monotonic_stamps_recorded_in_arrival_order(recorder):
    for sec in (50, 10, 30, 0):
        msg = Header(frame_id=f"s{sec}")
        msg.stamp.sec = sec
        recorder.send(recorder.beat_pub, "/beat", msg)


def test_message_topic_with_two_types_is_skipped_with_a_warning(recorder, module_context):
    import rclpy
    from rclpy.context import Context
    other = Context()   # a second participant: one participant cannot hold both types on a name
    rclpy.init(context=other, domain_id=module_context.get_domain_id())
    stranger = Node("ambiguous_publisher", context=other)
    try:
        since = recorder.mark()
        recorder.executor.remove_node(recorder.recorder)    # no discovery poll while the types appear
        a = recorder.node.create_publisher(Header, "/ambiguous", RELIABLE)
        stranger.create_publisher(String, "/ambiguous", RELIABLE)
        assert recorder.spin_until(lambda: len(dict(recorder.node.get_topic_names_and_types()).get("/ambiguous", [])) == 2)
        recorder.executor.add_node(recorder.recorder)
        recorder.wait_rejection(since, "not recording /ambiguous", "2 types")
        assert "/ambiguous" not in recorder.recorder.subscribed
        recorder.send(recorder.beat_pub, "/beat", Header(frame_id="after"))   # the others go on
        recorder.node.destroy_publisher(a)
    finally:
        stranger.destroy_node()
        rclpy.try_shutdown(context=other)


def test_message_hidden_topic_is_not_recorded(recorder):
    hidden = recorder.node.create_publisher(String, "/_hidden/chatter", RELIABLE)
    hidden.publish(String(data="x"))
    recorder.settle(0.3)
    assert "/_hidden/chatter" not in recorder.recorder.subscribed
    recorder.node.destroy_publisher(hidden)


def test_the_closed_bag_holds_every_recorded_message_as_sent(recorder):
    """Last recorder case: close the bag; it reads back exactly what was sent, in order."""
    recorder.close()
    with BagReader(recorder.bag) as bag:
        got = {t: [] for t in recorder.sent}
        times = []
        for m in bag.raw(list(recorder.sent)):
            got[m.topic].append(m.data)
            times.append(m.log_time_ns)
        decoded = [(m.left, m.right) for _, _, m in bag.decoded(["/usv/thrust_cmd"])]
    assert {t: [recorder.canonical(t, d) for d in v] for t, v in got.items()} == recorder.sent
    assert times == sorted(times)
    expected = [(v if s == "left" else 1.0, v if s == "right" else 2.0) for _, s, v in PAYLOAD_CASES]
    assert all((math.isnan(a) and math.isnan(b)) or a == b
               for pair, want in zip(decoded, expected) for a, b in zip(pair, want))


# --- bag_player ---------------------------------------------------------------------------------------------
def header_cdr(i: int) -> bytes:
    H, T = TS.types["std_msgs/msg/Header"], TS.types["builtin_interfaces/msg/Time"]
    return bytes(TS.serialize_cdr(H(stamp=T(sec=i, nanosec=0), frame_id=str(i)), "std_msgs/msg/Header"))


N_BEATS = 400


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("bags")
    good = root / "good"
    with BagWriter(good, chunk_size=2048) as w:     # small chunks: damage hits one in the middle
        w.add_topic("/beat", "std_msgs/msg/Header", [qos_dict(depth=100)])
        for i in range(N_BEATS):
            w.write("/beat", 10**12 + i * 1_000_000, header_cdr(i))
    mcap = next(good.glob("*.mcap"))
    data = mcap.read_bytes()

    def variant(name, content=None, metadata=True):
        d = root / name
        d.mkdir()
        (d / mcap.name).write_bytes(data if content is None else content)
        if metadata:
            (d / "metadata.yaml").write_bytes((good / "metadata.yaml").read_bytes())
        return d

    middle = bytearray(data)
    middle[len(data) // 2:len(data) // 2 + 64] = bytes(64)
    return {
        "good": good,
        "missing": root / "nothing-here",
        "no-metadata": variant("killed", metadata=False),
        "header-zeroed": variant("header", bytes(64) + data[64:]),
        "empty-file": variant("empty", b""),
        "damaged-middle": variant("middle", bytes(middle)),
    }


def player(ctx, bag, **params):
    done = []
    node = BagPlayerNode(context=ctx, on_finished=lambda: done.append(True), parameter_overrides=[
        Parameter("bag", value=str(bag)), Parameter("start_delay", value=0.2),
        Parameter("rate", value=100.0)] + [Parameter(k, value=v) for k, v in params.items()])
    return node, done


@pytest.mark.parametrize("case, error, text", [
    ("missing", RecordingError, "not a rosbag2 bag"),
    ("no-metadata", RecordingError, "recover"),
    ("header-zeroed", RecordingError, "cannot read bag"),
    ("empty-file", RecordingError, "cannot read bag"),
], ids=lambda c: c if isinstance(c, str) else "")
def test_player_parameter_bag_refused_at_start(module_context, bags, case, error, text):
    with pytest.raises(error, match=text):
        player(module_context, bags[case])


def test_player_parameter_topics_not_in_the_bag_refused_at_start(module_context, bags):
    with pytest.raises(ConfigError, match="/nope"):
        player(module_context, bags["good"], topics=["/beat", "/nope"])


@pytest.mark.parametrize("loop", [False, True], ids=["once", "loop"])
def test_player_message_bag_damaged_in_the_middle_plays_the_prefix_then_stops(module_context, bags, loop):
    node, done = player(module_context, bags["damaged-middle"], loop=loop)
    h = Peer(node, "player_matrix_peer")
    beats: list[int] = []
    h.node.create_subscription(Header, "/beat", lambda m: beats.append(int(m.frame_id)), RELIABLE)
    try:
        since = h.mark()
        assert h.spin_until(lambda: bool(done), timeout=30.0), "the player did not stop"
        h.settle(0.2)
        h.wait_rejection(since, "corrupt", "stopping after")
    finally:
        h.close()
    assert node.corrupt and node.finished and node.loops == 0
    assert 0 < len(beats) < N_BEATS and beats == list(range(len(beats))), "a prefix, each message once"
