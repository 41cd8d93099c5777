"""mission_manager: holds the goal, asks /plan_path for the first plan, replans for the degraded
vessel on a fault change or when the vessel leaves the corridor, and hands every plan to the
controller. The logic and its step semantics are usv_core.mission_manager's; this node converts
messages and runs the /plan_path client.

* Inputs: /usv/odom, /usv/fault (FaultStatus, latched; remap it to /usv/fault_estimate for the
  estimated faults), /controller/status (cross-track error, goal reached).
* Outputs: /usv/reference_path (nav_msgs/Path, latched; header.stamp = the sim time from which it
  is tracked, 0 = at once; pose stamps = planned times), /usv/reference_switch (ReferenceSwitch:
  a replan's switch time, announced when it is decided), /mission_manager/status (MissionStatus,
  after every change and every `status_period`).
* /plan_path client: one request at a time; while the planner is not up, has no map or answers
  BUSY, the request is sent again every `retry_period` until `plan_timeout`, then the plan counts
  as failed (PLANNER_UNAVAILABLE). A failed plan is reported with its code and the vessel is told
  to stop (a stop reference at the switch time).
* Refused input - a fault message with an unknown thruster, kind or value, odometry in another
  frame or with a bad quaternion - is reported on the status (FAULT_REJECTED, ODOMETRY_REJECTED)
  and logged; the previous faults stay, nothing waits on it.
* The planner must not feed the controller as well: start it with
  `-r /usv/reference_path:=/planner/path` (scripts/run_scenario.sh does so when a scenario has a
  mission_manager section); this node reports another publisher on /usv/reference_path.
Errors become status codes in one place (`_execute` and the guarded callbacks).
"""
from __future__ import annotations

import dataclasses

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from usv_common.callbacks import guarded
from usv_common.fault_msgs import faults_of_message
from usv_common.geometry import (MAP_FRAME, MessageError, ns_to_time, odometry_state, seconds_to_time,
                                 time_to_ns, yaw_to_quaternion)
from usv_common.node_main import run_node
from usv_common.odometry_cdr import read_odometry
from usv_common.params import declare_config, vessel_config_param
from usv_common.planning_msgs import limits_message, limits_of_message
from usv_common.qos import LATCHED, RELIABLE
from usv_common.sampled_clock import SampledSimClock
from usv_core.faults import FaultError, FaultKind
from usv_core.mission_manager import (Announce, MissionConfig, MissionErrorCode, MissionManager, MissionReference,
                                      PlanOutcome, Publish, Request)
from usv_core.params import param
from usv_core.planning.request import PlanRequest
from usv_core.vessel import load_vessel_config
from usv_interfaces.msg import ControllerStatus, FaultStatus, MissionStatus, ReferenceSwitch, ThrusterFault
from usv_interfaces.srv import PlanPath

NAME = "mission_manager"
R = PlanPath.Response
#: Answers after which the same request is sent again (the planner is not ready yet).
RETRY_CODES = (R.BUSY, R.NO_MAP)


@dataclasses.dataclass(frozen=True)
class MissionNodeSettings:
    """The node's own parameters (the mission's are MissionConfig's)."""

    vessel_config: str = vessel_config_param("its hull safety margin (the default corridor) and v_max")
    plan_timeout: float = param(120.0, "Wall time a plan may take, retries included, before it counts "
                                "as failed (PLANNER_UNAVAILABLE)", unit="s", lo=0.1, hi=3600.0)
    retry_period: float = param(0.5, "Wall time between requests while /plan_path is down, has no map "
                                "or is BUSY", unit="s", lo=0.01, hi=60.0)
    status_period: float = param(1.0, "Wall time between /mission_manager/status messages without a "
                                 "change", unit="s", lo=0.05, hi=3600.0)


#: Everything the node declares: (config class, parameter-name prefix).
PARAMETERS = ((MissionConfig, ""), (MissionNodeSettings, ""))


