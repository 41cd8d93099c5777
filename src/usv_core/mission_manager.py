"""The mission manager: holds the goal, asks for the first plan, and replans for the vessel it has
become - on a fault change or when the vessel leaves the corridor - handing each plan to the
controller with a switch time (ROS-free; the mission_manager node and the core loop drive it).

    manager = MissionManager(MissionConfig(goal=(1000.0, 1250.0)), vessel)
    actions = manager.on_odometry(t_ns, state)      # -> [Request(...)] for the first plan
    actions = manager.on_plan_result(outcome)       # -> [Publish(reference)]
    actions = manager.on_faults(activation_ns, faults)   # a change -> [Announce(switch_ns)]
    actions = manager.on_status(t_ns, cross_track, goal_reached)

Step semantics (the same in the graph and the core loop). A trigger has a time t_trig: a fault
announcement's activation time (its FaultStatus stamp), or the control step whose status shows
the vessel outside the corridor (|e_ct| > corridor, hull.safety_margin by default). The new
reference takes effect at t_s = t_trig + replan_delay (the planning latency budget), announced at
once (Announce, /usv/reference_switch) so that the controller waits at t_s for it if planning takes
longer. The plan starts from the first odometry at or after t_trig - position, yaw, surge speed
(clipped to [0, v_max]) and yaw rate - to the same goal, for the faults in force at t_trig; the
vessel keeps tracking the old plan until t_s. Triggers are planned one at a time in order (a
trigger while planning waits; the planner is never asked twice at once).

A plan that fails (no feasible path for the degraded vessel, a planner error or no answer) is
reported with its code, and the vessel is told to stop: from t_s on it tracks a stop reference -
`stop_distance` m straight ahead of its pose at t_s, where the controller's speed profile brings it
to rest and holds it - never the old plan. The first plan takes effect at once (switch time 0).
"""
from __future__ import annotations

import dataclasses
import enum
import math
import time

import numpy as np

from usv_core.control.reference import planned_top_speed
from usv_core.dynamics import odometry_view
from usv_core.errors import UsvError
from usv_core.faults import FaultState, FaultTimeline
from usv_core.params import check_params, param
from usv_core.planning.kinodynamic_model import KinodynamicLimits
from usv_core.planning.request import PlanRequest
from usv_core.vessel import VesselConfig


class MissionError(UsvError, ValueError):
    """An invalid mission manager configuration; the message names the parameter."""


class MissionState(enum.IntEnum):
    """Equal to usv_interfaces/MissionStatus's states."""

    WAITING = 0
    PLANNING = 1
    TRACKING = 2
    REPLANNING = 3
    STOPPED = 4
    GOAL_REACHED = 5


class MissionErrorCode(enum.IntEnum):
    """Equal to usv_interfaces/MissionStatus's error codes."""

    OK = 0
    PLAN_FAILED = 1
    PLANNER_UNAVAILABLE = 2
    FAULT_REJECTED = 3
    ODOMETRY_REJECTED = 4


@dataclasses.dataclass(frozen=True)
class MissionConfig:
    goal: tuple[float, ...] = param((0.0, 0.0), "Goal position [x, y] in map", unit="m", length=2)
    goal_radius: float = param(10.0, "Goal region radius of every request", unit="m", lo=0.01, hi=1e4)
    planner: str = param("", "Planner to ask for ('' = the planner's default)",
                         choices=("", "kino_rrt_star_smart", "kino_rrt_star", "rrt_star_smart", "rrt_star"))
    max_iterations: int = param(5000, "Samples K of every request (0 = the planner's default)", lo=0,
                                hi=10_000_000)
    time_limit: float = param(0.0, "Planning time limit of every request (0 = the planner's default)",
                              unit="s", lo=0.0, hi=3600.0)
    seed: int = param(7, "Planner seed of every request (0 = the planner's default)", lo=0, hi=2**32 - 1)
    replan: bool = param(True, "Replan on a fault change and on leaving the corridor (false: the first "
                         "plan only)")
    replan_on_corridor_exit: bool = param(True, "Also replan when |cross-track error| exceeds the corridor")
    corridor: float = param(0.0, "Corridor half-width around the path (0 = the vessel's "
                            "hull.safety_margin)", unit="m", lo=0.0, hi=1e3)
    min_replan_interval: float = param(10.0, "A corridor exit within this sim time after the last switch "
                                       "does not trigger another plan", unit="s", lo=0.0, hi=1e5)
    replan_delay: float = param(1.0, "Sim time from a trigger to its new reference taking effect (the "
                                "planning latency budget; at least one control period)", unit="s",
                                lo=0.01, hi=600.0)
    stop_distance: float = param(2.0, "Length of the stop reference straight ahead, at whose end the "
                                 "vessel stops and holds station", unit="m", lo=0.1, hi=1e3)

    def validate(self) -> "MissionConfig":
        check_params(self, MissionError)
        return self


