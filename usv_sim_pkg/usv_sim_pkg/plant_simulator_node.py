"""plant_simulator: the "real" vessel (usv_core.plant.PlantSimulator) on the graph, and the clock.

Lock-step (default): publishes /clock = t_k and /usv/odom at t_k, waits for the /usv/thrust_cmd
stamped t_k, integrates one control period, publishes /clock = t_{k+1} and /usv/odom and /tf (map
-> base_link, REP-105) at t_{k+1}, then /usv/thrust_actual, /usv/disturbance and (with a /map)
/usv/collision stamped t_k (the odometry first: the controller computes while the period's
reports go out). Until the
first command it republishes the odometry every `odom_republish_period` wall seconds (and, with
`wait_for_map` / `wait_for_subscriber`, refuses the first command until it holds a /map and the
named node hears each of its outputs, so collision checking and a recording cover the run from
t = 0; the controller answers each republication alike); afterwards a
missing command within `command_timeout` wall seconds means zero thrust, a warning, and the next
step. With `wait_for_estimator` / `wait_for_injector` a step after the first also waits (at most
`command_timeout`) until the fault estimator (/fault_estimator/status) and the fault injector
(/fault_injector/heard) have reported hearing t_k, so what they decide on t_k reaches the plant
and the controller at the same step on any machine. Real-time: a wall timer steps every
control_period / rate_factor s with the latest command.

Every per-step message is serialized by hand and published raw (usv_common.odometry_cdr,
control_cdr, plant_cdr): the bytes rclpy would serialize, without a Python message per step; the
command and the peers' reports are read from their bytes.

The plant is the clock source: its timers run on the steady (wall) clock, never on sim time.
The hull is drawn by /usv/hull (visualization_msgs/Marker in base_link, latched, frame-locked:
published once, it moves with /tf, so the step costs nothing for it).
"""
from __future__ import annotations

import dataclasses
import time

import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker

from usv_common.callbacks import guarded
from usv_common.cdr import read_stamp_ns
from usv_common.control_cdr import read_thruster_command, serialize_thruster_command
from usv_common.fault_msgs import FaultInput
from usv_common.geometry import MessageError, ns_to_time
from usv_common.map_msgs import grid_to_map
from usv_common.node_main import EVENTS_EXECUTOR, run_node
from usv_common.odometry_cdr import OdometryWriter
from usv_common.params import declare_config, vessel_config_param
from usv_common.plant_cdr import (serialize_clock, serialize_collision_status,
                                  serialize_planar_transform, serialize_planar_wrench)
from usv_common.qos import CLOCK, LATCHED, RELIABLE
from usv_common.subscribers import node_matcher, unheard
from usv_core.maps.occupancy import MapError
from usv_core.params import param
from usv_core.plant import CommandError, PlantConfig, StepResult
from usv_core.vessel import load_vessel_config
from usv_interfaces.msg import CollisionStatus, FaultEstimatorStatus, FaultStatus, ThrusterCommand

NAME = "plant_simulator"
#: s (wall) the plant waits at the end of a run for its readers to acknowledge what it published.
FINAL_ACK_TIMEOUT = 10.0
MAP_FRAME, BASE_FRAME = "map", "base_link"
#: lock-step peer -> the topic on which it reports the sim time it has heard
PEER_TOPICS = {"estimator": "/fault_estimator/status", "injector": "/fault_injector/heard"}



