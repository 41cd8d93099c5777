"""The fault estimator: thruster faults detected, isolated and estimated from odometry and the
commanded thrust only (usv_core.fault_estimation; the fault_estimator node and the core loop).

    est = FaultEstimator(vessel, FaultEstimatorConfig())
    steps = est.on_odometry(t_ns, [u, v, r])      # each /usv/odom
    steps = est.on_command(t_ns, [T_l, T_r])      # each /usv/thrust_cmd
    for s in steps: s.announcement                # (activation ns, FaultState) for /usv/fault_estimate

Inputs: each odometry (sim time stamp, body velocities) and each command is paired by stamp into
transitions, as the lock-step protocol makes them: the command stamped t0 acts over [t0, t1],
t1 the next odometry stamp (`pairing: stamp`; `latest` takes the latest command stamped at or
before t0, for real-time timing, where the plant's command is the latest it has). An input that
is not finite or not plausible, a stamp going back, a gap longer than `max_transition_dt`, or a
period whose command never came makes no transition: its step says why, the estimate is held.

Each transition: the residual on the nominal model and its calibration (`residual`), each
thruster's delivered thrust, its CUSUM, segment, decision and estimate (`monitor`). For
`warmup` s after the first transition the estimator only calibrates. The calibration learns while
every thruster is believed healthy and neither CUSUM suspects a change, and is frozen otherwise.

Announcements. The decision after the transition ending at t1 is announced for t1 +
`announce_delay` (the FaultStatus stamp: the injector's convention, usv_core.faults.FaultTimeline).
The default, 0, applies it from the step of t1 itself - the earliest possible, one control period
after the first faulty transition began. The core loop does so directly; a lock-step graph does so
deterministically because its controller waits for the estimator's status of t1 before answering
that odometry (the controller's `wait_for_estimator`, set with `--fault-source estimated`). Without
that wait an announcement reaches the controller after it has answered t1, is applied at once and
logged as not reproducible; a delay of one period (0.1 s) makes it reach the controller in time
without the wait, at the price of the same delay in detection. Values are announced on a grid
(`effectiveness_resolution`, `max_thrust_resolution`), again when the estimate moves by a grid step, and at most once per `min_announce_interval` s of
sim time (one period by default: the controller takes each announcement from its depth-1 latched
queue before the next step's odometry, so none is overwritten unread).

Kept apart from the controller's RBF network: the estimator has its own model (the nominal model
and its own calibration, frozen while a fault is suspected) and never sees the network, whose
output is the controller's; the controller trains its network on the thrust the estimate says was
delivered (lam_hat .* T), so what the network learns is the model's error, not the fault.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_core.errors import ConfigError
from usv_core.fault_estimation.monitor import MIN_CAP, MonitorStep, ThrusterMonitor
from usv_core.fault_estimation.residual import (Calibration, generalised_force, regressors, thrust_force,
                                                thruster_deficits)
from usv_core.faults import FaultKind, FaultState, Thruster, ThrusterFault
from usv_core.limits import MAX_SPEED, MAX_YAW_RATE
from usv_core.params import check_params, param
from usv_core.vessel import VesselConfig

PAIRINGS = ("stamp", "latest")
_VELOCITY_LIMITS = (MAX_SPEED, MAX_SPEED, MAX_YAW_RATE)


@dataclasses.dataclass(frozen=True)
class FaultEstimatorConfig:
    """The fault estimator's parameters (the fault_estimator node's and the core loop's)."""

    pairing: str = param("stamp", "stamp: the command stamped t0 acts over [t0, t1] (lock-step); latest: the "
                         "latest command stamped at or before t0 (real-time timing)", choices=PAIRINGS)
    max_command_age: float = param(1.0, "pairing latest: a command older than this at t0 is not in force",
                                   unit="s", lo=1e-3, hi=60.0)
    max_transition_dt: float = param(0.5, "Longest odometry interval taken as one transition (a longer gap "
                                     "is skipped)", unit="s", lo=1e-3, hi=10.0)
    warmup: float = param(20.0, "Sim time after the first transition during which the estimator only "
                          "calibrates (no decisions)", unit="s", lo=0.0, hi=3600.0)
    calibration_memory: float = param(200.0, "Memory of the calibration's exponentially weighted least "
                                      "squares", unit="s", lo=1.0, hi=1e6)
    calibration_ridge: float = param(1e-3, "Ridge of the calibration towards the nominal model (in "
                                     "regressor units squared)", lo=0.0, hi=1e6)
    surge_frequencies: tuple[float, ...] = param(
        (0.5, 1.0, 1.5), "Disturbance frequencies the surge calibration fits (the paper's disturbance; [] "
        "for none)", unit="rad/s")
    yaw_frequencies: tuple[float, ...] = param(
        (0.8, 1.4), "Disturbance frequencies the yaw calibration fits ([] for none)", unit="rad/s")
    noise_memory: float = param(30.0, "Memory of the residual noise level sigma (healthy, calibrating)",
                                unit="s", lo=0.1, hi=1e5)
    noise_floor: float = param(0.2, "Least residual noise level assumed", unit="N", lo=1e-3, hi=100.0)
    cusum_drift: float = param(1.0, "Least CUSUM drift nu: the smallest thrust change detected", unit="N",
                               lo=0.0, hi=100.0)
    cusum_threshold: float = param(4.0, "Least CUSUM threshold h", unit="N", lo=1e-3, hi=1000.0)
    noise_factor: float = param(4.0, "nu = max(cusum_drift, noise_factor sigma), h = max(cusum_threshold, "
                                "2 noise_factor sigma)", lo=0.0, hi=100.0)
    significance: float = param(10.0, "A change is a fault if the best fault model beats 'healthy' by this "
                                "(sum of squares in sigma^2)", lo=0.0, hi=1e6)
    kind_margin: float = param(10.0, "The fault kind switches when the other kind fits better by this "
                               "(sigma^2)", lo=0.0, hi=1e6)
    window: float = param(60.0, "Samples of a segment the decision and estimate use (the latest)",
                          unit="s", lo=1.0, hi=3600.0)
    announce_delay: float = param(0.0, "Sim time from a decision to the time it is announced for (the "
                                  "FaultStatus stamp): 0 = from the step of the odometry it was decided on "
                                  "(a lock-step controller then waits for it: its wait_for_estimator)",
                                  unit="s", lo=0.0, hi=60.0)
    min_announce_interval: float = param(0.1, "Least sim time between two announcements", unit="s",
                                         lo=0.0, hi=60.0)
    effectiveness_resolution: float = param(0.01, "Grid of the announced lambda", lo=1e-4, hi=0.5)
    max_thrust_resolution: float = param(0.5, "Grid of the announced T_max", unit="N", lo=1e-3, hi=50.0)

    def validate(self) -> "FaultEstimatorConfig":
        check_params(self, ConfigError)
        for name in ("surge_frequencies", "yaw_frequencies"):
            bad = [w for w in getattr(self, name) if not 0.0 < w <= 100.0]
            if bad:
                raise ConfigError(f"{name} must be in (0, 100] rad/s, got {bad}")
        return self


