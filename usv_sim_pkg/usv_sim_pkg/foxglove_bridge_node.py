"""foxglove_bridge: the graph, live, in Foxglove (a Foxglove WebSocket server, foxglove-sdk).

Every `discovery_period` s (steady clock) the graph is polled, as the recorder does; each new
topic with a publisher becomes a Foxglove channel with its `ros2msg` schema (the definition text
the recorder writes into the bag, usv_core.recording.typedefs) and a raw (CDR) subscription whose
bytes are forwarded as received. Message times are the node clock's: run it with use_sim_time
(the scenario scripts do) and the messages, the server time it announces on every /clock
(Foxglove's Time capability) and the stamps in them share the sim time base.

QoS: latched topics (every publisher transient-local) are subscribed reliable + transient-local
and their last message is kept and sent to each client that subscribes later; streams are
subscribed best-effort, so a slow viewer loses samples rather than slowing the publishers.
A client that falls `send_buffer` messages behind loses the oldest (foxglove-sdk's backlog).

The server binds 127.0.0.1 unless `host` says otherwise; any other address logs a warning
naming the interfaces that then accept connections.
"""
from __future__ import annotations

import dataclasses
import functools
import ipaddress
import socket
import threading

import foxglove
from foxglove.websocket import Capability, ServerListener
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from usv_common.callbacks import guarded
from usv_common.geometry import time_to_ns
from usv_common.node_main import run_node
from usv_common.params import declare_config, refuse_run_time_changes
from usv_common.qos import CLOCK
from usv_common.topics import check_topic_names, is_hidden, message_class, subscription_qos
from usv_core.errors import ConfigError, UsvError
from usv_core.params import param
from usv_core.recording.typedefs import MessageDefinitions

NAME = "foxglove_bridge"
STREAM_DEPTH = 10  # messages a stream subscription queues


@dataclasses.dataclass(frozen=True)
class FoxgloveBridgeSettings:
    host: str = param("127.0.0.1", "Address the WebSocket server binds (127.0.0.1: this machine "
                      "only; 0.0.0.0: every interface, with a warning)")
    port: int = param(8765, "TCP port of the WebSocket server (0 = any free port)", lo=0, hi=65535)
    topics: tuple[str, ...] = param((), "Topics to forward, exact names (empty = every topic)")
    discovery_period: float = param(0.5, "Wall time between graph polls for new topics", unit="s",
                                    lo=0.05, hi=60.0)
    send_buffer: int = param(1024, "Messages queued per client before the oldest is dropped",
                             unit="messages", lo=16, hi=1_000_000)


#: Everything the node declares: (config class, parameter-name prefix).
PARAMETERS = ((FoxgloveBridgeSettings, ""),)


def exposure_warning(host: str) -> str | None:
    """Why binding `host` exposes the server beyond this machine (None for a loopback address)."""
    try:
        addresses = {info[4][0] for info in socket.getaddrinfo(host, None)}
    except socket.gaierror as exc:
        raise ConfigError(f"parameter 'host': cannot resolve {host!r}: {exc}") from None
    if all(ipaddress.ip_address(a.split("%")[0]).is_loopback for a in addresses):
        return None
    if any(ipaddress.ip_address(a.split("%")[0]).is_unspecified for a in addresses):
        names = ", ".join(name for _, name in socket.if_nameindex())
        return (f"host {host} listens on every network interface of this machine ({names}): "
                "anyone who can reach them sees the whole graph")
    return (f"host {host} ({', '.join(sorted(addresses))}) is not a loopback address: the graph "
            "is visible from the network that address is on")