@dataclasses.dataclass(frozen=True)
class PlantNodeSettings:
    """The node's own parameters (the simulated vessel's are PlantConfig's)."""

    timing: str = param("lockstep", "lockstep: one control period per command; realtime: a wall "
                        "timer", choices=("lockstep", "realtime"))
    vessel_config: str = vessel_config_param()
    command_timeout: float = param(2.0, "Wall time to wait for the command of t_k before applying "
                                   "zero thrust", unit="s", lo=1e-3, hi=3600.0)
    first_command_timeout: float = param(0.0, "Wall time to wait for the very first command before "
                                         "advancing with zero thrust (0 = wait indefinitely)",
                                         unit="s", lo=0.0, hi=1e6)
    odom_republish_period: float = param(0.5, "Wall time between republications of the initial "
                                         "odometry until the first command (lock-step)", unit="s",
                                         lo=0.01, hi=60.0)
    rate_factor: float = param(1.0, "Real-time timing: sim seconds per wall second", lo=1e-3,
                               hi=1000.0)
    max_sim_time: float = param(0.0, "Sim time at which the plant stops and exits 0 (0 = never)",
                                unit="s", lo=0.0, hi=1e9)
    wait_for_estimator: bool = param(False, "Lock-step: before each step after the first, also wait "
                                     "for the fault estimator's /fault_estimator/status of the current "
                                     "time (it has heard this odometry and announced what it decided), so "
                                     "its announcements reach the controller at the same step however "
                                     "loaded the machine; at most command_timeout, then the step goes on")
    wait_for_injector: bool = param(False, "Lock-step: before each step after the first, also wait "
                                    "for the fault injector's /fault_injector/heard of the current time "
                                    "(it has heard this odometry and published any fault it fired), so a "
                                    "scheduled onset is the same control period however loaded the "
                                    "machine; at most command_timeout, then the step goes on")
    wait_for_map: bool = param(False, "Lock-step: take the first step only once a /map is held, so "
                               "collision checking covers the run from t = 0 (first_command_timeout, "
                               "if set, starts without it)")
    wait_for_subscriber: str = param("", "Lock-step: take the first step only once this node (e.g. "
                                     "'recorder') hears every output of the plant, so a recording holds "
                                     "the run from t = 0 ('' = do not wait; first_command_timeout, if set, "
                                     "starts without it)")


#: Everything the node declares: (config class, parameter-name prefix).
PARAMETERS = ((PlantConfig, ""), (PlantNodeSettings, ""))


