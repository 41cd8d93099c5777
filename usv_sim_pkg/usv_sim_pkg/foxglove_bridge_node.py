"""foxglove_bridge: the graph, live, in Foxglove (a Foxglove WebSocket server, foxglove-sdk).

Every `discovery_period` s (steady clock) the graph is polled, as the recorder does; each new
topic with a publisher becomes a Foxglove channel with its `ros2msg` schema (the definition text
the recorder writes into the bag, usv_core.recording.typedefs). Messages go out as the raw (CDR)
bytes the subscription received. Message times are the node clock's: run it with use_sim_time
(the scenario scripts do) and the messages, the server time it announces 10 times a wall second
(Foxglove's Time capability) and the stamps in them share the sim time base.

Subscriptions: a latched topic (every publisher transient-local) is subscribed at once, reliable
+ transient-local, and its last message is kept and sent to each client that subscribes later,
at that time; those that arrive before the sim clock runs (the node clock reads 0) are sent, in
order, once the clock does (Foxglove Studio 1.48, connected live, drew no latched message of
time 0).
A stream is subscribed (best-effort: a slow viewer loses samples rather than slowing the
publishers) only while a client subscribes to its channel, so an idle bridge, or one whose
viewer shows a few topics, costs the graph only those. Streams are not spun one callback per
message (rclpy's executor costs some hundred microseconds a callback): their subscriptions
belong to a second node that no executor waits on, and a `DRAIN_PERIOD` wall timer takes what
has arrived, so a stream message costs a take and a send. Their message times are the node
clock at the drain, so live they step by DRAIN_PERIOD of wall time (0.2 s of sim time at 20x
real time); the header stamps are exact. The node spins on rclpy's EventsExecutor (C++), which
keeps the timers and the sim clock's /clock subscription cheap. The server calls back on its
own thread; the node's thread follows the (un)subscriptions every WATCH_PERIOD. A client that falls `send_buffer`
messages behind loses the oldest (foxglove-sdk's backlog).

The bridge lowers the scheduling priority of every thread of its process (`nice`, 10 by default): a viewer is no part of
the control loop, and on a saturated machine it should lose samples (its streams are best-effort)
rather than slow the plant and the controller.

The server binds 127.0.0.1 unless `host` says otherwise; any other address logs a warning
naming the interfaces that then accept connections.
"""
from __future__ import annotations

import dataclasses
import functools
import ipaddress
import os
import resource
import socket
import threading

import foxglove
from foxglove.websocket import Capability, ServerListener
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from usv_common.callbacks import guarded
from usv_common.node_main import run_node
from usv_common.params import declare_config, refuse_run_time_changes
from usv_common.topics import TopicDiscovery, check_topic_names, message_class, subscription_qos
from usv_core.errors import ConfigError, UsvError
from usv_core.params import param
from usv_core.recording.typedefs import MessageDefinitions

NAME = "foxglove_bridge"
STREAM_DEPTH = 100  # messages a stream subscription holds between drains
DRAIN_PERIOD = 0.01  # s (wall) between takes of the watched streams
WATCH_PERIOD = 0.05  # s (wall) between checks for (un)subscribed clients
TIME_PERIOD = 0.1  # s (wall) between announcements of the server time
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                        reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)


