"""bag_player in-process: order, content, latched QoS, /clock, rate, topic selection, loop."""
from __future__ import annotations

import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from conftest import spin_until
from usv_common.geometry import time_to_ns
from usv_common.qos import CLOCK, LATCHED, RELIABLE
from usv_core.errors import ConfigError
from usv_core.recording.errors import RecordingError
from usv_core.recording.metadata import qos_dict
from usv_core.recording.typedefs import MessageDefinitions, default_search_prefixes
from usv_core.recording.writer import BagWriter
from usv_interfaces.msg import ControllerStatus, FaultStatus
from usv_sim_pkg.bag_player_node import BagPlayerNode

TS = get_typestore(Stores.ROS2_JAZZY)
T0 = 1_000_000_000_000
N = 50
STEP_NS = 20_000_000  # 20 ms between messages: the bag spans 0.98 s


def header_cdr(i: int) -> bytes:
    Header_, Time = TS.types["std_msgs/msg/Header"], TS.types["builtin_interfaces/msg/Time"]
    return bytes(TS.serialize_cdr(Header_(stamp=Time(sec=i, nanosec=0), frame_id=str(i)), "std_msgs/msg/Header"))


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("bags") / "bag"
    with BagWriter(path) as w:
        w.add_topic("/beat", "std_msgs/msg/Header", [qos_dict(depth=100)])
        w.add_topic("/other", "std_msgs/msg/Header", [qos_dict(depth=10)])
        w.add_topic("/usv/fault", "usv_interfaces/msg/FaultStatus", [qos_dict(depth=1, durability="transient_local")])
        w.write("/usv/fault", T0, _fault_cdr(w))
        for i in range(N):
            w.write("/beat", T0 + i * STEP_NS, header_cdr(i))
            w.write("/other", T0 + i * STEP_NS + 1, header_cdr(1000 + i))
    return path


def _fault_cdr(writer: BagWriter) -> bytes:
    ts = writer.definitions.typestore  # holds usv_interfaces after add_topic
    H, T = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    msg = ts.types["usv_interfaces/msg/FaultStatus"](header=H(stamp=T(sec=0, nanosec=0), frame_id="x"), faults=[])
    return bytes(ts.serialize_cdr(msg, "usv_interfaces/msg/FaultStatus"))


class Listener:
    def __init__(self, ctx):
        self.node = Node("listener", context=ctx)
        self.beat, self.other, self.fault, self.clock = [], [], [], []
        self.arrival = []
        self.node.create_subscription(Header, "/beat", self._on_beat, RELIABLE)
        self.node.create_subscription(Header, "/other", self.other.append, RELIABLE)
        self.node.create_subscription(Clock, "/clock", lambda m: self.clock.append(time_to_ns(m.clock)), CLOCK)

    def _on_beat(self, m):
        self.beat.append(int(m.frame_id))
        self.arrival.append(time.monotonic())

    def late_fault_subscription(self):
        self.node.create_subscription(FaultStatus, "/usv/fault", self.fault.append, LATCHED)


