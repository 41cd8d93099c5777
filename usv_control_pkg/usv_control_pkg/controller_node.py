"""controller: RBF-MPC path tracking with the fault-tolerant strategy; traditional MPC baseline.

A thin ROS wrapper of usv_core.control.controller.TrackingController: it converts messages and
parameters, nothing else.

* `mode` = traditional | rbf | rbf_ftc (SPEC §5-6; the same MPC weights in every mode).
* `timing` = lockstep (default): each /usv/odom is answered by exactly one /usv/thrust_cmd stamped
  with that odometry's stamp (a republished odometry gets the same command again); realtime: a
  `control_rate` Hz timer on the node clock (sim time) uses the latest odometry.
* Reference: `reference.source` = line (`reference.line_origin`, `reference.line_heading`), waypoints
  (`reference.waypoints`) or path
  (/usv/reference_path, latched; read from its raw bytes, at most usv_core.limits.MAX_PATH_POSES
  poses - a longer one is refused before conversion: no reference, zero thrust; tracked no faster
  than its pose stamps' planned top speed). A path replacing the tracked one is a clean switch
  (the MPC keeps its warm start). A switch announced on /usv/reference_switch
  (usv_interfaces/ReferenceSwitch, stamp t_s) takes the path stamped t_s at the first step at or
  after t_s; in lock-step the controller answers no odometry from t_s on until that path has
  arrived (at most `switch_timeout` wall s), so a replanned reference starts at the same step
  however long the planner took (usv_core.control.reference_switch).
* Faults: /usv/fault (latched) -> the strategy (mode rbf_ftc only). Remapped to the fault
  estimator's /usv/fault_estimate, `wait_for_estimator` makes a lock-step step wait (at most
  `estimator_timeout` wall s) for the estimator's /fault_estimator/status of its odometry, so a
  fault decided on that odometry acts from that very step, as in the core loop.
* Sim time: in lock-step the node takes no /clock callback (usv_common.sampled_clock): every
  answer is stamped with its odometry's stamp, and sim time is read only when an odometry older
  than the last answered one arrives (gone back as well: a new run, e.g. a bag replayed in a
  loop; otherwise a stale odometry) and for the watchdog's status. Real-time timing keeps rclpy's
  /clock subscription for its timer.
* Publishes /usv/thrust_cmd, /controller/status (usv_interfaces/ControllerStatus) and
  /controller/prediction (nav_msgs/Path, the MPC's predicted horizon), each serialized by hand
  and published raw (usv_common.control_cdr, usv_common.path_cdr): no Python message per step.
* Safe behaviour: non-finite or implausible odometry, odometry in another frame or with a
  non-unit quaternion, stale or missing odometry, no reference, or any error ->
  zero thrust and a status saying why (lock-step without odometry: the status only - the plant
  applies zero thrust itself); solver failure -> the shifted previous plan, then zero.
  Errors become status messages / log lines in ONE place (`_control_step` and `_guarded`).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node

from usv_common.callbacks import guarded
from usv_common.control_cdr import serialize_controller_status, serialize_thruster_command
from usv_common.fault_msgs import FaultInput
from usv_common.geometry import MessageError, odometry_state, time_to_ns
from usv_common.node_main import EVENTS_EXECUTOR, run_node
from usv_common.odometry_cdr import read_odometry
from usv_common.params import declare_config, refuse_run_time_changes, vessel_config_param
from usv_common.path_cdr import PathArrays, PathMessageError, path_points, serialize_planar_path
from usv_common.qos import LATCHED, RELIABLE
from usv_common.sampled_clock import SampledSimClock
from usv_common.subscribers import node_matcher, unheard
from usv_core.control.controller import ControllerConfig, ControlOutput, TrackingController
from usv_core.control.reference import PolylinePath
from usv_core.control.reference_switch import ReferenceSwitches
from usv_core.errors import UsvError
from usv_core.limits import MAX_PATH_POSES
from usv_core.params import param
from usv_core.vessel import load_vessel_config
from usv_interfaces.msg import ControllerStatus, FaultEstimatorStatus, FaultStatus, ReferenceSwitch, ThrusterCommand

NAME = "controller"
MAP_FRAME, BASE_FRAME = "map", "base_link"



@dataclasses.dataclass(frozen=True)
class ControllerNodeSettings:
    """The node's own parameters (the controller's are ControllerConfig's)."""

    vessel_config: str = vessel_config_param()
    timing: str = param("lockstep", "lockstep: answer each odometry; realtime: a timer",
                        choices=("lockstep", "realtime"))
    control_rate: float = param(10.0, "Real-time timing: control rate (node clock)", unit="Hz",
                                lo=0.1, hi=1000.0)
    odom_timeout: float = param(1.0, "Odometry older than this is stale (sim time in realtime "
                                "timing, wall time in lock-step)", unit="s", lo=1e-3, hi=3600.0)
    wait_for_subscriber: str = param("", "Lock-step: answer odometry only once the node of this "
                                     "name (bare, or /namespace/name; the scenario files: recorder) "
                                     "subscribes to /usv/thrust_cmd, /controller/status and "
                                     "/controller/prediction and each is matched with every "
                                     "subscriber that can match it, so that node hears the first "
                                     "command; no time limit ('' = answer at once)")
    wait_for_reference: bool = param(False, "Lock-step: answer odometry only once a reference is "
                                     "set (the plant republishes its first odometry meanwhile), so "
                                     "a run starts on the path, not with zero-thrust steps")
    switch_timeout: float = param(30.0, "Lock-step: longest wait at an announced reference switch "
                                  "for its path (then the current path is kept)", unit="s", lo=0.1,
                                  hi=3600.0)
    wait_for_estimator: bool = param(False, "Lock-step: answer an odometry (after the first) only once "
                                     "the fault estimator's /fault_estimator/status of its time has "
                                     "arrived, so a fault decided on that odometry (announce_delay 0) "
                                     "acts from that very step; the graph with estimated faults sets it")
    estimator_timeout: float = param(1.0, "Lock-step with wait_for_estimator: longest wall-time wait for "
                                     "the estimator's status (then the odometry is answered without it, "
                                     "with a warning; checked every half of it, so below the plant's "
                                     "command_timeout it answers before the plant gives up)", unit="s",
                                     lo=0.01, hi=3600.0)