class MissionManagerNode(Node):
    def __init__(self, **kwargs):
        super().__init__(NAME, **kwargs)
        # its stamps come from the messages it reads: no Python per /clock message (sampled_clock)
        self._sim_clock = SampledSimClock(self)
        config = declare_config(self, MissionConfig).validate()
        self.settings = s = declare_config(self, MissionNodeSettings)
        self.vessel = load_vessel_config(s.vessel_config or None)
        self.core = MissionManager(config, self.vessel)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._request = None        # [PlanRequest, PlanPath.Request, started wall ns, future or None, next try ns]
        self._path_pub = self.create_publisher(Path, "/usv/reference_path", LATCHED)
        self._switch_pub = self.create_publisher(ReferenceSwitch, "/usv/reference_switch", RELIABLE)
        self._status_pub = self.create_publisher(MissionStatus, "/mission_manager/status", RELIABLE)
        self._client = self.create_client(PlanPath, "/plan_path")
        self.create_subscription(Odometry, "/usv/odom", self._guarded(self._on_odom), RELIABLE, raw=True)
        self.create_subscription(FaultStatus, "/usv/fault", self._guarded(self._on_fault), LATCHED)
        self.create_subscription(ControllerStatus, "/controller/status", self._guarded(self._on_status), RELIABLE)
        self.create_timer(min(s.retry_period, s.status_period), self._guarded(self._on_tick), clock=self._wall)
        self._last_status_ns = 0
        self.get_logger().info(f"goal ({config.goal[0]:g}, {config.goal[1]:g}) m, radius {config.goal_radius:g} m; "
                               f"replanning {'on' if config.replan else 'off'}, corridor "
                               f"{self.core.corridor:g} m, replan_delay {config.replan_delay:g} s")

    def _guarded(self, callback):
        return guarded(self.get_logger(), callback)

    # --- inputs --------------------------------------------------------------------------------------
    def _on_odom(self, raw: bytes) -> None:
        odom = read_odometry(raw)  # raw: the fields read from the bytes (usv_common.odometry_cdr)
        try:
            state = odometry_state(odom)
        except MessageError as exc:
            self._refused(MissionErrorCode.ODOMETRY_REJECTED, f"odometry refused: {exc}")
            return
        if not np.all(np.isfinite(state)):
            self._refused(MissionErrorCode.ODOMETRY_REJECTED, f"odometry refused: not finite: {state.tolist()}")
            return
        self._execute(self.core.on_odometry(odom.stamp_ns, state))

    def _on_fault(self, msg: FaultStatus) -> None:
        try:
            faults = faults_of_message(msg, self.vessel.thrusters)
        except FaultError as exc:
            self._refused(MissionErrorCode.FAULT_REJECTED,
                          f"fault message rejected ({exc.field}): {exc}; keeping the previous faults")
            return
        self.get_logger().info(f"faults from t = {time_to_ns(msg.header.stamp) * 1e-9:.2f} s: {faults.describe()}")
        self._execute(self.core.on_faults(time_to_ns(msg.header.stamp), faults))

    def _on_status(self, msg: ControllerStatus) -> None:
        self._execute(self.core.on_status(time_to_ns(msg.header.stamp), msg.cross_track_error, msg.goal_reached))

    def _refused(self, code: MissionErrorCode, message: str) -> None:
        self.get_logger().error(message, throttle_duration_sec=2.0)
        self.core.on_rejected(code, message)
        self._publish_status()

    # --- the one place where the manager's actions become messages and calls ----------------------------
    def _execute(self, actions: list) -> None:
        for action in actions:
            if isinstance(action, Announce):
                msg = ReferenceSwitch(reason=action.reason)
                msg.header.stamp, msg.header.frame_id = ns_to_time(action.switch_ns), MAP_FRAME
                self._switch_pub.publish(msg)
                self.get_logger().info(f"{action.reason}: a new reference from t = {action.switch_ns * 1e-9:.2f} s")
            elif isinstance(action, Publish):
                self._path_pub.publish(path_message(action.reference))
                ref = action.reference
                self.get_logger().info(f"reference from t = {ref.switch_ns * 1e-9:.2f} s: "
                                       + ("stop" if ref.stop else f"{len(ref.points)} poses") + f" ({ref.reason})")
            elif isinstance(action, Request):
                self._request = [action.request, request_message(action.request), self._wall.now().nanoseconds,
                                 None, 0]
                self._send()
        if actions:
            self._publish_status()

    def _send(self) -> None:
        req = self._request
        now = self._wall.now().nanoseconds
        if not self._client.service_is_ready():
            req[4] = now + int(self.settings.retry_period * 1e9)
            return
        req[3] = self._client.call_async(req[1])
        req[3].add_done_callback(self._guarded(lambda future, sent=req: self._on_response(sent, future)))

    def _on_response(self, sent, future) -> None:
        if sent is not self._request:
            return                      # given up on (plan_timeout) before it came
        response = future.result()
        if response is None:
            outcome = PlanOutcome(False, R.UNKNOWN, "no response", "/plan_path returned no response", unavailable=True)
        elif response.error_code in RETRY_CODES:
            sent[3], sent[4] = None, self._wall.now().nanoseconds + int(self.settings.retry_period * 1e9)
            return
        else:
            outcome = outcome_of(response)
        self._request = None
        if not outcome.ok:
            self.get_logger().error(f"/plan_path failed (code {outcome.code}): {outcome.message}")
        self._execute(self.core.on_plan_result(outcome))

    def _on_tick(self) -> None:
        now = self._wall.now().nanoseconds
        req = self._request
        if req is not None:
            if now - req[2] > self.settings.plan_timeout * 1e9:
                self._request = None
                message = (f"/plan_path gave no plan within plan_timeout = {self.settings.plan_timeout:g} s "
                           f"({'no answer' if req[3] is not None else 'service down, no map or busy'})")
                self.get_logger().error(message)
                self._execute(self.core.on_plan_result(PlanOutcome(False, R.UNKNOWN, "unavailable", message,
                                                                   unavailable=True)))
            elif req[3] is None and now >= req[4]:
                self._send()
        if self.count_publishers("/usv/reference_path") > 1:
            self.get_logger().error("another node publishes /usv/reference_path: remap the planner's output "
                                    "(-r /usv/reference_path:=/planner/path)", throttle_duration_sec=10.0)
        if now - self._last_status_ns >= self.settings.status_period * 1e9:
            self._publish_status()

    def _publish_status(self) -> None:
        st = self.core.status()
        msg = MissionStatus(state=int(st.state), error_code=int(st.error), plan_error_code=max(int(st.plan_error_code), 0),
                            message=st.message, faults=st.faults, trigger=st.trigger, plans=st.plans,
                            failed_plans=st.failed_plans, switch_time=float(st.switch_time),
                            planning_time=float(st.planning_time), latency=float(st.latency))
        msg.header.stamp, msg.header.frame_id = ns_to_time(st.stamp_ns), MAP_FRAME
        if st.limits is not None:
            msg.limits = limits_message(st.limits)
        self._status_pub.publish(msg)
        self._last_status_ns = self._wall.now().nanoseconds

    def destroy_node(self) -> None:
        self._sim_clock.destroy()
        super().destroy_node()


