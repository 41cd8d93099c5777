"""fault_estimator: thruster faults detected, isolated and estimated from what the vessel measures.

A thin ROS wrapper of usv_core.fault_estimation.FaultEstimator: it converts messages and
parameters, nothing else.

* Inputs: /usv/odom (the stamp and the body velocities u, v, r; frames `map` / `base_link`) and
  /usv/thrust_cmd (what was commanded). Never /usv/thrust_actual or /usv/fault.
* Outputs: /usv/fault_estimate (usv_interfaces/FaultStatus, reliable, transient-local, depth 1,
  like the injector's /usv/fault: healthy stamped 0 at start, then each decision stamped with
  the sim time it acts from, the transition's end + `announce_delay`) and /fault_estimator/status
  (usv_interfaces/FaultEstimatorStatus: residuals, CUSUM statistics, decision, estimate,
  confidence, observability; one per input).
* The controller takes the estimate instead of the truth by remapping its fault input:
  `ros2 run usv_control_pkg controller --ros-args -r /usv/fault:=/usv/fault_estimate`.
* Bad input (odometry in another frame, non-finite or implausible values, a stamp going back, a
  gap, a period whose command never came, a stale command): no decision on it, a status with
  the reason (processed = false), a warning, the estimate held. No odometry or no command for
  `input_timeout` wall seconds: the same, from a watchdog. Sim time going back (a new run):
  the estimator starts over and announces healthy.
"""
from __future__ import annotations

import dataclasses
import math
import re

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node

from usv_common.callbacks import guarded
from usv_common.fault_msgs import fault_status_message
from usv_common.geometry import ns_to_time, time_to_ns
from usv_common.node_main import run_node
from usv_common.odometry_cdr import read_odometry
from usv_common.params import declare_config, vessel_config_param
from usv_common.qos import LATCHED, RELIABLE
from usv_core.fault_estimation import EstimatorStep, FaultEstimator, FaultEstimatorConfig
from usv_core.fault_estimation.monitor import MonitorStep
from usv_core.faults import FaultKind, FaultState, Thruster
from usv_core.params import param
from usv_core.vessel import load_vessel_config
from usv_interfaces.msg import FaultEstimatorStatus, FaultStatus, ThrusterCommand, ThrusterEstimate

NAME = "fault_estimator"
MAP_FRAME, BASE_FRAME = "map", "base_link"
WARNING_PERIOD_NS = 2_000_000_000   # the same kind of refusal is logged at most this often


@dataclasses.dataclass(frozen=True)
class FaultEstimatorNodeSettings:
    """The node's own parameters (the estimator's are FaultEstimatorConfig's)."""

    vessel_config: str = vessel_config_param("its nominal model and thrusters are the estimator's")
    input_timeout: float = param(2.0, "Wall time without odometry, or without a command while odometry "
                                 "comes, after which the node reports the input missing", unit="s",
                                 lo=1e-3, hi=3600.0)


#: Everything the node declares: (config class, parameter-name prefix).
PARAMETERS = ((FaultEstimatorConfig, ""), (FaultEstimatorNodeSettings, ""))


def thruster_estimate_message(thruster: int, kind: FaultKind, value: float,
                              m: MonitorStep | None) -> ThrusterEstimate:
    """One thruster's part of a status: the decision (kind, value) and, for a processed
    transition, its statistics (NaN when no decision was made on the input)."""
    nan = math.nan
    msg = ThrusterEstimate(thruster=thruster, kind=int(kind),
                           effectiveness=value if kind is FaultKind.PROPORTIONAL else 1.0,
                           max_thrust=value if kind is FaultKind.LIMITING else 0.0)
    if m is None:
        for name in ("commanded", "delivered", "innovation", "drift", "threshold", "cusum_deficit",
                     "cusum_surplus", "confidence", "effectiveness_std", "max_thrust_std", "onset"):
            setattr(msg, name, nan)
        return msg
    msg.commanded, msg.delivered, msg.innovation = m.commanded, m.delivered, m.innovation
    msg.drift, msg.threshold = m.drift, m.threshold
    msg.cusum_deficit, msg.cusum_surplus, msg.confidence = m.cusum_deficit, m.cusum_surplus, m.confidence
    msg.effectiveness_std, msg.max_thrust_std = m.effectiveness_std, m.max_thrust_std
    msg.max_thrust_observable, msg.binding_samples = m.max_thrust_observable, m.binding
    msg.onset, msg.segment_samples = m.onset, m.samples
    return msg


def status_message(step: EstimatorStep) -> FaultEstimatorStatus:
    msg = FaultEstimatorStatus(processed=step.processed, reason=step.reason, detecting=step.detecting,
                               calibrating=step.calibrating)
    msg.header.stamp, msg.header.frame_id = ns_to_time(step.t_ns), BASE_FRAME
    msg.residual_surge, msg.residual_yaw = (float(v) for v in step.residual)
    msg.noise_left, msg.noise_right = (float(v) for v in step.noise)
    parts = []
    for thruster in Thruster:
        fault = step.estimate[thruster]
        kind = fault.kind if fault is not None else FaultKind.NONE
        value = (fault.effectiveness if kind is FaultKind.PROPORTIONAL else fault.max_thrust) if fault else math.nan
        parts.append(thruster_estimate_message(int(thruster), kind, float(value),
                                               step.thrusters[thruster] if step.thrusters else None))
    msg.left, msg.right = parts
    msg.estimate = fault_status_message(step.t_ns, step.estimate)
    return msg


class FaultEstimatorNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(NAME, **kwargs)
        config = declare_config(self, FaultEstimatorConfig).validate()
        self.settings = s = declare_config(self, FaultEstimatorNodeSettings)
        self.core = FaultEstimator(load_vessel_config(s.vessel_config or None), config)
        self.published: list[FaultStatus] = []      # every /usv/fault_estimate sent (tests, the log)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._last_odom_wall = self._last_command_wall = None
        self._warned: dict[str, int] = {}           # kind of refusal -> wall ns it was last logged
        self._estimate_pub = self.create_publisher(FaultStatus, "/usv/fault_estimate", LATCHED)
        self._status_pub = self.create_publisher(FaultEstimatorStatus, "/fault_estimator/status", RELIABLE)
        self.create_subscription(Odometry, "/usv/odom", self._guarded(self._on_odom), RELIABLE, raw=True)
        self.create_subscription(ThrusterCommand, "/usv/thrust_cmd", self._guarded(self._on_command), RELIABLE)
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1), on_clock_change=False),
            post_callback=self._guarded(self._on_time_jump))
        self.create_timer(s.input_timeout, self._guarded(self._on_watchdog), clock=self._wall)
        self._announce(0, FaultState())
        self.get_logger().info(
            f"fault estimator: pairing {config.pairing}, warm-up {config.warmup} s, CUSUM drift >= "
            f"{config.cusum_drift} N, threshold >= {config.cusum_threshold} N, announce delay "
            f"{config.announce_delay} s; /usv/fault_estimate: healthy")

    def _guarded(self, callback):
        return guarded(self.get_logger(), callback)

    # --- inputs -----------------------------------------------------------------------------------
    def _on_odom(self, raw: bytes) -> None:
        self._last_odom_wall = self._wall.now().nanoseconds
        odom = read_odometry(raw)  # raw: the fields read from the bytes (usv_common.odometry_cdr)
        if odom.frame_id not in ("", MAP_FRAME) or odom.child_frame_id not in ("", BASE_FRAME):
            self._handle(self.core.odometry_refused(
                odom.stamp_ns, f"frames '{odom.frame_id}' / '{odom.child_frame_id}' are not '{MAP_FRAME}' / "
                               f"'{BASE_FRAME}' (the twist must be the body velocities)"))
            return
        self._handle(self.core.on_odometry(odom.stamp_ns, (odom.u, odom.v, odom.r)))

    def _on_command(self, msg: ThrusterCommand) -> None:
        self._last_command_wall = self._wall.now().nanoseconds
        self._handle(self.core.on_command(time_to_ns(msg.header.stamp), (msg.left, msg.right)))

    def _on_time_jump(self, jump) -> None:
        self.get_logger().warning(
            f"sim time jumped back by {-jump.delta.nanoseconds * 1e-9:.3f} s: a new run, the estimator "
            "starts over (calibration, segments) and announces healthy")
        self.core.reset()
        self._announce(0, FaultState())

    def _on_watchdog(self) -> None:
        """No odometry (or no command while odometry comes) for input_timeout wall seconds."""
        now, timeout = self._wall.now().nanoseconds, self.settings.input_timeout
        missing = []
        if self._last_odom_wall is not None and (now - self._last_odom_wall) * 1e-9 > timeout:
            missing.append(f"no /usv/odom for {(now - self._last_odom_wall) * 1e-9:.1f} s")
        elif self._last_odom_wall is not None and (self._last_command_wall is None or
                                                   (now - self._last_command_wall) * 1e-9 > timeout):
            since = "ever" if self._last_command_wall is None else \
                f"{(now - self._last_command_wall) * 1e-9:.1f} s"
            missing.append(f"no /usv/thrust_cmd for {since} while odometry comes")
        if missing:
            step = EstimatorStep(t_ns=self.get_clock().now().nanoseconds, processed=False,
                                 reason=f"{missing[0]} (input_timeout {timeout} s): no decisions, estimate held",
                                 estimate=self.core.estimate)
            self._handle([step])

    # --- outputs ----------------------------------------------------------------------------------
    def _handle(self, steps: list[EstimatorStep]) -> None:
        for step in steps:
            if step.announcement is not None:   # before the status: a lock-step plant waiting for
                self._announce(*step.announcement)  # the status then steps on after the announcement
            self._status_pub.publish(status_message(step))
            if not step.processed:
                self._warn(step.reason)
            elif step.reason:
                self.get_logger().info(f"t = {step.t:.2f} s: {step.reason}")

    def _warn(self, reason: str) -> None:
        """Log a refusal; the same kind (the reason without its numbers) at most every 2 s."""
        kind, now = re.sub(r"[-+.0-9e]+", "#", reason), self._wall.now().nanoseconds
        if now - self._warned.get(kind, -WARNING_PERIOD_NS) >= WARNING_PERIOD_NS:
            self._warned[kind] = now
            self.get_logger().warning(reason)

    def _announce(self, activation_ns: int, state: FaultState) -> None:
        msg = fault_status_message(activation_ns, state)
        self._estimate_pub.publish(msg)
        self.published.append(msg)
        if activation_ns:
            self.get_logger().info(f"/usv/fault_estimate: {state.describe()} from t = {activation_ns * 1e-9:.2f} s")


def main(args=None):
    return run_node(lambda: FaultEstimatorNode(), NAME, args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