#: Everything the node declares: (config class, parameter-name prefix).
PARAMETERS = ((ControllerConfig, ""), (ControllerNodeSettings, ""))


class ControllerNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(NAME, **kwargs)
        config = declare_config(self, ControllerConfig).validate()
        s = declare_config(self, ControllerNodeSettings)
        refuse_run_time_changes(self, ["use_sim_time"], "the control timer and the odometry ages "
                                "would switch clocks mid-run")
        self.settings = s
        vessel = load_vessel_config(s.vessel_config or None)
        self.core = TrackingController(vessel, config)
        self.fault_input = FaultInput(
            self.get_logger(), vessel.thrusters, self.core.set_faults,
            " (used by the strategy)" if config.uses_strategy else " (ignored in this mode)")
        self.mode = config.mode
        self._latest_odom = None        # (stamp ns, state, wall ns received, why refused or '')
        self._answered = None           # (stamp ns, ControlOutput) of the last answered odometry
        self.switches = ReferenceSwitches()  # announced reference switches and their paths
        self._held = None               # (stamp ns, state, why refused, wall ns) waiting at a switch
                                        # or for the estimator
        self._estimator_ns = -1         # sim ns of the latest /fault_estimator/status (wait_for_estimator)
        self._estimator_given_up = -1   # the odometry stamp answered without the estimator's status
        self.steps = 0
        self._is_awaited = (node_matcher(s.wait_for_subscriber, "wait_for_subscriber")
                            if s.wait_for_subscriber else None)
        self._outputs_ready = self._is_awaited is None
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        # lock-step: sim time read on demand, no Python per /clock message (module docstring)
        self._sim_clock = SampledSimClock(self) if s.timing == "lockstep" else None

        self._cmd_pub = self.create_publisher(ThrusterCommand, "/usv/thrust_cmd", RELIABLE)
        self._status_pub = self.create_publisher(ControllerStatus, "/controller/status", RELIABLE)
        self._pred_pub = self.create_publisher(Path, "/controller/prediction", RELIABLE)
        # raw: the 13 numbers read from the bytes (usv_common.odometry_cdr), not a Python Odometry
        self.create_subscription(Odometry, "/usv/odom", self._guarded(self._on_odom), RELIABLE, raw=True)
        self.create_subscription(FaultStatus, "/usv/fault", self._guarded(self._on_fault), LATCHED)
        if s.wait_for_estimator and s.timing == "lockstep":
            # after /usv/fault: the estimator publishes a step's announcement before its status
            self.create_subscription(FaultEstimatorStatus, "/fault_estimator/status",
                                     self._guarded(self._on_estimator_status), RELIABLE)
        if config.reference.source == "path":
            # raw: the positions are read from the bytes (usv_common.path_cdr), not from one
            # rclpy object per pose, and a path over MAX_PATH_POSES is refused before that
            self.create_subscription(Path, "/usv/reference_path", self._guarded(self._on_path), LATCHED, raw=True)
            self.create_subscription(ReferenceSwitch, "/usv/reference_switch", self._guarded(self._on_switch),
                                     RELIABLE)
        else:
            self.core.set_path(config.reference.fixed_path())
        # Sim time going back (a bag replayed in a loop, a restarted simulator) starts a new run.
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1), on_clock_change=False),
            post_callback=self._guarded(self._on_time_jump))
        if s.timing == "realtime":
            self.create_timer(1.0 / s.control_rate, self._guarded(self._on_control_tick))
        else:
            period = min(s.odom_timeout, s.estimator_timeout / 2) if s.wait_for_estimator else s.odom_timeout
            self.create_timer(period, self._guarded(self._on_watchdog), clock=self._wall)
        r = config.reference
        ref = {"line": f"line through {list(r.line_origin)} heading {r.line_heading} rad",
               "waypoints": f"waypoints {list(r.waypoints)}"}.get(r.source, "/usv/reference_path")
        self.get_logger().info(
            f"{self.mode} controller ({s.timing}): N = {config.mpc.horizon}, dt = {config.mpc.dt} s, "
            f"solver {config.mpc.solver}/{config.mpc.qpsol}, reference {ref}, cruise "
            f"{config.reference.cruise_speed} m/s"
            + (f", RBF {config.rbf.num_centres} units ({config.rbf.rule})" if config.uses_network else ""))

    # --- the one place where callback errors become log lines --------------------------------
    def _guarded(self, callback):
        return guarded(self.get_logger(), callback)

    # --- inputs ------------------------------------------------------------------------------
    def _on_odom(self, raw: bytes) -> None:
        odom = read_odometry(raw)  # bytes that are no Odometry: MessageError, logged, not answered
        stamp = odom.stamp_ns
        if self._sim_clock is not None and self._answered is not None and stamp < self._answered[0]:
            self._sim_clock.now()  # sim time gone back as well: _on_time_jump starts a new run
        try:
            state, refused = odometry_state(odom), ""
        except MessageError as exc:
            state, refused = np.full(6, math.nan), f"odometry refused: {exc}"
        self._latest_odom = (stamp, state, self._wall.now().nanoseconds, refused)
        if self.settings.timing != "lockstep":
            return
        if not self._outputs_subscribed():
            return  # the plant republishes this odometry until it gets an answer
        if self.settings.wait_for_reference and not self.core.has_path:
            self.get_logger().info("waiting for a reference path before answering odometry",
                                   throttle_duration_sec=5.0)
            return  # likewise: answered once /usv/reference_path arrives
        if self._answered is not None:
            last_stamp, last_out = self._answered
            if stamp == last_stamp:  # the plant republished it: the same answer again
                self._publish(stamp, last_out, prediction=False)
                return
            if stamp < last_stamp:
                self._publish(stamp, self.core.zero_output(
                    f"stale odometry: stamp {stamp * 1e-9:.3f} s is older than the last answered "
                    f"{last_stamp * 1e-9:.3f} s", reset=False), remember=False)
                return
        if not self._hold(stamp, state, refused):
            self._answer(stamp, state, refused)

    def _answer(self, stamp: int, state, refused: str) -> None:
        self._publish(stamp, self.core.zero_output(refused) if refused else self._control_step(stamp, state))

    def _hold(self, stamp: int, state, refused: str) -> bool:
        """Lock-step: apply the reference due at this step; True (the odometry kept unanswered)
        while a switch announced at or before it still waits for its path, or (wait_for_estimator)
        while the estimator has not yet reported its decision on this odometry."""
        if self._waits_for_estimator(stamp):
            if self._held is None or self._held[0] != stamp:
                self._held = (stamp, state, refused, self._wall.now().nanoseconds)
            return True
        self._apply_due(stamp)
        waiting = self.switches.waiting(stamp)
        if waiting is None:
            self._held = None
            return False
        if self._held is None or self._held[0] != stamp:
            self._held = (stamp, state, refused, self._wall.now().nanoseconds)
            self.get_logger().info(f"t = {stamp * 1e-9:.2f} s: waiting for the reference announced for "
                                   f"t = {waiting * 1e-9:.2f} s")
        return True

    def _waits_for_estimator(self, stamp: int) -> bool:
        """wait_for_estimator: the estimator has not reported this odometry's time yet (the first
        answered odometry, and one the wait was given up on, do not wait)."""
        return (self.settings.wait_for_estimator and self._answered is not None
                and self._estimator_ns < stamp and self._estimator_given_up != stamp)

    def _on_estimator_status(self, msg: FaultEstimatorStatus) -> None:
        self._estimator_ns = max(self._estimator_ns, time_to_ns(msg.header.stamp))
        self._release_held()

    def _release_held(self) -> None:
        """Answer the odometry kept at a switch, unless it must still wait."""
        if self._held is not None:
            stamp, state, refused, _ = self._held
            if not self._hold(stamp, state, refused):
                self._answer(stamp, state, refused)

    def _on_time_jump(self, jump) -> None:
        """The node clock went back by -jump.delta: forget the last answer and restart the core, so
        the new run's odometry is answered (not refused as older) exactly as by a fresh controller."""
        self.get_logger().warning(
            f"sim time jumped back by {-jump.delta.nanoseconds * 1e-9:.3f} s (to "
            f"{self.get_clock().now().nanoseconds * 1e-9:.3f} s): a new run, the controller starts over "
            f"(warm start, network, last answered odometry reset; path and faults kept)")
        self._answered = None
        self._latest_odom = None
        self.core.restart()

    def _outputs_subscribed(self) -> bool:
        """True once `wait_for_subscriber` hears every output (usv_common.subscribers; checked
        until it holds, with no time limit). Another subscriber (the plant on /usv/thrust_cmd)
        does not stand in for it."""
        if self._outputs_ready:
            return True
        missing = unheard(self, (self._cmd_pub, self._status_pub, self._pred_pub), self._is_awaited)
        self._outputs_ready = not missing
        name = self.settings.wait_for_subscriber
        if missing:
            self.get_logger().info(f"waiting for '{name}' to hear every output ({'; '.join(missing)})",
                                   throttle_duration_sec=5.0)
        else:
            self.get_logger().info(f"'{name}' hears every output: answering odometry")
        return self._outputs_ready

    def _on_fault(self, msg: FaultStatus) -> None:
        last = self._answered[0] if self._answered is not None else 0
        self.fault_input.on_message(msg, last)

    def _on_switch(self, msg: ReferenceSwitch) -> None:
        switch_ns = time_to_ns(msg.header.stamp)
        last = self._answered[0] if self._answered is not None else 0
        if switch_ns <= last:
            self.get_logger().warning(f"reference switch for t = {switch_ns * 1e-9:.2f} s announced at t = "
                                      f"{last * 1e-9:.2f} s: its path applies when it arrives (step not reproducible)")
        self.switches.announce(switch_ns, msg.reason)

    def _on_path(self, raw: bytes) -> None:
        try:
            arrays = path_points(raw, MAX_PATH_POSES)
        except PathMessageError as exc:
            self.core.clear_path()
            raise PathMessageError(f"/usv/reference_path refused: {exc} (usv_core.limits.MAX_PATH_POSES = "
                                   f"{MAX_PATH_POSES}): no reference, zero thrust") from None
        switch_ns = arrays.stamp_ns
        path = self._path_of(arrays)
        if self.switches.expects(switch_ns):
            self.switches.arrive(switch_ns, path)
            self.get_logger().info(f"reference for t = {switch_ns * 1e-9:.2f} s arrived")
            if self.settings.timing == "lockstep":
                self._release_held()
            return
        self._apply(path)

    def _path_of(self, arrays: PathArrays) -> PolylinePath | None:
        """The path of a /usv/reference_path message, or None (logged: no reference, zero thrust)."""
        if not len(arrays.points):
            self.get_logger().warning("empty /usv/reference_path: no reference, zero thrust")
            return None
        frame = arrays.frame
        if frame not in ("", MAP_FRAME):
            self.get_logger().error(f"/usv/reference_path in frame '{frame}', expected '{MAP_FRAME}': "
                                    "no reference, zero thrust")
            return None
        points = arrays.points
        try:
            return PolylinePath.timed(points, arrays.stamps_ns * 1e-9)
        except UsvError as exc:
            self.get_logger().error(f"/usv/reference_path refused: {exc}; no reference, zero thrust")
            return None

    def _apply(self, path: PolylinePath | None) -> None:
        if path is None:
            self.core.clear_path()
            return
        switching = self.core.has_path
        self.core.set_path(path)
        self.get_logger().info(f"tracking a {len(path.points)}-pose path, {self.core.path_length():.1f} m"
                               + (f", at most {path.max_speed:.3f} m/s" if math.isfinite(path.max_speed) else "")
                               + (" (switched from the previous one)" if switching else ""))

    def _apply_due(self, t_ns: int) -> None:
        due, path = self.switches.due(t_ns)
        if due:
            self._apply(path)

    # --- timers ------------------------------------------------------------------------------
    def _on_control_tick(self) -> None:
        """Real-time mode: one step with the latest odometry (zero thrust if none or stale)."""
        now_ns = self.get_clock().now().nanoseconds
        self._apply_due(now_ns)
        if self.switches.waiting(now_ns) is not None:
            self.get_logger().warning("an announced reference has not arrived: tracking the current one",
                                      throttle_duration_sec=2.0)
        if self._latest_odom is None:
            out = self.core.zero_output("no odometry received yet")
        else:
            stamp, state, _, refused = self._latest_odom
            age = (now_ns - stamp) * 1e-9
            if refused:
                out = self.core.zero_output(refused)
            elif age > self.settings.odom_timeout:
                out = self.core.zero_output(f"stale odometry: {age:.2f} s old (odom_timeout "
                                            f"{self.settings.odom_timeout} s)")
            else:
                out = self._control_step(stamp, state)
        self._publish(now_ns, out)

    def _on_watchdog(self) -> None:
        """Lock-step: odometry stopped coming -> an error status (zero thrust commanded).

        Only the status is published: in lock-step a command answers an odometry stamp, and the
        plant itself applies zero thrust when no answer comes within its command_timeout; a
        command stamped "now" could be taken as the answer to an odometry still in our queue.
        And nothing of the controller's state changes: a wall-clock pause of the plant (a loaded
        machine) must not change the next answer, or a lock-step run would depend on the load."""
        if self._held is not None:
            waited = (self._wall.now().nanoseconds - self._held[3]) * 1e-9
            if self._waits_for_estimator(self._held[0]):
                if waited > self.settings.estimator_timeout:
                    self._estimator_given_up = self._held[0]
                    self.get_logger().warning(
                        f"no /fault_estimator/status for t = {self._held[0] * 1e-9:.2f} s within "
                        f"{self.settings.estimator_timeout:g} s: answering without it (a fault decided "
                        "on it acts late: not reproducible)")
                    self._release_held()
                return
            waiting = self.switches.waiting(self._held[0])
            if waiting is not None and waited > self.settings.switch_timeout:
                reason = self.switches.give_up(waiting)
                self.get_logger().error(f"the reference announced for t = {waiting * 1e-9:.2f} s ({reason or 'no reason'})"
                                        f" did not arrive within {self.settings.switch_timeout:g} s: tracking "
                                        "the current one")
                self._release_held()
            return
        if self._latest_odom is None:
            return
        age = (self._wall.now().nanoseconds - self._latest_odom[2]) * 1e-9
        if age > self.settings.odom_timeout:
            out = self.core.zero_output(f"no odometry for {age:.1f} s (odom_timeout "
                                        f"{self.settings.odom_timeout} s)", reset=False)
            self._publish(self._sim_clock.now().nanoseconds, out, remember=False, command=False)

    # --- the control step: typed errors -> status, in one place ------------------------------
    def _control_step(self, stamp_ns: int, state: np.ndarray) -> ControlOutput:
        self.fault_input.apply_due(stamp_ns)
        try:
            return self.core.compute(stamp_ns * 1e-9, state)
        except UsvError as exc:
            self.get_logger().error(f"control step at t = {stamp_ns * 1e-9:.2f} s: {exc}")
            return self.core.zero_output(f"error: {exc}")
        except Exception as exc:  # noqa: BLE001 - the catch-all: zero thrust, keep running
            self.get_logger().error(f"control step at t = {stamp_ns * 1e-9:.2f} s: unexpected "
                                    f"{type(exc).__name__}: {exc}")
            return self.core.zero_output(f"unexpected error: {type(exc).__name__}: {exc}")

    # --- outputs -----------------------------------------------------------------------------
    def _publish(self, stamp_ns: int, out: ControlOutput, *, prediction: bool = True,
                 remember: bool = True, command: bool = True) -> None:
        # the command and the status published raw (usv_common.control_cdr): no Python message
        left, right = float(out.thrust[0]), float(out.thrust[1])
        if command:
            self._cmd_pub.publish(serialize_thruster_command(stamp_ns, left, right))
        if remember:
            self._answered = (stamp_ns, out)
            self.steps += 1
        self._status_pub.publish(serialize_controller_status(
            stamp_ns, MAP_FRAME, self.mode, out.ok, out.message, out.solve_time, out.cost,
            out.cross_track, out.heading_error, out.nn_residual, out.solver_status, out.fallback,
            out.progress, out.goal_reached, left, right, out.lag))
        if not out.ok:
            self.get_logger().warning(f"t = {stamp_ns * 1e-9:.2f} s: {out.message}",
                                      throttle_duration_sec=2.0)
        # The horizon as a Path is the step's largest message: built only for a subscriber (a
        # recorded run has one, the recorder; an unrecorded run skips it)
        if prediction and len(out.prediction) and self._pred_pub.get_subscription_count():
            self._pred_pub.publish(self._prediction_msg(stamp_ns, out.prediction))

    def _prediction_msg(self, stamp_ns: int, states: np.ndarray) -> bytes:
        """The predicted horizon as a serialized nav_msgs/Path (published raw: no Python object
        per pose), pose i stamped i prediction steps after the odometry it answers."""
        dt_ns = int(round(self.core.config.mpc.dt * 1e9))
        stamps = stamp_ns + dt_ns * np.arange(len(states), dtype=np.int64)
        return serialize_planar_path(MAP_FRAME, stamp_ns, stamps, states[:, :2], states[:, 2])

    def destroy_node(self) -> None:
        if self._sim_clock is not None:
            self._sim_clock.destroy()
        super().destroy_node()

    def on_shutdown(self) -> None:
        """Stop the vessel: one zero command on the way out (Nav2's controller does the same)."""
        try:
            stamp = self._answered[0] if self._answered is not None else 0
            self._cmd_pub.publish(serialize_thruster_command(stamp, 0.0, 0.0))
        except Exception:  # noqa: BLE001 - the context may already be shut down
            pass


def main(args=None):
    return run_node(lambda: ControllerNode(), NAME, args, executor_factory=EVENTS_EXECUTOR)


if __name__ == "__main__":
    import sys
    sys.exit(main())
