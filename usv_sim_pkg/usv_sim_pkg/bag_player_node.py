"""bag_player: replays a rosbag2 bag onto the graph, paced by its log times / `rate`.

Each selected topic gets a publisher with the QoS the bag recorded (reliability, durability,
depth of the first offered profile), so latched topics are latched again. With `publish_clock`
(default) the player is the clock source: the bag's own /clock messages are replayed as the
clock when it has them, otherwise a rosgraph_msgs/Clock with the bag's log time is published
before each message whose log time advanced. `loop` restarts at the end; without it the player
logs a summary and exits 0. Raw CDR is republished as recorded (no deserialisation), unless a
topic's type has changed since the bag was recorded (its recorded RIHS01 type hash differs from
the installed type's): those messages are decoded with the bag's own definition and republished
as the installed type, field by field (usv_common.msg_convert; fields the bag lacks take their
defaults), with a warning naming the topic. A damaged bag is played up to the damage, then the
player logs the error and stops (it does not loop).
"""
from __future__ import annotations

import dataclasses

import rclpy
from builtin_interfaces.msg import Time
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg

from usv_common.callbacks import guarded
from usv_common.msg_convert import to_installed
from usv_common.node_main import run_node
from usv_common.params import declare_config
from usv_common.qos import CLOCK, recorded_qos
from usv_common.topics import message_class
from usv_core.errors import ConfigError
from usv_core.params import param
from usv_core.recording.errors import RecordingError
from usv_core.recording.reader import BagReader
from usv_core.recording.typedefs import MessageDefinitions

NAME = "bag_player"
CLOCK_TOPIC = "/clock"


@dataclasses.dataclass(frozen=True)
class BagPlayerSettings:
    bag: str = param("", "Bag directory to replay (required)")
    rate: float = param(1.0, "Playback speed (bag seconds per wall second)", lo=1e-3, hi=1000.0)
    topics: tuple[str, ...] = param((), "Topics to replay (empty = all)")
    loop: bool = param(False, "Restart at the end of the bag")
    publish_clock: bool = param(True, "Publish /clock from the bag (its recorded /clock, else its "
                                "log times)")
    start_delay: float = param(0.5, "Wall time to wait before playing (lets subscribers match)",
                               unit="s", lo=0.0, hi=3600.0)
    tick_period: float = param(0.002, "Wall time between publishing rounds (timing resolution)",
                               unit="s", lo=1e-4, hi=1.0)


#: Everything the node declares: (config class, parameter-name prefix).
PARAMETERS = ((BagPlayerSettings, ""),)


