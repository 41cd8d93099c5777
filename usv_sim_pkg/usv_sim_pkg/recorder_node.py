"""recorder: every topic of the graph (or the `topics` list) to a rosbag2 MCAP bag, raw CDR.

A steady-clock timer polls the graph every `discovery_period` s and subscribes (raw=True) to each
new topic that has a publisher, with a QoS compatible with all its publishers: reliable only if
every publisher is, transient-local only if every publisher is (so latched /map, /usv/fault and
/usv/reference_path are caught even when published before the recorder started). The publishers'
offered QoS profiles go into the bag. A second timer flushes the bag every `flush_period` s
(crash safety: see usv_core.recording.writer); SIGINT / SIGTERM close it cleanly (on_shutdown).
Log times are the node clock's (wall time by default; sim time with use_sim_time:=true).

The recorded subscriptions are not the executor's: a thread of the node (`Drain`) waits on them
alone, in one wait set, and takes every message a wake-up finds, each with its MessageInfo (the
publish time). With use_sim_time the same thread takes /clock for the node's clock before the
messages of each wake-up (rclpy's own /clock subscription is dropped: at tens of thousands of
clock messages per minute it kept the executor busy). The executor, which would rebuild its wait
set of every entity and run its callback machinery once per message, keeps the timers and the
parameter services.
"""
from __future__ import annotations

import contextlib
import dataclasses
import datetime
import os
import threading
from pathlib import Path

from rclpy.callback_groups import CallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import InvalidHandle
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from usv_common.callbacks import guarded
from usv_common.node_main import run_node
from usv_common.params import declare_config, refuse_run_time_changes
from usv_common.qos import bag_qos
from usv_common.subscribers import can_match
from usv_common.topics import TopicDiscovery, check_topic_names, message_class, subscription_qos
from usv_core.errors import UsvError
from usv_core.params import param
from usv_core.recording.writer import COMPRESSION, MAX_FLUSH_PERIOD, BagWriter

NAME = "recorder"
#: no QoS event handlers on the recordings: rclpy adds two to every subscription (incompatible QoS
#: and type warnings), which the executor puts in its wait set at every wake-up (~18 % of the
#: recorder's CPU); the discovery poll warns of an incompatible publisher instead
NO_EVENTS = SubscriptionEventCallbacks(use_default_callbacks=False)
#: the node's clock reader: the latest /clock only, as rclpy's TimeSource reads it
CLOCK_READER = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


def default_output() -> Path:
    """runs/<timestamp>/ under $USV_ROOT (or the current directory), made unique."""
    root = Path(os.environ.get("USV_ROOT") or os.getcwd())
    base = root / "runs" / datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    path, n = base, 1
    while path.exists():
        path, n = base.with_name(f"{base.name}-{n}"), n + 1
    return path


@dataclasses.dataclass(frozen=True)
class RecorderSettings:
    output: str = param("", "Bag directory (must not exist or be empty; empty = runs/<timestamp>/ "
                        "under $USV_ROOT or the current directory)")
    topics: tuple[str, ...] = param((), "Topics to record, exact names (empty = every topic)")
    discovery_period: float = param(0.5, "Wall time between graph polls for new topics", unit="s",
                                    lo=0.05, hi=60.0)
    flush_period: float = param(0.1, "Longest wall time a message stays in memory (crash safety)",
                                unit="s", lo=0.01, hi=MAX_FLUSH_PERIOD)
    compression: str = param("zstd", "MCAP chunk compression", choices=tuple(COMPRESSION))
    queue_depth: int = param(1000, "Subscription queue depth per topic", unit="messages", lo=1,
                             hi=100000)


#: Everything the node declares: (config class, parameter-name prefix).
PARAMETERS = ((RecorderSettings, ""),)


