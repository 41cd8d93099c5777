"""The "real" vessel the plant simulator integrates (SPEC §4, §6; paper eq. 13-17, 28, 32).

One `step(command, control_period)` holds the commanded thrusts [T_l, T_r] (N) for one control
period and integrates the REAL-plant 3-DOF model with classical RK4 at `integration_rate` Hz or
more (the period is split into n = ceil(period * rate) equal sub-steps):

1. thruster model: healthy saturation [min_thrust, max_thrust], then the active faults
   (FaultState.delivered: limiting cap, proportional loss) give the delivered thrust;
2. disturbance: the paper's tau_w(t) (SPEC §4), optionally scaled and shifted in time
   (scale * tau_w(t + phase): the campaigns' amplitude and phase factors), evaluated at the RK4
   stage times, or zero;
3. collision check: the hull circle (radius `hull.radius`) against the occupancy map at the start
   and at every sub-step; a collision *event* is a transition from free to overlapping.

Time is kept in integer nanoseconds so that stamps t_k = t_0 + k * period are exact.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_core.control.compiled import CFunction
from usv_core.dynamics import STATE_NAMES, paper_disturbance, rk4_period, thrust_to_tau
from usv_core.errors import ConfigError, UsvError
from usv_core.faults import FaultState
from usv_core.maps.occupancy import OccupancyMap
from usv_core.params import check_params, param
from usv_core.vessel import VesselConfig

#: The internal integration rate may not be lower than this.
MIN_INTEGRATION_RATE_HZ = 100.0


@dataclasses.dataclass(frozen=True)
class PlantConfig:
    """The simulated vessel's run settings (the plant_simulator node's and the core loop's)."""

    initial_state: tuple[float, ...] = param(
        (0.0,) * 6, "Initial [x, y, psi, u, v, r]", unit="m, m, rad, m/s, m/s, rad/s", length=6)
    disturbance_enabled: bool = param(True, "Apply the paper's disturbance tau_w(t) (SPEC §4)")
    disturbance_scale: float = param(1.0, "Amplitude factor of the disturbance: scale * tau_w(t + "
                                     "phase)", lo=0.0, hi=100.0)
    disturbance_phase: float = param(0.0, "Time shift of the disturbance: scale * tau_w(t + phase)",
                                     unit="s", lo=-1e6, hi=1e6)
    control_period: float = param(0.1, "One control period (the lock-step period)", unit="s",
                                  lo=1e-3, hi=10.0)
    integration_rate: float = param(MIN_INTEGRATION_RATE_HZ, "Minimum internal RK4 rate",
                                    unit="Hz", lo=MIN_INTEGRATION_RATE_HZ, hi=1e5)

    def validate(self) -> "PlantConfig":
        check_params(self, ConfigError)
        return self

    def simulator(self, vessel: "VesselConfig", *, start_time: float = 0.0,
                  occupancy: OccupancyMap | None = None) -> "PlantSimulator":
        """A PlantSimulator with these settings."""
        return PlantSimulator(vessel, self.initial_state, integration_rate=self.integration_rate,
                              disturbance_enabled=self.disturbance_enabled,
                              disturbance_scale=self.disturbance_scale,
                              disturbance_phase=self.disturbance_phase, start_time=start_time,
                              occupancy=occupancy)


class CommandError(UsvError, ValueError):
    """A thrust command the plant refuses (not two finite numbers)."""


@dataclasses.dataclass(frozen=True)
class CollisionReport:
    """Hull-versus-map result over one control period."""

    in_collision: bool     # the hull circle overlapped a blocked cell at some instant of the period
    clearance: float       # m, minimum hull-circle clearance over the period (< 0: overlap; -inf: off the map)
    collision_count: int   # separate collision events since the start
    new_events: int        # events that began during this period


@dataclasses.dataclass(frozen=True)
class StepResult:
    """What happened during one control period [t_start, t_end]."""

    t_start_ns: int
    t_end_ns: int
    commanded: np.ndarray    # [T_l, T_r] (N) as asked
    delivered: np.ndarray    # [T_l, T_r] (N) after saturation and faults
    disturbance: np.ndarray  # tau_w (N, N, N m) at t_start, base_link
    state: np.ndarray        # [x, y, psi, u, v, r] at t_end
    substeps: int            # RK4 steps used
    collision: CollisionReport | None  # None when no map is known