@dataclasses.dataclass(frozen=True)
class MissionReference:
    """A reference for the controller: points (n, 2) m planned at `times` (n,) s (rounded to the
    nanosecond, as pose stamps carry them), tracked from `switch_ns` (0 = at once)."""

    switch_ns: int
    points: np.ndarray
    times: np.ndarray
    reason: str
    stop: bool = False

    @property
    def max_speed(self) -> float:
        return planned_top_speed(self.points, self.times)


@dataclasses.dataclass(frozen=True)
class PlanOutcome:
    """A planner's answer as the manager needs it (from a PlanPath response or a core plan)."""

    ok: bool
    code: int                  # PlanPath error code (0 = success; -1: not from the service)
    status: str                # the planner's status name or the error's
    message: str
    points: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    times: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))     # s, planned
    speeds: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))    # m/s, planned
    yaw_rates: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))  # rad/s, planned
    limits: KinodynamicLimits | None = None
    planning_time: float = 0.0  # s, wall
    unavailable: bool = False   # the planner did not come up / answer in time
    path_length: float = math.nan  # m


@dataclasses.dataclass(frozen=True)
class Announce:
    """Publish a ReferenceSwitch for `switch_ns`."""
    switch_ns: int
    reason: str


@dataclasses.dataclass(frozen=True)
class Request:
    """Ask the planner (one request at a time)."""
    request: PlanRequest


@dataclasses.dataclass(frozen=True)
class Publish:
    """Publish the reference (/usv/reference_path stamped with its switch time)."""
    reference: MissionReference


@dataclasses.dataclass
class _Trigger:
    reason: str
    t_ns: int | None            # trigger time (None: the next odometry)
    switch_ns: int | None       # when its reference takes effect (0: at once)
    faults: FaultState
    known_wall: float           # time.monotonic() when the trigger became known
    start: tuple[int, np.ndarray] | None = None   # the odometry it plans from


@dataclasses.dataclass(frozen=True)
class MissionStatusData:
    state: MissionState
    error: MissionErrorCode
    plan_error_code: int
    message: str
    faults: str
    trigger: str
    plans: int
    failed_plans: int
    switch_time: float          # s
    planning_time: float        # s wall
    latency: float              # s wall
    limits: KinodynamicLimits | None
    stamp_ns: int