class BagPlayerNode(Node):
    def __init__(self, *, on_finished=None, **kwargs):
        super().__init__(NAME, **kwargs)
        s = declare_config(self, BagPlayerSettings)
        bag, wanted = s.bag, s.topics
        self.rate, self.loop, self.publish_clock = s.rate, s.loop, s.publish_clock
        start_delay, tick = s.start_delay, s.tick_period
        if not bag:
            raise ConfigError("parameter 'bag' is required: the bag directory to replay")
        self._reader = BagReader(bag).__enter__()
        topics = self._reader.topics()
        missing = [t for t in wanted if t not in topics]
        if missing:
            raise ConfigError(f"parameter 'topics': {missing} not in the bag (it has {sorted(topics)})")
        selected = list(wanted) if wanted else sorted(topics)
        self._clock_from_bag = self.publish_clock and CLOCK_TOPIC in topics
        if self.publish_clock:
            selected = [t for t in selected if t != CLOCK_TOPIC]
        self._topic_pubs = {}
        self._converted = {}   # topic -> installed class, for the topics whose type has changed
        definitions = MessageDefinitions()
        for name in selected:
            info = topics[name]
            try:
                cls = message_class(info.type)
            except (ImportError, AttributeError, ValueError) as exc:
                raise ConfigError(f"cannot replay {name}: type {info.type} is not installed ({exc})") from None
            self._topic_pubs[name] = self.create_publisher(cls, name, recorded_qos(info.qos_profiles))
            if definitions.changed(info.type, info.type_hash):
                self._converted[name] = cls
                self.get_logger().warning(f"{name}: the bag's {info.type} is not the installed one (type hash "
                                          f"{info.type_hash}); replayed field by field, fields the bag lacks "
                                          "take their defaults")
        self._clock_pub = self.create_publisher(ClockMsg, CLOCK_TOPIC, CLOCK) if self.publish_clock else None
        self._play_topics = selected + ([CLOCK_TOPIC] if self._clock_from_bag else [])
        self._on_finished = on_finished or (lambda: rclpy.try_shutdown(context=self.context))
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.published = 0
        self.loops = 0
        self._published_at_loop_start = 0
        self.finished = False
        self.corrupt = ""  # why the bag could not be played to its end ("" = it could)
        self._iter = None
        self._pending = None
        self._last_clock_ns = None
        self._start_wall_ns = self._wall.now().nanoseconds + int(start_delay * 1e9)
        self._bag_start_ns = self._reader.start_time_ns
        self._timer = self.create_timer(tick, self._guarded(self._on_tick), clock=self._wall)
        self.get_logger().info(f"playing {bag} ({len(selected)} topics, clock "
                               f"{'recorded' if self._clock_from_bag else 'from log times' if self.publish_clock else 'off'})"
                               f" at rate {self.rate}{', looping' if self.loop else ''}")

    def _guarded(self, callback):
        return guarded(self.get_logger(), callback)

    def _on_tick(self) -> None:
        if self.finished:
            return
        now = self._wall.now().nanoseconds
        if now < self._start_wall_ns:
            return
        if self._iter is None:
            self._iter = self._reader.raw(self._play_topics)
            self._pending = self._next_message()
        # publish every message whose scheduled wall time has come
        while self._pending is not None:
            due = self._start_wall_ns + (self._pending.log_time_ns - self._bag_start_ns) / self.rate
            if due > now:
                return
            self._publish(self._pending)
            self._pending = self._next_message()
        self._end_of_bag(now)

    def _next_message(self):
        """The next message of the bag, or None at its end - also where it is damaged: what came
        before it is played, then the player stops (logged; no loop over a damaged bag)."""
        try:
            return next(self._iter, None)
        except RecordingError as exc:
            self.corrupt = str(exc)
            self.get_logger().error(f"{exc}; stopping after {self.published} messages")
            return None

    def _publish(self, m) -> None:
        if m.topic == CLOCK_TOPIC and self._clock_from_bag:
            self._clock_pub.publish(m.data)
        else:
            if self._clock_pub is not None and not self._clock_from_bag and m.log_time_ns != self._last_clock_ns:
                self._last_clock_ns = m.log_time_ns
                self._clock_pub.publish(ClockMsg(clock=Time(sec=m.log_time_ns // 1_000_000_000,
                                                            nanosec=m.log_time_ns % 1_000_000_000)))
            if m.topic in self._converted:
                try:
                    msg = to_installed(self._reader.decode(m), self._converted[m.topic])
                except RecordingError as exc:    # one damaged message: skipped, the rest played
                    self.get_logger().error(f"{exc}; skipped")
                    return
                self._topic_pubs[m.topic].publish(msg)
            else:
                self._topic_pubs[m.topic].publish(m.data)
        self.published += 1

    def _end_of_bag(self, now: int) -> None:
        if self.loop and self.published > self._published_at_loop_start and not self.corrupt:
            self._published_at_loop_start = self.published
            self.loops += 1
            self._iter = None
            self._last_clock_ns = None
            self._start_wall_ns = now
            self.get_logger().info(f"end of bag after {self.published} messages: loop {self.loops}")
            return
        self.finished = True
        self._timer.cancel()
        self.get_logger().info(f"played {self.published} messages; done")
        self._grace = self.create_timer(0.3, self._on_grace_over, clock=self._wall)

    def _on_grace_over(self) -> None:
        self._grace.cancel()
        self._on_finished()

    def on_shutdown(self) -> None:
        self._reader.__exit__(None, None, None)


def main(args=None):
    return run_node(lambda: BagPlayerNode(), NAME, args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