@dataclasses.dataclass
class Forwarded:
    """One advertised topic: its channel and, while someone watches it (always, if latched), its
    subscription."""

    type_name: str
    msg_type: type
    qos: QoSProfile
    latched: bool
    channel: foxglove.Channel
    subscription: object = None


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
    nice: int = param(10, "Niceness the bridge adds to every thread of its process at start (0 = "
                      "none): on a busy machine the graph's lock-step loop runs first and the viewer "
                      "takes the CPU left over", lo=0, hi=19)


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
        self.topics: dict[str, Forwarded] = {}
        self.forwarded = 0
        self.discovery = TopicDiscovery(self, self.selected, "forwarding", self.topics)
        self._lock = threading.Lock()  # guards the four below (the server's thread writes them)
        self._latched: dict[str, bytes] = {}              # topic -> its last message
        self._unsent: list[tuple[str, bytes]] = []        # latched, received at sim time 0: not yet sent
        self._watchers: dict[str, set[int]] = {}          # topic -> ids of the subscribed clients
        self._watchers_dirty = False
        sim_time = self.get_parameter("use_sim_time").value
        try:
            self.server = foxglove.start_server(
                name="usv", host=s.host, port=s.port, context=self._foxglove, server_listener=_Listener(self),
                capabilities=[Capability.Time] if sim_time else [], supported_encodings=["cdr"],
                message_backlog_size=s.send_buffer)
        except Exception as exc:  # noqa: BLE001 - foxglove raises its own error types
            raise ConfigError(f"cannot serve on {s.host}:{s.port}: {exc}") from None
        if warning:
            self.get_logger().warning(warning)
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(s.discovery_period, self._guarded(self._on_discover), clock=wall)
        self._streams = Node(f"{NAME}_streams", context=self.context, start_parameter_services=False)
        self._drain = self.create_timer(DRAIN_PERIOD, self._guarded(self._on_drain), clock=wall, autostart=False)
        self.create_timer(WATCH_PERIOD, self._guarded(self._on_watch_tick), clock=wall)
        if sim_time:
            self._announced = -1
            self.create_timer(TIME_PERIOD, self._guarded(self._on_time_tick), clock=wall)
        self.url = f"ws://{s.host if ':' not in s.host else f'[{s.host}]'}:{self.server.port}"
        self.get_logger().info(f"Foxglove WebSocket server on {self.url} "
                               f"({'sim' if sim_time else 'wall'} time; forwarding "
                               f"{'all topics' if not self.selected else sorted(self.selected)})")

    # --- the one place where errors become log lines ---------------------------------------------
    def _guarded(self, callback):
        return guarded(self.get_logger(), callback)

    # --- discovery ---------------------------------------------------------------------------------
    def _on_discover(self) -> None:
        for topic, type_name, offered in self.discovery.new_topics():
            self._advertise(topic, type_name, offered)

    def _advertise(self, topic: str, type_name: str, offered: list[QoSProfile]) -> None:
        try:
            msg_type = message_class(type_name)
            definition = self.definitions.get(type_name)
        except (ImportError, AttributeError, ValueError, UsvError) as exc:
            self.discovery.skip(topic, f"type {type_name}: {exc}")
            return
        latched = subscription_qos(offered, 1).durability == DurabilityPolicy.TRANSIENT_LOCAL
        schema = foxglove.Schema(name=type_name, encoding=definition.encoding, data=definition.text.encode())
        channel = foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=self._foxglove,
                                   metadata={"topic_type_hash": definition.rihs01})
        f = self.topics[topic] = Forwarded(type_name, msg_type, subscription_qos(offered, 1) if latched
                                           else STREAM_QOS, latched, channel)
        if latched:
            self._subscribe(topic, f)
        else:
            self._on_watchers_changed()  # a client may have asked for it already
        self.get_logger().info(f"advertising {topic} [{type_name}]{' (latched)' if latched else ''}")

    # --- subscriptions: latched always, streams while watched -------------------------------------
    def _subscribe(self, topic: str, f: Forwarded) -> None:
        if f.latched:
            f.subscription = self.create_subscription(
                f.msg_type, topic, self._guarded(functools.partial(self._on_latched, topic, f.channel)),
                f.qos, raw=True)
        else:  # taken by _on_drain, never called back
            f.subscription = self._streams.create_subscription(f.msg_type, topic, _never_called, f.qos, raw=True)

    def _on_watch_tick(self) -> None:
        if self._watchers_dirty:
            self._on_watchers_changed()

    def _on_watchers_changed(self) -> None:
        with self._lock:
            self._watchers_dirty = False
            watched = {topic for topic, clients in self._watchers.items() if clients}
        for topic, f in self.topics.items():
            if f.latched:
                continue
            if topic in watched and f.subscription is None:
                self._subscribe(topic, f)
                self.get_logger().debug(f"subscribed to {topic}")
            elif topic not in watched and f.subscription is not None:
                self._streams.destroy_subscription(f.subscription)
                f.subscription = None
                self.get_logger().debug(f"unsubscribed from {topic}")
        if any(f.subscription is not None for f in self.topics.values() if not f.latched):
            if self._drain.is_canceled():
                self._drain.reset()
        else:
            self._drain.cancel()

    def watch(self, client_id: int, topic: str, watching: bool) -> None:
        """A client (un)subscribed (the server's thread): note it, let the node's thread follow."""
        with self._lock:
            clients = self._watchers.setdefault(topic, set())
            if watching:
                clients.add(client_id)
            else:
                clients.discard(client_id)
            self._watchers_dirty = True

    # --- data ----------------------------------------------------------------------------------------
    def _on_drain(self) -> None:
        now = self.get_clock().now().nanoseconds
        for f in self.topics.values():
            if f.latched or f.subscription is None:
                continue
            for _ in range(STREAM_DEPTH):
                with f.subscription.handle:
                    taken = f.subscription.handle.take_message(f.msg_type, True)
                if taken is None:
                    break
                f.channel.log(taken[0], log_time=now)
                self.forwarded += 1

    def _on_latched(self, topic: str, channel: foxglove.Channel, data: bytes) -> None:
        now = self.get_clock().now().nanoseconds
        with self._lock:
            self._latched[topic] = data
            if now == 0:  # sim time before the first /clock: sent, every one in order, once the clock runs
                self._unsent.append((topic, data))
                return
        channel.log(data, log_time=now)
        self.forwarded += 1

    def _on_time_tick(self) -> None:
        now = self.get_clock().now().nanoseconds
        if now == 0 or now == self._announced:
            return
        self.server.broadcast_time(now)
        self._announced = now
        with self._lock:  # held while sending, so a replay to a new subscriber cannot come between
            for topic, data in self._unsent:
                self.topics[topic].channel.log(data, log_time=now)
                self.forwarded += 1
            self._unsent.clear()

    def replay_latched(self, client_id: int, topic: str) -> None:
        """Send a new subscriber of a latched topic its last message, received now, as a late ROS
        subscriber gets it (before the sim clock runs: with the others, once it does)."""
        now = self.get_clock().now().nanoseconds
        with self._lock:
            waiting = any(t == topic for t, _ in self._unsent)
            last = self._latched.get(topic) if not waiting and now != 0 else None
            if last is not None:
                self.topics[topic].channel.log(last, log_time=now, sink_id=client_id)

    def destroy_node(self) -> None:
        if hasattr(self, "_streams"):
            self._streams.destroy_node()
        super().destroy_node()

    def on_shutdown(self) -> None:
        """Called by run_node on SIGINT / SIGTERM: close the server (clients see it go)."""
        self.server.stop()
        usage = resource.getrusage(resource.RUSAGE_SELF)
        self.get_logger().info(f"stopped after forwarding {self.forwarded} messages "
                               f"({usage.ru_utime + usage.ru_stime:.1f} s cpu)")