class MissionManager:
    """See the module docstring."""

    def __init__(self, config: MissionConfig, vessel: VesselConfig):
        self.config = config.validate()
        self.vessel = vessel
        self.corridor = config.corridor or vessel.hull.safety_margin   # m
        self._delay_ns = int(round(config.replan_delay * 1e9))
        self._interval_ns = int(round(config.min_replan_interval * 1e9))
        self._timeline = FaultTimeline()
        self._triggers: list[_Trigger] = []
        self._in_flight: _Trigger | None = None
        self._stops: list[tuple[int, str]] = []   # (switch ns, reason): stop references to build
        self._last_odom: tuple[int, np.ndarray] | None = None
        self._inside = True
        self._last_switch_ns = 0
        self._expected = FaultState()         # the faults the latest trigger (or plan) is for
        self.state = MissionState.WAITING
        self.error = MissionErrorCode.OK
        self.plan_error_code = 0
        self.message = "waiting for the first odometry"
        self.planned_for: FaultState | None = None
        self.trigger = ""
        self.plans = 0
        self.failed_plans = 0
        self.switch_ns = 0
        self.planning_time = math.nan
        self.latency = math.nan
        self.limits: KinodynamicLimits | None = None
        self._started = False

    # --- inputs --------------------------------------------------------------------------------------
    def on_odometry(self, t_ns: int, state) -> list:
        """The vessel's state [x, y, psi, u, v, r] at sim time t_ns."""
        state = np.asarray(state, dtype=float)
        self._last_odom = (int(t_ns), state)
        actions: list = []
        if not self._started:
            self._started = True
            self._expected = self._faults_at(t_ns)
            self._triggers.append(_Trigger("start", t_ns, 0, self._expected, time.monotonic()))
            for activation_ns, faults in self._timeline.pending:     # announced before the start
                if activation_ns > t_ns:
                    actions += self._fault_change(activation_ns, faults)
        for trig in self._triggers:
            if trig.start is None and (trig.t_ns is None or t_ns >= trig.t_ns):
                trig.start = (int(t_ns), state)
                if trig.switch_ns is None:
                    trig.switch_ns = int(t_ns) + self._delay_ns
                    actions.append(Announce(trig.switch_ns, trig.reason))
        actions += self._build_stops()
        return actions + self._next_request()

    def on_faults(self, activation_ns: int, faults: FaultState) -> list:
        """A fault announcement (validated: a refused message goes to `on_rejected`), acting from
        activation_ns (0: from the next step). A change of the vessel's condition triggers a plan."""
        self._timeline.announce(int(activation_ns), faults)
        if not self._started:
            return []
        return self._fault_change(int(activation_ns), faults) + self._next_request()

    def _fault_change(self, activation_ns: int, faults: FaultState) -> list:
        if faults == self._expected or not self.config.replan or self.state is MissionState.GOAL_REACHED:
            return []
        self._expected = faults
        t = activation_ns if activation_ns > 0 else None
        trig = _Trigger("fault change", t, None if t is None else t + self._delay_ns, faults, time.monotonic())
        self._triggers.append(trig)
        if t is None:
            return []
        if self._last_odom is not None and self._last_odom[0] >= t:
            trig.start = self._last_odom
        return [Announce(trig.switch_ns, trig.reason)]

    def on_status(self, t_ns: int, cross_track: float, goal_reached: bool) -> list:
        """The controller's status of the step at t_ns: the goal, or a corridor exit."""
        if goal_reached and self.state is MissionState.TRACKING and not self._triggers and self._in_flight is None:
            self.state = MissionState.GOAL_REACHED
            self.message = f"goal reached at t = {t_ns * 1e-9:.1f} s"
            return []
        outside = math.isfinite(cross_track) and abs(cross_track) > self.corridor
        exited, self._inside = outside and self._inside, not outside
        if not (exited and self.config.replan and self.config.replan_on_corridor_exit
                and self.state is MissionState.TRACKING and not self._triggers and self._in_flight is None
                and t_ns >= self._last_switch_ns + self._interval_ns):
            return []
        trig = _Trigger("corridor exit", int(t_ns), int(t_ns) + self._delay_ns, self._faults_at(t_ns),
                        time.monotonic())
        if self._last_odom is not None and self._last_odom[0] >= t_ns:
            trig.start = self._last_odom
        self._triggers.append(trig)
        self.message = f"left the {self.corridor:g} m corridor at t = {t_ns * 1e-9:.1f} s (|e_ct| = {abs(cross_track):.2f} m)"
        return [Announce(trig.switch_ns, trig.reason)] + self._next_request()

    def on_rejected(self, code: MissionErrorCode, message: str) -> None:
        """An input refused before it reached the manager (a fault or odometry message)."""
        self.error, self.message = code, message

    def on_plan_result(self, outcome: PlanOutcome) -> list:
        """The planner's answer to the request in flight."""
        trig, self._in_flight = self._in_flight, None
        if trig is None:
            return []
        self.planning_time = outcome.planning_time
        self.planned_for, self.trigger = trig.faults, trig.reason
        self.switch_ns = trig.switch_ns
        self._last_switch_ns = trig.switch_ns
        self._inside = True
        actions: list = []
        if outcome.ok:
            keep = _after_lead_in(outcome)
            ref = MissionReference(trig.switch_ns, outcome.points[keep], _ns_rounded(outcome.times[keep]), trig.reason)
            self.plans += 1
            self.limits = outcome.limits
            self.state, self.error, self.plan_error_code = MissionState.TRACKING, MissionErrorCode.OK, 0
            self.message = (f"tracking the plan for {trig.faults.describe()} ({trig.reason}) from t = "
                            f"{trig.switch_ns * 1e-9:.1f} s")
            actions.append(Publish(ref))
        else:
            self.failed_plans += 1
            self.error = MissionErrorCode.PLANNER_UNAVAILABLE if outcome.unavailable else MissionErrorCode.PLAN_FAILED
            self.plan_error_code = outcome.code
            self.state = MissionState.STOPPED
            self.message = (f"{trig.reason}: no plan for {trig.faults.describe()} ({outcome.status}: "
                            f"{outcome.message}); stopping")
            self._stops.append((trig.switch_ns, f"{trig.reason}: plan failed, stop"))
            actions += self._build_stops()
        self.latency = time.monotonic() - trig.known_wall
        return actions + self._next_request()

    # --- what the node publishes -----------------------------------------------------------------------
    def status(self) -> MissionStatusData:
        faults = self.planned_for.describe() if self.planned_for is not None else ""
        return MissionStatusData(self.state, self.error, self.plan_error_code, self.message, faults, self.trigger,
                                 self.plans, self.failed_plans, self.switch_ns * 1e-9, self.planning_time,
                                 self.latency, self.limits, self._last_odom[0] if self._last_odom else 0)

    @property
    def busy(self) -> bool:
        """A request is with the planner."""
        return self._in_flight is not None

    # --- internals ------------------------------------------------------------------------------------
    def _faults_at(self, t_ns: int) -> FaultState:
        """The announced faults in force at t_ns (healthy before any)."""
        due = [s for a, s in self._timeline.pending if a <= t_ns]
        return due[-1] if due else FaultState()

    def _next_request(self) -> list:
        if self._in_flight is not None or not self._triggers or self._triggers[0].start is None:
            return []
        trig = self._in_flight = self._triggers.pop(0)
        self.state = MissionState.PLANNING if trig.reason == "start" else MissionState.REPLANNING
        self.message = f"planning for {trig.faults.describe()} ({trig.reason})"
        t_ns, x = trig.start
        c = self.config
        speed = min(max(float(x[3]), 0.0), self.vessel.planning.v_max)
        request = PlanRequest(start=(float(x[0]), float(x[1]), float(x[2])), goal=(float(c.goal[0]), float(c.goal[1])),
                              start_speed=speed, start_yaw_rate=float(x[5]), goal_radius=c.goal_radius,
                              planner=c.planner, max_iterations=c.max_iterations, time_limit=c.time_limit,
                              seed=c.seed, faults=trig.faults)
        return [Request(request)]

    def _build_stops(self) -> list:
        """Stop references whose switch time the odometry has reached, from the pose there."""
        if self._last_odom is None:
            return []
        t_ns, x = self._last_odom
        out, rest = [], []
        for switch_ns, reason in self._stops:
            if t_ns >= switch_ns:
                d = self.config.stop_distance
                pts = np.array([[x[0], x[1]], [x[0] + d * math.cos(x[2]), x[1] + d * math.sin(x[2])]])
                out.append(Publish(MissionReference(switch_ns, pts, np.zeros(2), reason, stop=True)))
            else:
                rest.append((switch_ns, reason))
        self._stops = rest
        return out