# --- conversions -------------------------------------------------------------------------------------------
def request_message(req: PlanRequest) -> PlanPath.Request:
    msg = PlanPath.Request()
    msg.start.header.frame_id = msg.goal.header.frame_id = MAP_FRAME
    msg.start.pose.position.x, msg.start.pose.position.y = float(req.start[0]), float(req.start[1])
    msg.start.pose.orientation = yaw_to_quaternion(float(req.start[2]))
    msg.goal.pose.position.x, msg.goal.pose.position.y = float(req.goal[0]), float(req.goal[1])
    msg.goal.pose.orientation.w = 1.0
    msg.start_speed, msg.start_yaw_rate = float(req.start_speed), float(req.start_yaw_rate)
    msg.goal_radius, msg.planner = float(req.goal_radius), req.planner
    msg.max_iterations, msg.time_limit, msg.seed = int(req.max_iterations), float(req.time_limit), int(req.seed)
    for f in req.faults.faults:
        msg.faults.append(ThrusterFault(thruster=int(f.thruster), kind=int(f.kind), effectiveness=float(f.effectiveness),
                                        max_thrust=float(f.max_thrust) if f.kind is FaultKind.LIMITING else 0.0))
    return msg


def outcome_of(response: PlanPath.Response) -> PlanOutcome:
    ok = response.error_code == R.SUCCESS
    limits = limits_of_message(response.limits)
    poses = response.path.poses if ok else []
    return PlanOutcome(ok, int(response.error_code), code_name(response.error_code), response.error_msg,
                       np.array([(p.pose.position.x, p.pose.position.y) for p in poses]).reshape(-1, 2),
                       np.array([time_to_ns(p.header.stamp) * 1e-9 for p in poses]),
                       np.asarray(response.speeds, dtype=float) if ok else np.zeros(0),
                       np.asarray(response.yaw_rates, dtype=float) if ok else np.zeros(0), limits,
                       float(response.planning_time), path_length=float(response.path_length))


def code_name(code: int) -> str:
    return next((n for n in dir(R) if n.isupper() and getattr(R, n) == code), str(code))


def path_message(ref: MissionReference) -> Path:
    """The reference as /usv/reference_path: stamped with its switch time, poses at planned times,
    each heading to the next pose."""
    path = Path()
    path.header.frame_id = MAP_FRAME
    path.header.stamp = ns_to_time(int(ref.switch_ns))
    pts = np.asarray(ref.points)
    d = np.diff(pts, axis=0)
    yaw = np.arctan2(d[:, 1], d[:, 0]) if len(d) else np.zeros(0)
    yaw = np.append(yaw, yaw[-1] if len(yaw) else 0.0)
    for (x, y), t, psi in zip(pts, ref.times, yaw):
        ps = PoseStamped()
        ps.header.frame_id = MAP_FRAME
        ps.header.stamp = seconds_to_time(float(t))
        ps.pose.position.x, ps.pose.position.y = float(x), float(y)
        ps.pose.orientation = yaw_to_quaternion(float(psi))
        path.poses.append(ps)
    return path


def main(args=None):
    return run_node(MissionManagerNode, NAME, args)


if __name__ == "__main__":
    raise SystemExit(main())