def _never_called(_data) -> None:
    """The stream subscriptions' callback: their node is never spun (see _on_drain)."""


class _Listener(ServerListener):
    """The server's callbacks (on its own thread): who watches what; latched replays."""

    def __init__(self, bridge: FoxgloveBridgeNode):
        self._bridge = bridge

    def on_subscribe(self, client, channel) -> None:
        try:
            self._bridge.watch(client.id, channel.topic, True)
            self._bridge.replay_latched(client.id, channel.topic)
        except Exception as exc:  # noqa: BLE001 - never let an error reach the server thread
            self._bridge.get_logger().error(f"subscription to {channel.topic}: {type(exc).__name__}: {exc}")

    def on_unsubscribe(self, client, channel) -> None:
        try:
            self._bridge.watch(client.id, channel.topic, False)
        except Exception as exc:  # noqa: BLE001 - as above
            self._bridge.get_logger().error(f"unsubscription from {channel.topic}: {type(exc).__name__}: {exc}")


def _lowered(node: FoxgloveBridgeNode) -> FoxgloveBridgeNode:
    """The executable's node, every thread of its process `nice` lower in priority (Linux keeps a
    niceness per thread: the DDS and WebSocket threads already run; later ones inherit the main
    thread's). A node built inside another process, a test's, leaves that process alone."""
    if node.settings.nice:
        for task in os.listdir("/proc/self/task"):
            tid = int(task)
            try:
                os.setpriority(os.PRIO_PROCESS, tid, min(19, os.getpriority(os.PRIO_PROCESS, tid) + node.settings.nice))
            except ProcessLookupError:  # a thread that ended meanwhile
                continue
    return node


def main(args=None):
    from rclpy.experimental.events_executor import EventsExecutor
    return run_node(lambda: _lowered(FoxgloveBridgeNode()), NAME, args, executor_factory=EventsExecutor)


if __name__ == "__main__":
    import sys
    sys.exit(main())