class FoxgloveBridgeNode(Node):
    def __init__(self, **kwargs):
        super().__init__(NAME, **kwargs)
        s = self.settings = declare_config(self, FoxgloveBridgeSettings)
        self.selected = set(s.topics)
        check_topic_names(self.selected)
        refuse_run_time_changes(self, ["use_sim_time"], "message times would switch clocks")
        warning = exposure_warning(s.host)
        self.definitions = MessageDefinitions()
        self._foxglove = foxglove.Context()  # not `context`: that is the rclpy Context
        self.channels: dict[str, foxglove.Channel] = {}
        self.subscribed: dict[str, str] = {}  # topic -> type
        self.forwarded = 0
        self._skipped: set[str] = set()
        self._latched: dict[str, tuple[bytes, int]] = {}  # topic -> (last message, log time ns)
        self._lock = threading.Lock()
        sim_time = self.get_parameter("use_sim_time").value
        try:
            self.server = foxglove.start_server(
                name="usv", host=s.host, port=s.port, context=self._foxglove, server_listener=_LatchedReplay(self),
                capabilities=[Capability.Time] if sim_time else [], supported_encodings=["cdr"],
                message_backlog_size=s.send_buffer)
        except Exception as exc:  # noqa: BLE001 - foxglove raises its own error types
            raise ConfigError(f"cannot serve on {s.host}:{s.port}: {exc}") from None
        if warning:
            self.get_logger().warning(warning)
        if sim_time:
            self.create_subscription(ClockMsg, "/clock", self._guarded(self._on_clock), CLOCK)
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(s.discovery_period, self._guarded(self._on_discover), clock=wall)
        self.url = f"ws://{s.host if ':' not in s.host else f'[{s.host}]'}:{self.server.port}"
        self.get_logger().info(f"Foxglove WebSocket server on {self.url} "
                               f"({'sim' if sim_time else 'wall'} time; forwarding "
                               f"{'all topics' if not self.selected else sorted(self.selected)})")

    # --- the one place where errors become log lines ---------------------------------------------
    def _guarded(self, callback):
        return guarded(self.get_logger(), callback)

    # --- discovery ---------------------------------------------------------------------------------
    def _on_discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscribed or topic in self._skipped or is_hidden(topic):
                continue
            if self.selected and topic not in self.selected:
                continue
            self._try_advertise(topic, types)

    def _skip(self, topic: str, reason: str) -> None:
        self._skipped.add(topic)
        self.get_logger().warning(f"not forwarding {topic}: {reason}")

    def _try_advertise(self, topic: str, types: list[str]) -> None:
        if len(types) != 1:
            self._skip(topic, f"it has {len(types)} types {types}")
            return
        type_name = types[0]
        offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
        if not offered:
            return  # subscribers only so far: try again when a publisher appears
        try:
            msg_type = message_class(type_name)
            definition = self.definitions.get(type_name)
        except (ImportError, AttributeError, ValueError, UsvError) as exc:
            self._skip(topic, f"type {type_name}: {exc}")
            return
        latched = subscription_qos(offered, 1).durability == DurabilityPolicy.TRANSIENT_LOCAL
        qos = subscription_qos(offered, 1) if latched else QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH, reliability=ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.VOLATILE)
        schema = foxglove.Schema(name=type_name, encoding=definition.encoding, data=definition.text.encode())
        channel = foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=self._foxglove,
                                   metadata={"topic_type_hash": definition.rihs01})
        self.channels[topic] = channel
        callback = functools.partial(self._on_latched if latched else self._on_message, topic, channel)
        self.create_subscription(msg_type, topic, self._guarded(callback), qos, raw=True)
        self.subscribed[topic] = type_name
        self.get_logger().info(f"forwarding {topic} [{type_name}]{' (latched)' if latched else ''}")

    # --- data ----------------------------------------------------------------------------------------
    def _on_message(self, topic: str, channel: foxglove.Channel, data: bytes) -> None:
        if channel.has_sinks():
            channel.log(data, log_time=self.get_clock().now().nanoseconds)
            self.forwarded += 1

    def _on_latched(self, topic: str, channel: foxglove.Channel, data: bytes) -> None:
        now = self.get_clock().now().nanoseconds
        with self._lock:
            self._latched[topic] = (data, now)
        channel.log(data, log_time=now)
        self.forwarded += 1

    def _on_clock(self, msg: ClockMsg) -> None:
        self.server.broadcast_time(time_to_ns(msg.clock))

    def replay_latched(self, client_id: int, topic: str) -> None:
        """Send a new subscriber of a latched topic its last message (as a ROS subscriber gets it)."""
        with self._lock:
            last = self._latched.get(topic)
        if last is not None:
            self.channels[topic].log(last[0], log_time=last[1], sink_id=client_id)

    def on_shutdown(self) -> None:
        """Called by run_node on SIGINT / SIGTERM: close the server (clients see it go)."""
        self.server.stop()


class _LatchedReplay(ServerListener):
    """The server's callbacks (on its own thread): a subscription replays a latched topic."""

    def __init__(self, bridge: FoxgloveBridgeNode):
        self._bridge = bridge

    def on_subscribe(self, client, channel) -> None:
        try:
            self._bridge.replay_latched(client.id, channel.topic)
        except Exception as exc:  # noqa: BLE001 - never let an error reach the server thread
            self._bridge.get_logger().error(f"replaying {channel.topic}: {type(exc).__name__}: {exc}")


def main(args=None):
    return run_node(lambda: FoxgloveBridgeNode(), NAME, args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