def _after_lead_in(outcome: PlanOutcome) -> np.ndarray:
    """Indices of the poses from the first one within the plan's v_max on (a start faster than a
    degraded vessel's v_max is braked in the plan's lead-in; the controller gets the plan from there,
    so that its top speed is what the vessel can sustain)."""
    n = len(outcome.points)
    if outcome.limits is None or n == 0 or len(outcome.speeds) != n:
        return np.arange(n)
    within = np.flatnonzero(outcome.speeds <= outcome.limits.v_max + 1e-9)
    first = int(within[0]) if len(within) else 0
    return np.arange(first, n) if n - first >= 2 else np.arange(n)


def _ns_rounded(times) -> np.ndarray:
    """Times (s) as pose stamps carry them: rounded to the nanosecond."""
    return np.array([int(round(float(t) * 1e9)) * 1e-9 for t in times])


class LoopMission:
    """The mission manager in the core loop (usv_core.control.closed_loop), with the planner a
    function `plan(PlanRequest) -> PlanOutcome`: the graph's step semantics, planning taking no
    sim time (in the graph the controller waits at a switch for the path)."""

    def __init__(self, manager: MissionManager, plan):
        self.manager = manager
        self.plan = plan
        self.references: list[MissionReference] = []    # published, in order
        self.announcements: list[Announce] = []
        self._queued: list[MissionReference] = []

    def _run(self, actions: list) -> None:
        while actions:
            action = actions.pop(0)
            if isinstance(action, Request):
                actions += self.manager.on_plan_result(self.plan(action.request))
            elif isinstance(action, Publish):
                self.references.append(action.reference)
                self._queued.append(action.reference)
            elif isinstance(action, Announce):
                self.announcements.append(action)

    def before_step(self, t_ns: int, state):
        """Feed the odometry of t_ns; the reference due at this step, or None (no change)."""
        self._run(self.manager.on_odometry(t_ns, odometry_view(state)))
        due = [r for r in self._queued if r.switch_ns <= t_ns]
        if not due:
            return None
        self._queued = [r for r in self._queued if r.switch_ns > t_ns]
        return due[-1]

    def after_step(self, t_ns: int, cross_track: float, goal_reached: bool) -> None:
        self._run(self.manager.on_status(t_ns, cross_track, goal_reached))

    def on_faults(self, activation_ns: int, faults: FaultState) -> None:
        self._run(self.manager.on_faults(activation_ns, faults))