@dataclasses.dataclass(frozen=True)
class EstimatorStep:
    """What one input did (one status message)."""

    t_ns: int                       # sim time of the transition's end (a refused input: its own stamp)
    processed: bool                 # False: no transition on this input (`reason` says why)
    reason: str                     # why not processed; else "" or the decision's change
    detecting: bool = False         # past the warm-up: decisions made
    calibrating: bool = False       # this transition was learned by the calibration
    residual: np.ndarray = dataclasses.field(default_factory=lambda: np.full(2, math.nan))  # N, N m (calibrated)
    noise: np.ndarray = dataclasses.field(default_factory=lambda: np.full(2, math.nan))     # N, sigma per thruster
    thrusters: tuple[MonitorStep, MonitorStep] | None = None    # left, right
    estimate: FaultState = FaultState()                        # the decision after this input
    announcement: tuple[int, FaultState] | None = None          # (activation ns, faults) to announce

    @property
    def t(self) -> float:
        return self.t_ns * 1e-9


class FaultEstimator:
    """See the module docstring."""

    def __init__(self, vessel: VesselConfig, config: FaultEstimatorConfig = FaultEstimatorConfig()):
        self.config = config.validate()
        self.vessel = vessel
        self.reset()

    def reset(self) -> None:
        """Start over (a new run): nothing calibrated, healthy announced."""
        c, th = self.config, self.vessel.thrusters
        self.calibration = Calibration(5 + 2 * len(c.surge_frequencies), 5 + 2 * len(c.yaw_frequencies),
                                       c.calibration_memory, c.calibration_ridge)
        self.monitors = (ThrusterMonitor(c, th.max_thrust), ThrusterMonitor(c, th.max_thrust))
        self.noise_var = np.zeros(2)
        self.announced = FaultState()
        self._announced_at: float | None = None
        self._odom = None            # (t_ns, nu) of the last accepted odometry
        self._pending = None         # (t0_ns, nu0, t1_ns, nu1) waiting for the command of t0
        self._commands: dict[int, np.ndarray] = {}
        self._t_first: float | None = None
        self.transitions = 0

    @property
    def estimate(self) -> FaultState:
        """The current decision (not yet rounded to the announcement grid)."""
        state = FaultState()
        for thruster, m in zip(Thruster, self.monitors):
            if m.model.kind is not FaultKind.NONE:
                state = state.with_fault(_fault(thruster, m.model.kind, m.model.value))
        return state

    # --- inputs: pairing by stamp -------------------------------------------------------------------
    def on_odometry(self, t_ns: int, velocities) -> list[EstimatorStep]:
        """An odometry at sim time t_ns: [u, v, r] (m/s, m/s, rad/s, base_link)."""
        t = t_ns * 1e-9
        nu = np.asarray(velocities, dtype=float).reshape(-1)
        problem = _velocity_problem(nu)
        if problem:
            return self.odometry_refused(t_ns, problem)
        if self._odom is not None and t_ns == self._odom[0]:
            return []                # republished (the plant does until the first command)
        if self._odom is not None and t_ns < self._odom[0]:
            return [self._refused(t_ns, f"odometry stamp {t:.3f} s goes back (last {self._odom[0] * 1e-9:.3f} s): "
                                     "ignored")]
        steps = []
        if self._pending is not None:
            steps.append(self._no_command())
        previous, self._odom = self._odom, (t_ns, nu)
        if previous is None:
            return steps
        dt = (t_ns - previous[0]) * 1e-9
        if dt > self.config.max_transition_dt:
            return steps + [self._refused(t_ns, f"gap of {dt:.3f} s since the odometry of {previous[0] * 1e-9:.3f} s "
                                             f"(max_transition_dt {self.config.max_transition_dt} s): no decision")]
        command = self._command_for(previous[0])
        if command is None:
            if self.config.pairing == "stamp":
                self._pending = (previous[0], previous[1], t_ns, nu)
                return steps
            return steps + [self._refused(t_ns, f"no /usv/thrust_cmd in force at t = {previous[0] * 1e-9:.3f} s "
                                             f"(none within max_command_age {self.config.max_command_age} s)")]
        return steps + [self._transition(previous[0], previous[1], command, t_ns, nu)]

    def odometry_refused(self, t_ns: int, problem: str) -> list[EstimatorStep]:
        """An odometry at t_ns that cannot be used (`problem`): no transition across it."""
        self._odom = None
        return [self._refused(t_ns, f"odometry at t = {t_ns * 1e-9:.3f} s refused: {problem}")]

    def on_command(self, t_ns: int, thrust) -> list[EstimatorStep]:
        """A commanded thrust [T_l, T_r] (N) stamped t_ns (the odometry it answers, in lock-step)."""
        t = t_ns * 1e-9
        cmd = np.asarray(thrust, dtype=float).reshape(-1)
        if cmd.shape != (2,) or not np.all(np.isfinite(cmd)):
            return [self._refused(t_ns, f"/usv/thrust_cmd at t = {t:.3f} s refused: not two finite thrusts "
                                     f"{cmd.tolist()}")]
        if t_ns in self._commands:
            return []                # the answer to a republished odometry
        newest = max(self._commands, default=None)
        if self.config.pairing == "latest" and newest is not None and t_ns < newest:
            return [self._refused(t_ns, f"/usv/thrust_cmd stamp {t:.3f} s goes back (last {newest * 1e-9:.3f} s): ignored")]
        if self.config.pairing == "stamp" and self._odom is not None and t_ns < self._odom[0] \
                and not (self._pending is not None and self._pending[0] == t_ns):
            return [self._refused(t_ns, f"stale /usv/thrust_cmd stamped {t:.3f} s (the odometry of "
                                     f"{self._odom[0] * 1e-9:.3f} s is already in): ignored")]
        self._commands[t_ns] = cmd
        horizon = t_ns - int(round((self.config.max_command_age + self.config.max_transition_dt) * 1e9))
        for stamp in [s for s in self._commands if s < horizon]:
            del self._commands[stamp]
        if self._pending is None:
            return []
        if self._pending[0] == t_ns:
            t0, nu0, t1, nu1 = self._pending
            self._pending = None
            return [self._transition(t0, nu0, cmd, t1, nu1)]
        return [self._no_command()]   # commands come in order: the one of the pending t0 never will

    def _no_command(self) -> EstimatorStep:
        """The pending transition's command never came: no decision on it."""
        t0, _, t1, _ = self._pending
        self._pending = None
        return self._refused(t1, f"no /usv/thrust_cmd for t = {t0 * 1e-9:.3f} s: no decision on "
                                 f"[{t0 * 1e-9:.3f}, {t1 * 1e-9:.3f}] s")

    def _command_for(self, t0_ns: int) -> np.ndarray | None:
        if self.config.pairing == "stamp":
            return self._commands.get(t0_ns)
        oldest = t0_ns - int(round(self.config.max_command_age * 1e9))
        stamps = [s for s in self._commands if oldest <= s <= t0_ns]
        return self._commands[max(stamps)] if stamps else None

    def _refused(self, t_ns: int, reason: str) -> EstimatorStep:
        return EstimatorStep(t_ns=t_ns, processed=False, reason=reason, estimate=self.estimate)

    # --- one transition -------------------------------------------------------------------------------
    def _transition(self, t0_ns: int, nu0, command, t1_ns: int, nu1) -> EstimatorStep:
        c, th = self.config, self.vessel.thrusters
        t0, t1 = t0_ns * 1e-9, t1_ns * 1e-9
        dt = t1 - t0
        if self._t_first is None:
            self._t_first = t0
        self.transitions += 1
        commanded = np.clip(command, th.min_thrust, th.max_thrust)       # the healthy saturation
        residual = generalised_force(nu0, nu1, dt, self.vessel.nominal_model) - thrust_force(commanded, th)
        phi = regressors(nu0, nu1, 0.5 * (t0 + t1), dt, c.surge_frequencies, c.yaw_frequencies)
        calibrated = residual - self.calibration.correction(*phi)
        deficit = thruster_deficits(calibrated, th)
        sigma = np.maximum(np.sqrt(self.noise_var), c.noise_floor)
        detecting = t1 - self._t_first >= c.warmup
        steps = tuple(m.step(t1, float(commanded[i]), float(commanded[i] - deficit[i]), float(sigma[i]), detecting)
                      for i, m in enumerate(self.monitors))
        calibrating = not detecting or all(m.healthy and not m.suspecting for m in self.monitors)
        if calibrating:
            self.calibration.update(*phi, residual, dt)
            a = 1.0 - math.exp(-dt / c.noise_memory)
            self.noise_var += a * (deficit ** 2 - self.noise_var)
        changes = "; ".join(f"{name}: {s.change}" for name, s in zip(("left", "right"), steps) if s.change)
        return EstimatorStep(t_ns=t1_ns, processed=True, reason=changes, detecting=detecting, calibrating=calibrating,
                             residual=calibrated, noise=sigma, thrusters=steps, estimate=self.estimate,
                             announcement=self._announce(t1_ns))

    # --- announcements ---------------------------------------------------------------------------------
    def _announce(self, t1_ns: int) -> tuple[int, FaultState] | None:
        """The estimate on the announcement grid, if it differs from the last one announced and the
        last announcement is at least min_announce_interval old."""
        c = self.config
        state = FaultState()
        for thruster, m in zip(Thruster, self.monitors):
            kind, value = m.model.kind, m.model.value
            if kind is FaultKind.NONE:
                continue
            previous = self.announced[thruster]
            grid = c.effectiveness_resolution if kind is FaultKind.PROPORTIONAL else c.max_thrust_resolution
            old = None if previous is None or previous.kind is not kind else \
                (previous.effectiveness if kind is FaultKind.PROPORTIONAL else previous.max_thrust)
            if old is not None and abs(value - old) < grid:
                state = state.with_fault(previous)
                continue
            value = round(value / grid) * grid
            if kind is FaultKind.PROPORTIONAL:
                value = min(max(value, 0.0), 1.0)
            else:
                value = min(max(value, MIN_CAP), self.vessel.thrusters.max_thrust - grid)
            state = state.with_fault(_fault(thruster, kind, value))
        t1 = t1_ns * 1e-9
        if state == self.announced or (self._announced_at is not None
                                       and t1 - self._announced_at < c.min_announce_interval - 1e-9):
            return None
        self.announced, self._announced_at = state, t1
        return t1_ns + int(round(c.announce_delay * 1e9)), state


def _fault(thruster: Thruster, kind: FaultKind, value: float) -> ThrusterFault:
    if kind is FaultKind.PROPORTIONAL:
        return ThrusterFault(thruster, kind, effectiveness=float(value))
    return ThrusterFault(thruster, kind, max_thrust=float(value))


def _velocity_problem(nu: np.ndarray) -> str:
    if nu.shape != (3,) or not np.all(np.isfinite(nu)):
        return f"velocities [u, v, r] not three finite numbers: {nu.tolist()}"
    for name, value, limit, unit in zip(("u", "v", "r"), nu, _VELOCITY_LIMITS, ("m/s", "m/s", "rad/s")):
        if abs(value) > limit:
            return f"implausible |{name}| = {abs(value):.6g} {unit} (limit {limit:g} {unit})"
    return ""