def _play(ctx, bag, **params):
    done = []
    overrides = [Parameter("bag", value=str(bag)), Parameter("start_delay", value=0.5)] + \
        [Parameter(k, value=v) for k, v in params.items()]
    player = BagPlayerNode(context=ctx, parameter_overrides=overrides, on_finished=lambda: done.append(True))
    listener = Listener(ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(player)
    executor.add_node(listener.node)
    return player, listener, executor, done


def test_replays_every_message_in_order_with_clock_and_rate(ros_context, bag):
    player, listener, executor, done = _play(ros_context, bag, rate=2.0)
    try:
        assert spin_until(executor, lambda: bool(done), timeout=20.0)
        listener.late_fault_subscription()  # after the fact: the latched fault is still delivered
        assert spin_until(executor, lambda: len(listener.fault) == 1 and len(listener.beat) == N, timeout=5.0)
    finally:
        executor.shutdown()
        player.destroy_node()
        listener.node.destroy_node()
    assert listener.beat == list(range(N))
    assert [int(m.frame_id) for m in listener.other] == [1000 + i for i in range(N)]
    assert player.published == 2 * N + 1 and player._converted == {}   # unchanged types: raw CDR
    # /clock from the bag's log times (the bag has no /clock topic), monotonic
    assert listener.clock[0] == T0 and listener.clock == sorted(listener.clock)
    assert listener.clock[-1] == T0 + (N - 1) * STEP_NS + 1
    # paced at rate 2: the 0.98 s of bag take ~0.49 s of wall time
    span = listener.arrival[-1] - listener.arrival[0]
    assert 0.3 < span < 1.5, span


def test_topic_selection_and_loop(ros_context, bag):
    player, listener, executor, done = _play(ros_context, bag, rate=10.0, topics=["/beat"], loop=True,
                                             publish_clock=False)
    try:
        assert spin_until(executor, lambda: len(listener.beat) >= 2 * N + 5, timeout=20.0)
        assert not done and player.loops >= 2
    finally:
        executor.shutdown()
        player.destroy_node()
        listener.node.destroy_node()
    assert listener.beat[:2 * N] == list(range(N)) * 2
    assert listener.other == [] and listener.clock == []


@pytest.mark.parametrize("params, error, match", [
    (dict(bag=""), ConfigError, "'bag' is required"),
    (dict(bag="/nonexistent/bag"), RecordingError, "not a rosbag2 bag"),
    (dict(topics=["/nope"]), ConfigError, "/nope"),
])
def test_bad_parameters_are_refused(ros_context, bag, params, error, match):
    overrides = [Parameter("bag", value=str(bag))] + [Parameter(k, value=v) for k, v in params.items()]
    with pytest.raises(error, match=match):
        BagPlayerNode(context=ros_context, parameter_overrides=overrides)


def test_a_recorded_clock_is_replayed_as_the_clock(ros_context, tmp_path):
    """A bag of a lock-step run carries /clock (sim time): that, not the log time, is replayed."""
    path = tmp_path / "clocked"
    Clock_, Time = TS.types["rosgraph_msgs/msg/Clock"], TS.types["builtin_interfaces/msg/Time"]
    with BagWriter(path) as w:
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock", [qos_dict()])
        w.add_topic("/beat", "std_msgs/msg/Header", [qos_dict(depth=100)])
        for k in range(10):
            sim = Clock_(clock=Time(sec=k // 10, nanosec=(k % 10) * 100_000_000))
            w.write("/clock", T0 + k * STEP_NS, bytes(TS.serialize_cdr(sim, "rosgraph_msgs/msg/Clock")))
            w.write("/beat", T0 + k * STEP_NS + 1, header_cdr(k))
    player, listener, executor, done = _play(ros_context, path, rate=5.0)
    try:
        assert spin_until(executor, lambda: bool(done) and len(listener.beat) == 10, timeout=20.0)
        assert spin_until(executor, lambda: len(listener.clock) == 10, timeout=5.0)
    finally:
        executor.shutdown()
        player.destroy_node()
        listener.node.destroy_node()
    assert listener.clock == [k * 100_000_000 for k in range(10)]
    assert listener.beat == list(range(10))


def test_a_type_changed_since_the_recording_is_replayed_field_by_field(ros_context, tmp_path):
    """A bag whose ControllerStatus predates a field (its type hash differs from the installed
    one's): each message is decoded with the bag's definition and republished as the installed
    type; the field the bag lacks takes its default (0), the others arrive as recorded."""
    installed = MessageDefinitions().get("usv_interfaces/msg/ControllerStatus")
    old_prefix = tmp_path / "old"
    msg_dir = old_prefix / "share" / "usv_interfaces" / "msg"
    msg_dir.mkdir(parents=True)
    current = next(p / "share/usv_interfaces/msg/ControllerStatus.msg" for p in default_search_prefixes()
                   if (p / "share/usv_interfaces/msg/ControllerStatus.msg").is_file()).read_text()
    (msg_dir / "ControllerStatus.msg").write_text(
        "".join(line for line in current.splitlines(keepends=True) if not line.startswith("float64 lag")))
    definitions = MessageDefinitions([old_prefix, *default_search_prefixes()])
    assert definitions.get("usv_interfaces/msg/ControllerStatus").rihs01 != installed.rihs01
    path = tmp_path / "bag"
    with BagWriter(path, definitions=definitions) as w:
        w.add_topic("/controller/status", "usv_interfaces/msg/ControllerStatus", [qos_dict(depth=100)])
        ts = w.definitions.typestore
        H, T = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
        Old = ts.types["usv_interfaces/msg/ControllerStatus"]
        assert "lag" not in Old.__dataclass_fields__
        for i in range(5):
            old = Old(header=H(stamp=T(sec=i, nanosec=0), frame_id="map"), mode="rbf_ftc", ok=True, message="",
                      solve_time=0.001, cost=1.0, cross_track_error=0.1 * i, heading_error=0.0, nn_residual=0.0,
                      solver_status="ok", fallback=0, progress=float(i), goal_reached=False,
                      commanded_left=30.0, commanded_right=31.0)
            w.write("/controller/status", T0 + i * STEP_NS, bytes(ts.serialize_cdr(old, Old.__msgtype__)))
    got = []
    player, listener, executor, done = _play(ros_context, path)
    listener.node.create_subscription(ControllerStatus, "/controller/status", got.append, RELIABLE)
    try:
        assert spin_until(executor, lambda: bool(done) and len(got) == 5, timeout=20.0)
    finally:
        executor.shutdown()
        player.destroy_node()
        listener.node.destroy_node()
    assert set(player._converted) == {"/controller/status"}
    assert [m.progress for m in got] == [0.0, 1.0, 2.0, 3.0, 4.0] and [m.header.stamp.sec for m in got] == list(range(5))
    assert got[3].cross_track_error == pytest.approx(0.3) and got[0].commanded_right == 31.0
    assert got[0].mode == "rbf_ftc" and all(m.lag == 0.0 for m in got)