class _NotScheduled(CallbackGroup):
    """The group of the recorded subscriptions: the executor never waits on or runs them
    (`Drain` takes their messages)."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


class Drain:
    """A thread that waits on the recorded subscriptions and hands every message it takes, with
    its MessageInfo, to `handle(topic, data, info)`."""

    WAIT_NS = 200_000_000   # longest wait before the thread looks for a stop request
    #: After a wake-up, the pause (s) before the next wait, so that a burst of messages (one
    #: lock-step's ~10) is taken in one pass instead of one wake-up each: every wake-up rebuilds
    #: the wait set. Short against what the recorder keeps queued (depth 1000 per topic).
    COALESCE_S = 0.002

    def __init__(self, context, handle, on_error):
        self._context, self._handle, self._on_error = context, handle, on_error
        self._subscriptions: list[tuple[str, object]] = []
        self._clock: tuple[object, object] | None = None   # (subscription, callback(msg))
        self._lock = threading.Lock()            # guards _subscriptions
        self._wait_set = None                    # (the subscriptions it was made for, the wait set)
        self._wake = GuardCondition(None, None, context=context)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="recorder-drain", daemon=True)
        self._thread.start()

    def set_clock(self, subscription, callback) -> None:
        """Take `subscription` (/clock, deserialized) first at every wake-up, each message to
        `callback`; it is not waited on (no message needs a clock before another message comes)."""
        self._clock = (subscription, callback)

    def add(self, topic: str, subscription) -> None:
        with self._lock:
            self._subscriptions = [*self._subscriptions, (topic, subscription)]
        self._wake.trigger()

    def stop(self) -> None:
        """End the thread, then take what is still queued (called before the bag is closed)."""
        if self._stop.is_set():
            return
        self._stop.set()
        try:
            self._wake.trigger()
        except Exception:  # noqa: BLE001 - a shut-down context: the wait ends within WAIT_NS
            pass
        self._thread.join(timeout=5.0)
        if self._thread.is_alive():   # stuck in a handler: it still owns the subscriptions
            self._on_error(RuntimeError("the drain thread did not stop within 5 s"))
            return
        try:
            self._take_all(self._subscriptions, None)
        except Exception as exc:  # noqa: BLE001 - the bag is closed after this whatever happens
            self._on_error(exc)
        with contextlib.suppress(Exception):
            self._wake.destroy()

    def _run(self) -> None:
        while not self._stop.is_set() and self._context.ok():
            try:
                self._wait_and_take()
            except Exception as exc:  # noqa: BLE001 - the thread must outlive one bad message
                self._on_error(exc)
            self._stop.wait(self.COALESCE_S)

    def _wait_and_take(self) -> None:
        subscriptions = self._subscriptions
        with contextlib.ExitStack() as held:
            handles = []
            for topic, sub in subscriptions:
                try:
                    held.enter_context(sub.handle)
                    handles.append((topic, sub))
                except InvalidHandle:
                    pass
            held.enter_context(self._wake.handle)
            held.enter_context(self._context.handle)
            if self._wait_set is None or self._wait_set[0] is not subscriptions:
                self._wait_set = (subscriptions, _rclpy.WaitSet(len(subscriptions), 1, 0, 0, 0, 0,
                                                                self._context.handle))
            wait_set = self._wait_set[1]
            wait_set.clear_entities()
            for _, sub in handles:
                wait_set.add_subscription(sub.handle)
            wait_set.add_guard_condition(self._wake.handle)
            wait_set.wait(self.WAIT_NS)
            ready = set(wait_set.get_ready_entities("subscription"))
            self._take_all(handles, ready)

    def _take_all(self, subscriptions, ready) -> None:
        """Take every queued message of the `ready` subscriptions (None: of all), the clock's
        first."""
        if self._clock is not None:
            sub, callback = self._clock
            with contextlib.suppress(InvalidHandle), sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, False)) is not None:
                    callback(taken[0])
        for topic, sub in subscriptions:
            try:
                with sub.handle:
                    if ready is not None and sub.handle.pointer not in ready:
                        continue
                    while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                        self._handle(topic, *taken)
            except InvalidHandle:
                continue


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__(NAME, **kwargs)
        s = declare_config(self, RecorderSettings)
        self.selected = set(s.topics)
        check_topic_names(self.selected)
        self.depth = s.queue_depth
        refuse_run_time_changes(self, ["use_sim_time"], "the bag's log times would switch clocks "
                                "mid-recording")
        self.subscribed: dict[str, str] = {}  # topic -> type
        self._requested: dict[str, QoSProfile] = {}  # topic -> the recording's QoS
        self._publishers_seen: set[tuple[str, bytes]] = set()  # (topic, publisher gid) checked
        self.discovery = TopicDiscovery(self, self.selected, "recording", self.subscribed)
        self.writer = BagWriter(s.output or default_output(), flush_period=s.flush_period,
                                compression=s.compression)
        self._writing = threading.Lock()   # the bag is written by the drain thread; its topics are
        self._recordings = _NotScheduled()  # added, it is flushed and closed by the executor's
        self._drain = None
        try:
            self._drain = Drain(self.context, self._guarded(self._on_message), self._on_drain_error)
            if self.get_parameter("use_sim_time").value:
                # the node's clock from the drain thread (module docstring): rclpy's TimeSource
                # keeps the clock and its callback, without its subscription
                self._time_source.detach_node()
                clock = self.create_subscription(ClockMsg, "/clock", lambda *_: None, CLOCK_READER,
                                                 event_callbacks=NO_EVENTS,
                                                 callback_group=self._recordings)
                self._drain.set_clock(clock, self._time_source.clock_callback)
            wall = Clock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(s.discovery_period, self._guarded(self._on_discover), clock=wall)
            self.create_timer(s.flush_period, self._guarded(self._on_flush), clock=wall)
            self.get_logger().info(f"recording {'all topics' if not self.selected else sorted(self.selected)} "
                                   f"to {self.writer.path}")
        except BaseException:
            if self._drain is not None:
                self._drain.stop()
            self.writer.close()  # e.g. a signal during start-up: leave a valid (empty) bag behind
            raise

    # --- the one place where errors become log lines ---------------------------------------------
    def _guarded(self, callback):
        return guarded(self.get_logger(), callback)

    @property
    def bag_path(self) -> Path:
        return self.writer.path

    # --- discovery ---------------------------------------------------------------------------------
    def _on_discover(self) -> None:
        for topic, type_name, offered in self.discovery.new_topics():
            self._try_subscribe(topic, type_name, offered)
        self._warn_incompatible_publishers()

    def _warn_incompatible_publishers(self) -> None:
        """Warn once for each publisher that appeared after its topic's recording started with a
        QoS the recording cannot match: its messages are not recorded."""
        for topic, requested in self._requested.items():
            for info in self.get_publishers_info_by_topic(topic):
                key = (topic, bytes(info.endpoint_gid))
                if key in self._publishers_seen:
                    continue
                self._publishers_seen.add(key)
                if not can_match(info.qos_profile, requested):
                    self.get_logger().warning(
                        f"not recording {topic} from {info.node_namespace.rstrip('/')}/{info.node_name}: it "
                        f"offers {info.qos_profile.reliability.name.lower()}, "
                        f"{info.qos_profile.durability.name.lower()}; the recording is "
                        f"{requested.reliability.name.lower()}, {requested.durability.name.lower()}")

    def _try_subscribe(self, topic: str, type_name: str, offered: list[QoSProfile]) -> None:
        try:
            msg_type = message_class(type_name)
        except (ImportError, AttributeError, ValueError) as exc:
            self.discovery.skip(topic, f"type {type_name} is not importable ({exc})")
            return
        try:
            with self._writing:  # the drain thread may be writing a message into the same chunk
                self.writer.add_topic(topic, type_name, [bag_qos(q) for q in offered])
        except UsvError as exc:
            self.discovery.skip(topic, str(exc))
            return
        qos = subscription_qos(offered, self.depth)
        subscription = self.create_subscription(msg_type, topic, lambda *_: None, qos, raw=True,
                                                event_callbacks=NO_EVENTS,
                                                callback_group=self._recordings)
        self._drain.add(topic, subscription)
        self.subscribed[topic] = type_name
        self._requested[topic] = qos
        self.get_logger().info(f"recording {topic} [{type_name}] ({qos.reliability.name.lower()}, "
                               f"{qos.durability.name.lower()})")

    # --- data ----------------------------------------------------------------------------------------
    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        now = self.get_clock().now().nanoseconds
        with self._writing:
            if not self.writer.closed:
                self.writer.write(topic, now, data, info.get("source_timestamp", now))

    def _on_drain_error(self, exc: Exception) -> None:
        self.get_logger().error(f"recording: {type(exc).__name__}: {exc}", throttle_duration_sec=2.0)

    def _on_flush(self) -> None:
        with self._writing:
            self.writer.flush_if_due()

    def destroy_node(self):
        if self._drain is not None:
            self._drain.stop()
        return super().destroy_node()

    def on_shutdown(self) -> None:
        """Called by run_node on SIGINT / SIGTERM: finish the bag."""
        if self._drain is not None:
            self._drain.stop()
        with self._writing:
            if self.writer.closed:
                return
            self.writer.close()
            counts = ", ".join(f"{t.name}: {t.message_count}" for t in self.writer.topics.values())
            self.get_logger().info(f"bag closed: {self.writer.path} ({self.writer.message_count} messages; "
                                   f"{counts or 'no topics'})")


def main(args=None):
    return run_node(lambda: RecorderNode(), NAME, args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
