"""recorder: every topic of the graph (or the `topics` list) to a rosbag2 MCAP bag, raw CDR.

A steady-clock timer polls the graph every `discovery_period` s and subscribes (raw=True) to each
new topic that has a publisher, with a QoS compatible with all its publishers: reliable only if
every publisher is, transient-local only if every publisher is (so latched /map, /usv/fault and
/usv/reference_path are caught even when published before the recorder started). The publishers'
offered QoS profiles go into the bag. A second timer flushes the bag every `flush_period` s
(crash safety: see usv_core.recording.writer); SIGINT / SIGTERM close it cleanly (on_shutdown).
Log times are the node clock's (wall time by default; sim time with use_sim_time:=true).
"""
from __future__ import annotations

import dataclasses
import datetime
import functools
import os
from pathlib import Path

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile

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
        try:
            wall = Clock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(s.discovery_period, self._guarded(self._on_discover), clock=wall)
            self.create_timer(s.flush_period, self._guarded(self._on_flush), clock=wall)
            self.get_logger().info(f"recording {'all topics' if not self.selected else sorted(self.selected)} "
                                   f"to {self.writer.path}")
        except BaseException:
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
            self.writer.add_topic(topic, type_name, [bag_qos(q) for q in offered])
        except UsvError as exc:
            self.discovery.skip(topic, str(exc))
            return
        qos = subscription_qos(offered, self.depth)
        self.create_subscription(msg_type, topic, functools.partial(self._guarded(self._on_message), topic),
                                 qos, raw=True, event_callbacks=NO_EVENTS)
        self.subscribed[topic] = type_name
        self._requested[topic] = qos
        self.get_logger().info(f"recording {topic} [{type_name}] ({qos.reliability.name.lower()}, "
                               f"{qos.durability.name.lower()})")

    # --- data ----------------------------------------------------------------------------------------
    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        now = self.get_clock().now().nanoseconds
        self.writer.write(topic, now, data, info.get("source_timestamp", now))

    def _on_flush(self) -> None:
        self.writer.flush_if_due()

    def on_shutdown(self) -> None:
        """Called by run_node on SIGINT / SIGTERM: finish the bag."""
        if not self.writer.closed:
            self.writer.close()
            counts = ", ".join(f"{t.name}: {t.message_count}" for t in self.writer.topics.values())
            self.get_logger().info(f"bag closed: {self.writer.path} ({self.writer.message_count} messages; "
                                   f"{counts or 'no topics'})")


def main(args=None):
    return run_node(lambda: RecorderNode(), NAME, args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