def _seconds_to_ns(t: float) -> int:
    return int(round(t * 1e9))


def finite_vector(value, names, what: str, error: type[Exception]) -> np.ndarray:
    """`value` as len(names) finite numbers; `error` naming `what` and the elements otherwise."""
    try:
        x = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise error(f"{what} must be {len(names)} numbers {list(names)}, got {value!r}") from None
    if x.size != len(names):
        raise error(f"{what} must have {len(names)} elements {list(names)}, got {x.size}")
    if not np.isfinite(x).all():
        raise error(f"{what} must be finite, got " + ", ".join(f"{n}={v}" for n, v in zip(names, x.tolist())))
    return x


def validate_state(state, name: str = "initial_state") -> np.ndarray:
    """Six finite numbers [x, y, psi, u, v, r]; ConfigError naming `name` otherwise."""
    return finite_vector(state, STATE_NAMES, name, ConfigError)


def validate_period(value: float, name: str = "control_period") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value <= 0.0:
        raise ConfigError(f"{name} must be a finite number of seconds > 0, got {value!r}")
    return float(value)


class PlantSimulator:
    """Integrates the real-plant model of `vessel` (see the module docstring)."""

    def __init__(self, vessel: VesselConfig, initial_state=(0.0,) * 6, *,
                 integration_rate: float = MIN_INTEGRATION_RATE_HZ, disturbance_enabled: bool = True,
                 disturbance_scale: float = 1.0, disturbance_phase: float = 0.0,
                 start_time: float = 0.0, occupancy: OccupancyMap | None = None):
        if not isinstance(vessel, VesselConfig):
            raise ConfigError(f"vessel must be a VesselConfig, got {type(vessel).__name__}")
        self._vessel = vessel.validate()
        self._state = validate_state(initial_state)
        if isinstance(integration_rate, bool) or not isinstance(integration_rate, (int, float)) \
                or not math.isfinite(integration_rate) or integration_rate < MIN_INTEGRATION_RATE_HZ:
            raise ConfigError(f"integration_rate must be a finite rate >= {MIN_INTEGRATION_RATE_HZ} Hz, "
                              f"got {integration_rate!r}")
        self._rate = float(integration_rate)
        if not (isinstance(start_time, (int, float)) and math.isfinite(start_time) and start_time >= 0):
            raise ConfigError(f"start_time must be a finite time >= 0 s, got {start_time!r}")
        self._time_ns = _seconds_to_ns(start_time)
        self._period_funs: dict = {}  # (sub-steps, disturbed) -> the compiled RK4 of one period
        self.disturbance_enabled = bool(disturbance_enabled)
        self.disturbance_scale, self.disturbance_phase = float(disturbance_scale), float(disturbance_phase)
        self._faults = FaultState()
        self._map: OccupancyMap | None = None
        self._collision_count = 0
        self._in_collision = False
        self.set_map(occupancy)

    # --- read-only views ---------------------------------------------------------------------------
    @property
    def vessel(self) -> VesselConfig:
        return self._vessel

    @property
    def state(self) -> np.ndarray:
        """[x (m), y (m), psi (rad), u (m/s), v (m/s), r (rad/s)] now (a copy)."""
        return self._state.copy()

    @property
    def time_ns(self) -> int:
        return self._time_ns

    @property
    def time(self) -> float:
        """Simulation time (s)."""
        return self._time_ns * 1e-9

    @property
    def faults(self) -> FaultState:
        return self._faults

    @property
    def occupancy(self) -> OccupancyMap | None:
        return self._map

    @property
    def collision_count(self) -> int:
        return self._collision_count

    # --- inputs ------------------------------------------------------------------------------------
    def set_faults(self, faults: FaultState) -> None:
        """The faults the thrusters suffer from the next step on."""
        if not isinstance(faults, FaultState):
            raise ConfigError(f"faults must be a FaultState, got {type(faults).__name__}")
        self._faults = faults

    def set_map(self, occupancy: OccupancyMap | None) -> None:
        """The map to check the hull against (None: no collision checking)."""
        if occupancy is not None and not isinstance(occupancy, OccupancyMap):
            raise ConfigError(f"occupancy must be an OccupancyMap, got {type(occupancy).__name__}")
        self._map = occupancy
        if occupancy is not None:
            self._in_collision = bool(self._hull_clearance(self._state[None, :2])[0] < 0.0)

    @staticmethod
    def validated_command(command) -> np.ndarray:
        """`command` as two finite thrusts [T_l, T_r] (N); CommandError otherwise."""
        return finite_vector(command, ("left", "right"), "thrust command (N)", CommandError)

    def disturbance(self, t: float) -> np.ndarray:
        """tau_w (N, N, N m) at time t (s): the paper's disturbance (scaled and shifted), or zero
        when disabled."""
        if not self.disturbance_enabled:
            return np.zeros(3)
        return self.disturbance_scale * paper_disturbance(t + self.disturbance_phase)

    # --- the step --------------------------------------------------------------------------------------
    def substeps_for(self, control_period: float) -> int:
        """Number of equal RK4 sub-steps for one period at >= integration_rate Hz."""
        return max(1, math.ceil(control_period * self._rate - 1e-9))

    def step(self, command, control_period: float) -> StepResult:
        """Hold `command` [T_l, T_r] (N) for `control_period` s; advance state and time.

        Raises CommandError for a non-finite or malformed command (state unchanged) and
        ConfigError for a bad period.
        """
        commanded = self.validated_command(command)
        period = validate_period(control_period)
        delivered = self._faults.delivered(commanded, self._vessel.thrusters)
        tau = thrust_to_tau(delivered, self._vessel.thrusters)
        n = self.substeps_for(period)
        h = period / n
        t0_ns = self._time_ns
        t0 = t0_ns * 1e-9
        key = (n, self.disturbance_enabled)
        period_fun = self._period_funs.get(key)
        if period_fun is None:
            period_fun = self._period_funs[key] = CFunction(
                rk4_period(self._vessel.real_plant, n, self.disturbance_enabled))
        (out,) = period_fun(np.concatenate((self._state, tau, (t0, h, self.disturbance_scale,
                                                                self.disturbance_phase))))
        out = out.copy()
        x, positions = out[:6], out[6:].reshape(n, 2)
        if not np.isfinite(x).all():
            raise UsvError(f"plant integration diverged at t = {t0 + period:.3f} s: state {x.tolist()}")
        start_state = self._state
        self._state = x
        self._time_ns = t0_ns + _seconds_to_ns(period)
        collision = None if self._map is None else self._check_collisions(
            np.vstack((start_state[None, :2], positions)))
        return StepResult(t0_ns, self._time_ns, commanded, delivered, self.disturbance(t0), x.copy(), n,
                          collision)

    # --- collisions ----------------------------------------------------------------------------------------
    def _hull_clearance(self, points) -> np.ndarray:
        """Clearance (m) of the hull circle at points: centre clearance minus the hull radius."""
        return self._map.clearance(points) - self._vessel.hull.radius

    def _check_collisions(self, points: np.ndarray) -> CollisionReport | None:
        """Hull clearance along the sampled positions of one period; counts new events.

        `points[0]` is the period's start (its status is already known), the rest the sub-steps.
        """
        if self._map is None:
            return None
        clearance = self._hull_clearance(points)
        hit = clearance < 0.0
        was = np.concatenate(([self._in_collision], hit[1:-1]))  # status before each sub-step
        new_events = int(np.count_nonzero(hit[1:] & ~was))
        self._collision_count += new_events
        self._in_collision = bool(hit[-1])
        return CollisionReport(bool(hit.any()), float(clearance.min()), self._collision_count, new_events)

    def collision_now(self) -> CollisionReport | None:
        """The hull status at the current position (no events counted)."""
        if self._map is None:
            return None
        c = float(self._hull_clearance(self._state[None, :2])[0])
        return CollisionReport(c < 0.0, c, self._collision_count, 0)