class PlantSimulatorNode(Node):
    """Thin ROS wrapper of PlantSimulator; see the module docstring for the protocol."""

    def __init__(self, *, on_finished=None, **kwargs):
        super().__init__(NAME, **kwargs)
        self.config = declare_config(self, PlantConfig).validate()
        s = self.settings = declare_config(self, PlantNodeSettings)
        self.timing = s.timing
        self.control_period = self.config.control_period
        self.command_timeout, self.first_command_timeout = s.command_timeout, s.first_command_timeout
        self.rate_factor, self.max_sim_time = s.rate_factor, s.max_sim_time
        self.plant = self.config.simulator(load_vessel_config(s.vessel_config or None))
        self.fault_input = FaultInput(self.get_logger(), self.plant.vessel.thrusters, self.plant.set_faults)
        self._period_ns = int(round(self.control_period * 1e9))
        self._on_finished = on_finished or self._shutdown
        self.finished = False
        self.steps = 0
        self.rejected_commands = 0
        self.timeouts = 0
        self._got_command = False
        self._latest = None  # realtime: (command, wall ns received)
        self.wait_for_estimator = s.wait_for_estimator and self.timing == "lockstep"
        self.wait_for_injector = s.wait_for_injector and self.timing == "lockstep"
        #: lock-step peers a step waits for -> sim ns of the latest time each has reported hearing
        self._heard = {peer: -1 for peer, on in (("estimator", self.wait_for_estimator),
                                                 ("injector", self.wait_for_injector)) if on}
        self.peer_timeouts = dict.fromkeys(self._heard, 0)  # steps that went on without a peer
        self._held = None         # lock-step: the command of t_k, held until every peer has heard t_k
        self._is_awaited = (node_matcher(s.wait_for_subscriber, "wait_for_subscriber")
                            if s.wait_for_subscriber else None)

        self._odom_pub = self.create_publisher(Odometry, "/usv/odom", RELIABLE)
        self._odom = OdometryWriter(MAP_FRAME, BASE_FRAME)  # published raw: no Python Odometry per step
        self._actual_pub = self.create_publisher(ThrusterCommand, "/usv/thrust_actual", RELIABLE)
        self._dist_pub = self.create_publisher(WrenchStamped, "/usv/disturbance", RELIABLE)
        self._collision_pub = self.create_publisher(CollisionStatus, "/usv/collision", RELIABLE)
        self._clock_pub = self.create_publisher(ClockMsg, "/clock", CLOCK)
        self._tf_pub = self.create_publisher(TFMessage, "/tf", RELIABLE)
        self._hull_pub = self.create_publisher(Marker, "/usv/hull", LATCHED)
        # raw: the command and the peers' stamps are read from their bytes (usv_common.control_cdr, cdr)
        self.create_subscription(ThrusterCommand, "/usv/thrust_cmd",
                                 self._guarded(self._on_command), RELIABLE, raw=True)
        self.create_subscription(FaultStatus, "/usv/fault", self._guarded(
            lambda msg: self.fault_input.on_message(msg, self.plant.time_ns)), LATCHED)
        self.create_subscription(OccupancyGrid, "/map", self._guarded(self._on_map), LATCHED)
        if self.wait_for_estimator:
            self.create_subscription(FaultEstimatorStatus, PEER_TOPICS["estimator"], self._guarded(
                lambda raw: self._on_heard("estimator", read_stamp_ns(raw, MessageError))),
                RELIABLE, raw=True)
        if self.wait_for_injector:
            self.create_subscription(Header, PEER_TOPICS["injector"], self._guarded(
                lambda raw: self._on_heard("injector", read_stamp_ns(raw, MessageError))),
                RELIABLE, raw=True)

        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._timeout_timer = None
        self._republish_timer = None
        self._first_timer = None
        if self.timing == "lockstep":
            self._republish_timer = self.create_timer(s.odom_republish_period,
                                                      self._guarded(self._on_republish),
                                                      clock=self._wall)
            self._timeout_timer = self.create_timer(self.command_timeout,
                                                    self._guarded(self._on_command_timeout),
                                                    clock=self._wall, autostart=False)
            if self.first_command_timeout > 0:
                self._first_timer = self.create_timer(self.first_command_timeout,
                                                      self._guarded(self._on_first_timeout),
                                                      clock=self._wall)
        else:
            self.create_timer(self.control_period / self.rate_factor,
                              self._guarded(self._on_realtime_tick), clock=self._wall)
        self._publish_state()
        self._hull_pub.publish(hull_marker(self.plant.vessel.hull.radius, self.plant.time_ns))
        self.get_logger().info(
            f"{self.timing} plant: control_period {self.control_period} s, RK4 at "
            f"{self.plant.substeps_for(self.control_period) / self.control_period:g} Hz, disturbance "
            f"{'on' if self.config.disturbance_enabled else 'off'}, initial state "
            f"{list(self.config.initial_state)}"
            + (f", stops at t = {self.max_sim_time} s" if self.max_sim_time > 0 else ""))

    # --- the one place where errors become log lines ------------------------------------------------
    def _guarded(self, callback):
        return guarded(self.get_logger(), callback)

    # --- inputs ----------------------------------------------------------------------------------------
    def _on_command(self, raw: bytes) -> None:
        if self.finished:
            return
        stamp, left, right = read_thruster_command(raw)
        if self.timing == "realtime":
            self._latest = ((left, right), self._wall.now().nanoseconds)
            return
        if stamp != self.plant.time_ns:
            self.get_logger().debug(f"ignoring stale command stamped {stamp} ns (now {self.plant.time_ns} ns)")
            return
        if not self._got_command:
            missing = self._start_missing()
            if missing:
                self.get_logger().info(f"first command held back: waiting for {'; '.join(missing)}",
                                       throttle_duration_sec=5.0)
                return  # answered again at the next republication of the initial odometry
            self._got_command = True
            for timer in (self._republish_timer, self._first_timer):
                if timer is not None:
                    timer.cancel()
        if self.steps > 0 and self._missing_peers():
            self._held = (left, right)
            return
        self._advance((left, right))

    def _start_missing(self) -> list[str]:
        """What the first step still waits for (wait_for_map, wait_for_subscriber)."""
        missing = ["a /map"] if self.settings.wait_for_map and self.plant.occupancy is None else []
        if self._is_awaited is not None:
            outputs = (self._clock_pub, self._odom_pub, self._tf_pub, self._actual_pub, self._dist_pub,
                       self._collision_pub)
            not_yet = unheard(self, outputs, self._is_awaited)
            if not not_yet:
                self._is_awaited = None  # heard once: the check is not repeated
            missing += not_yet
        return missing

    def _missing_peers(self) -> list[str]:
        """The lock-step peers that have not yet reported hearing the current time."""
        return [peer for peer, ns in self._heard.items() if ns < self.plant.time_ns]

    def _on_heard(self, peer: str, ns: int) -> None:
        """A peer's report of the sim time `ns` it has heard; releases a held step. A report of a time
        this plant has not reached is refused: kept, it would release every step up to it unheard."""
        if ns > self.plant.time_ns:
            self.get_logger().warning(f"{PEER_TOPICS[peer]} reports t = {ns * 1e-9:.2f} s, later than the "
                                      f"plant's t = {self.plant.time:.2f} s: ignored (another graph on this "
                                      "domain, or a replay?)", throttle_duration_sec=5.0)
            return
        self._heard[peer] = max(self._heard[peer], ns)
        if self._held is not None and not self._missing_peers() and not self.finished:
            command, self._held = self._held, None
            self._advance(command)

    def _on_map(self, msg: OccupancyGrid) -> None:
        """The map to check the hull against (in `map`, where the odometry is); a refused one
        keeps the previous map (or none)."""
        try:
            if msg.header.frame_id not in ("", MAP_FRAME):
                raise MessageError(f"frame '{msg.header.frame_id}' is not '{MAP_FRAME}' (the odometry's)")
            occupancy = grid_to_map(msg)
        except (MapError, MessageError) as exc:
            self.get_logger().error(f"/map refused, keeping the previous map: {exc}")
            return
        self.plant.set_map(occupancy)
        self.get_logger().info(f"collision checking against a {occupancy.width} x {occupancy.height} map "
                               f"at {occupancy.resolution} m")

    # --- timers ----------------------------------------------------------------------------------------
    def _on_republish(self) -> None:
        if not self._got_command and not self.finished:
            self._publish_state()

    def _on_first_timeout(self) -> None:
        if not self._got_command and not self.finished:
            missing = self._start_missing()   # first_command_timeout wins over the start conditions
            self.get_logger().warning(f"no command taken within first_command_timeout = "
                                      f"{self.first_command_timeout} s: advancing with zero thrust"
                                      + (f", without {'; '.join(missing)}" if missing else ""))
            self._got_command = True
            for timer in (self._republish_timer, self._first_timer):
                timer.cancel()
            self._advance((0.0, 0.0))

    def _on_command_timeout(self) -> None:
        if self.finished:
            return
        # the step goes on without every peer that has not heard t_k (armed after the first step)
        missing = self._missing_peers()
        for peer in missing:
            self.peer_timeouts[peer] += 1
        if self._held is not None:
            self.get_logger().warning(f"no {' or '.join(PEER_TOPICS[p] for p in missing)} for t = "
                                      f"{self.plant.time:.2f} s within {self.command_timeout} s: stepping on without it")
            command, self._held = self._held, None
            self._advance(command)
            return
        self.timeouts += 1
        self.get_logger().warning(f"no command{''.join(f' or {PEER_TOPICS[p]}' for p in missing)} for t = "
                                  f"{self.plant.time:.2f} s within {self.command_timeout} s: applying zero thrust")
        self._advance((0.0, 0.0))

    def _on_realtime_tick(self) -> None:
        if self.finished:
            return
        command = (0.0, 0.0)
        if self._latest is not None:
            cmd, received_ns = self._latest
            if self._wall.now().nanoseconds - received_ns <= self.command_timeout * 1e9:
                command = cmd
            else:
                self.get_logger().warning(f"latest command older than {self.command_timeout} s: zero thrust",
                                          throttle_duration_sec=5.0)
        self._advance(command)

    # --- the step -------------------------------------------------------------------------------------
    def _advance(self, command) -> None:
        """Apply `command` for one control period (zero thrust if it is rejected) and publish."""
        self.fault_input.apply_due(self.plant.time_ns)
        try:
            result = self.plant.step(command, self.control_period)
        except CommandError as exc:
            self.rejected_commands += 1
            self.get_logger().warning(f"command for t = {self.plant.time:.2f} s rejected: {exc}; "
                                      "applying zero thrust")
            result = self.plant.step((0.0, 0.0), self.control_period)
        self.steps += 1
        self._publish_state()    # the next step's inputs first: the controller starts on them while
        self._publish_step(result)  # this period's reports go out
        if self.max_sim_time > 0 and self.plant.time_ns >= int(round(self.max_sim_time * 1e9)):
            self._finish()

    def _finish(self) -> None:
        self.finished = True
        for timer in (self._timeout_timer, self._republish_timer, self._first_timer):
            if timer is not None:
                timer.cancel()
        self.get_logger().info(f"max_sim_time {self.max_sim_time} s reached after {self.steps} steps "
                               f"({self.timeouts} timeouts, {self.rejected_commands} rejected commands, "
                               + "".join(f"{n} {peer} timeouts, " for peer, n in self.peer_timeouts.items()) +
                               f"{self.plant.collision_count} collisions); stopping")
        # a short wall grace so the last messages reach reliable subscribers before we leave
        self._grace = self.create_timer(0.3, self._on_grace_over, clock=self._wall)

    def _on_grace_over(self) -> None:
        """Leave once every reliable reader has acknowledged everything published (at most
        FINAL_ACK_TIMEOUT s): a recorder that lags on a loaded machine still gets the run's tail."""
        self._grace.cancel()
        start = time.monotonic()
        for pub in self.publishers:
            left = start + FINAL_ACK_TIMEOUT - time.monotonic()
            if left <= 0 or not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                self.get_logger().warning(f"{pub.topic_name}: not every reader acknowledged the last "
                                          f"messages within {FINAL_ACK_TIMEOUT} s; leaving anyway")
                break
        else:
            self.get_logger().info(f"every reader acknowledged the run's messages "
                                   f"({time.monotonic() - start:.2f} s)")
        self._on_finished()

    def _shutdown(self) -> None:
        rclpy.try_shutdown(context=self.context)

    # --- publishing ---------------------------------------------------------------------------------
    def _publish_step(self, r: StepResult) -> None:
        """This period's reports, serialized by hand and published raw (usv_common.plant_cdr)."""
        stamp_ns = r.t_start_ns
        self._actual_pub.publish(serialize_thruster_command(stamp_ns, *r.delivered))
        self._dist_pub.publish(serialize_planar_wrench(stamp_ns, BASE_FRAME, *r.disturbance))
        if r.collision is not None:
            self._collision_pub.publish(serialize_collision_status(
                stamp_ns, MAP_FRAME, r.collision.in_collision, r.collision.clearance,
                r.collision.collision_count))
            if r.collision.new_events:
                self.get_logger().warning(f"collision at t = {r.t_start_ns * 1e-9:.2f} s "
                                          f"(event {r.collision.collision_count}, clearance "
                                          f"{r.collision.clearance:.2f} m)")

    def _publish_state(self) -> None:
        """/clock = now, then /usv/odom and /tf at now; (re)arms the lock-step command timeout."""
        now_ns = self.plant.time_ns
        self._clock_pub.publish(serialize_clock(now_ns))
        x, y, psi, u, v, r = (float(s) for s in self.plant.state)
        self._odom_pub.publish(self._odom.serialize(now_ns, x, y, psi, u, v, r))
        self._tf_pub.publish(serialize_planar_transform(now_ns, MAP_FRAME, BASE_FRAME, x, y, psi))
        if self._timeout_timer is not None and self._got_command and not self.finished:
            self._timeout_timer.reset()


def hull_marker(radius: float, stamp_ns: int) -> Marker:
    """The hull to scale in base_link: a translucent disc of the collision radius (what the
    planner and the collision check use), frame-locked so it follows /tf."""
    m = Marker(ns="hull", id=0, type=Marker.CYLINDER, action=Marker.ADD, frame_locked=True)
    m.header.frame_id, m.header.stamp = BASE_FRAME, ns_to_time(stamp_ns)
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = 2.0 * float(radius)
    m.scale.z = 0.5  # m, drawn height
    m.color.r, m.color.g, m.color.b, m.color.a = 1.0, 0.55, 0.0, 0.8
    return m


def main(args=None):
    return run_node(lambda: PlantSimulatorNode(), NAME, args, executor_factory=EVENTS_EXECUTOR)


if __name__ == "__main__":
    import sys
    sys.exit(main())
