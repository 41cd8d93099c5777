"""The path-tracking controller: reference + (RBF-)MPC + fault-tolerant strategy + safe fallbacks.

Modes (SPEC §5-6), the 2 x 2 of {no network, RBF network} x {no strategy, fault-tolerant strategy}:
* "traditional": the MPC on the nominal model only (no network, no strategy);
* "ftc": the nominal model with the fault-tolerant strategy (lam in the model, reduced bounds);
* "rbf": the MPC on the nominal model + the online-trained RBF network;
* "rbf_ftc": "rbf" plus the fault-tolerant strategy.
The MPC weights are the same in every mode.

Each control step `compute(t, state)`:
1. checks the state (finite and within STATE_LIMITS) and that a path is set, else zero thrust
   with an error;
2. trains the network on the transition since the previous step (modes rbf / rbf_ftc): the
   previous state and the thrust delivered then (lam .* command) -> this state, target per `rbf`
   module docstring;
3. builds the reference horizon, applies the strategy, solves the MPC (warm-started);
4. on a solver failure applies the previous plan shifted by the steps since it was computed, for
   at most `max_fallback_steps` steps, then zero thrust; the output says which (`fallback`).
The ROS node only converts messages; everything testable lives here.
"""
from __future__ import annotations

import dataclasses
import enum
import math

import numpy as np

from usv_core.control.compiled import CFunction
from usv_core.control.ftc import fault_tolerant_strategy, healthy_strategy
from usv_core.control.model import NominalModel
from usv_core.control.mpc import MPCConfig, TrackingMPC
from usv_core.control.rbf import RBFConfig, RBFError, RBFNetwork
from usv_core.control.reference import ReferenceConfig, ReferenceGenerator
from usv_core.dynamics import STATE_NAMES
from usv_core.errors import UsvError
from usv_core.faults import FaultState
from usv_core.limits import MAX_COORDINATE, MAX_SPEED, MAX_YAW_RATE
from usv_core.params import check_params, param, section
from usv_core.vessel import VesselConfig

MODES = ("traditional", "ftc", "rbf", "rbf_ftc")
#: Plausibility envelope of a measured state [X, Y, psi, u, v, r]: larger magnitudes are refused
#: as a broken sensor or a unit error instead of being fed to the MPC (whose QP is meaningless
#: there): |X|, |Y| <= 1e7 m (no chart is that large), |u|, |v| <= 20 m/s (~15 times the
#: vessel's top speed), |r| <= 10 rad/s; any finite yaw.
STATE_LIMITS = (MAX_COORDINATE, MAX_COORDINATE, math.inf, MAX_SPEED, MAX_SPEED, MAX_YAW_RATE)
_STATE_UNITS = ("m", "m", "rad", "m/s", "m/s", "rad/s")


class ControllerError(UsvError, ValueError):
    """Invalid controller configuration; the message names the setting."""


class Fallback(enum.IntEnum):
    """Equal to usv_interfaces/ControllerStatus FALLBACK_* constants."""

    NONE = 0      # the optimiser's solution was applied
    SHIFTED = 1   # solver failed: the shifted previous solution was applied
    ZERO = 2      # no usable solution / bad input: zero thrust was applied


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    mode: str = param("rbf_ftc", "Controller: traditional MPC, MPC + fault-tolerant strategy, "
                      "RBF-MPC, RBF-MPC + fault-tolerant strategy", choices=MODES)
    max_fallback_steps: int = param(5, "Steps of the shifted previous plan after a solver failure "
                                    "before zero thrust (at most N - 1)", lo=0, hi=199)
    mpc: MPCConfig = section(MPCConfig)
    rbf: RBFConfig = section(RBFConfig)
    reference: ReferenceConfig = section(ReferenceConfig)

    def validate(self) -> "ControllerConfig":
        check_params(self, ControllerError)
        if not self.max_fallback_steps <= self.mpc.horizon - 1:
            raise ControllerError(f"max_fallback_steps must be in [0, N-1 = {self.mpc.horizon - 1}], "
                                  f"got {self.max_fallback_steps}")
        self.mpc.validate()
        self.rbf.validate()
        self.reference.validate()
        return self

    @property
    def uses_network(self) -> bool:
        return self.mode in ("rbf", "rbf_ftc")

    @property
    def uses_strategy(self) -> bool:
        return self.mode in ("ftc", "rbf_ftc")


@dataclasses.dataclass(frozen=True)
class ControlOutput:
    thrust: np.ndarray            # (2,) N, the command to send [T_l, T_r]
    ok: bool                      # False when a fallback or an error decided the command
    message: str                  # why not ok ("" when ok)
    fallback: Fallback
    solver_status: str
    solve_time: float             # s
    cost: float
    prediction: np.ndarray        # (N+1, 6) the MPC's predicted states ((0, 6) when none)
    cross_track: float = math.nan  # m, positive = left of the path
    heading_error: float = math.nan  # rad
    progress: float = math.nan    # m
    goal_reached: bool = False
    nn_residual: float = 0.0      # m/s, rad/s: RMS one-step velocity prediction error
    lag: float = 0.0              # m, tracking = time: where the plan is now minus progress (> 0: behind it)


class TrackingController:
    """See the module docstring."""

    def __init__(self, vessel: VesselConfig, config: ControllerConfig = ControllerConfig()):
        self.config = config.validate()
        self.vessel = vessel
        self.model = NominalModel(vessel.nominal_model, vessel.thrusters, config.mpc.abs_eps)
        self._model_step = None  # the training target's prediction, compiled at the first use
        self.network = RBFNetwork(config.rbf) if config.uses_network else None
        self.mpc = TrackingMPC(self.model, config.mpc, self.network)
        self.faults = FaultState()
        self._strategy = None      # (the faults it is for, strategy()): computed once per faults
        self._reference: ReferenceGenerator | None = None
        self._last = None          # (t, state, command sent, effectiveness) of the previous step
        self._last_mpc = None      # the MPC's own command of the previous step (without the dither)
        self._dither = np.random.default_rng(config.rbf.dither_seed)
        self._plan = None          # inputs (N, 2) of the last successful solve
        self._plan_age = 0         # steps since that plan was computed
        self.training_errors = 0

    # --- inputs ----------------------------------------------------------------------------
    def set_path(self, path) -> None:
        """Track `path` (a reference.StraightLine or PolylinePath) from now on.

        Replacing the path being tracked (a replanned one) is a clean switch: the reference
        projects the vessel onto the new path, but the MPC keeps its warm start (the previous
        solution shifted by a step, and its multipliers) and the last command, so the next
        command continues from this one; only a first path starts the MPC afresh."""
        switching = self._reference is not None
        self._reference = ReferenceGenerator(path, self.config.reference)
        if not switching:
            self.mpc.reset()

    def clear_path(self) -> None:
        """No reference from now on (every step answers zero thrust)."""
        self._reference = None
        self.mpc.reset()

    @property
    def has_path(self) -> bool:
        return self._reference is not None

    def path_length(self) -> float:
        """Length (m) of the current path (inf for a line, 0 without a path)."""
        return float(self._reference.path.length) if self._reference is not None else 0.0

    def set_faults(self, faults: FaultState) -> None:
        """The active faults as announced on /usv/fault (used by the modes ftc and rbf_ftc only)."""
        self.faults = faults

    def strategy(self):
        """The strategy's model inputs and bounds for the active faults (the same object, its
        arrays read-only, while `faults` is the same)."""
        if self._strategy is None or self._strategy[0] is not self.faults:
            strat = (fault_tolerant_strategy(self.faults, self.vessel.thrusters) if self.config.uses_strategy
                     else healthy_strategy(self.vessel.thrusters))
            for array in (strat.effectiveness, strat.lower, strat.upper):
                array.flags.writeable = False
            self._strategy = (self.faults, strat)
        return self._strategy[1]

    def restart(self) -> None:
        """Start over as if new (a new run: sim time went back): forget the previous step, the
        warm start, the shifted plan, what the network learned and where on the path the vessel
        was (its projection, the goal, the plan's clock); the path and faults stay."""
        if self._reference is not None:
            self._reference = ReferenceGenerator(self._reference.path, self.config.reference)
        self._last = None
        self._last_mpc = None
        self._plan = None
        self._plan_age = 0
        self._dither = np.random.default_rng(self.config.rbf.dither_seed)
        self.mpc.reset()
        if self.network is not None:
            self.network.reset()

    # --- one control step ------------------------------------------------------------------
    def zero_output(self, message: str, reset: bool = True, **errors) -> ControlOutput:
        """Zero thrust with an error message (bad input, no reference, stale odometry...).

        `reset` (default) also forgets the previous step (no training transition and no shifted
        plan through this gap); False leaves the controller's state untouched.
        """
        if reset:
            self._last = None
            self._last_mpc = None
            self._plan = None
        return ControlOutput(thrust=np.zeros(2), ok=False, message=message, fallback=Fallback.ZERO,
                             solver_status="not solved", solve_time=0.0, cost=math.nan,
                             prediction=np.zeros((0, 6)), nn_residual=self.nn_residual(), **errors)

    def compute(self, t: float, state) -> ControlOutput:
        """The command for the measured `state` [X, Y, psi, u, v, r] at sim time t (s)."""
        state = np.asarray(state, dtype=float).reshape(-1)
        if state.shape != (6,) or not np.isfinite(state).all() or not math.isfinite(t):
            return self.zero_output(f"invalid state (not 6 finite numbers): {state.tolist()} at t={t}")
        beyond = [i for i in range(6) if abs(state[i]) > STATE_LIMITS[i]]
        if beyond:
            i = beyond[0]
            return self.zero_output(f"implausible state: |{STATE_NAMES[i]}| = {abs(state[i]):.6g} "
                                    f"{_STATE_UNITS[i]} exceeds {STATE_LIMITS[i]:g} {_STATE_UNITS[i]}")
        if self._reference is None:
            return self.zero_output("no reference path")
        strat = self.strategy()
        self._train_on_transition(t, state)

        n, dt = self.config.mpc.horizon, self.config.mpc.dt
        ref = self._reference.horizon(state, n, dt, t)
        errors = dict(cross_track=ref.cross_track, heading_error=ref.heading_error,
                      progress=ref.progress, goal_reached=ref.goal_reached, lag=ref.lag)
        u_prev = self._last_mpc if self._last_mpc is not None else np.zeros(2)
        weights = self.network.weights_flat() if self.network is not None else None
        sol = self.mpc.solve(state, ref.xy, ref.tangent, ref.speed, strat.effectiveness,
                             strat.lower, strat.upper, u_prev, weights)
        if sol.ok:
            self._plan, self._plan_age = sol.inputs, 0
            out = ControlOutput(thrust=sol.thrust, ok=True, message="", fallback=Fallback.NONE,
                                solver_status=sol.status, solve_time=sol.solve_time, cost=sol.cost,
                                prediction=sol.states, nn_residual=self.nn_residual(), **errors)
        else:
            out = self._fallback(sol, strat, errors)
        self._last_mpc = out.thrust.copy()
        rbf = self.config.rbf
        if self.network is not None and (rbf.dither > 0.0 or rbf.dither_common > 0.0) \
                and out.fallback != Fallback.ZERO:
            out = dataclasses.replace(out, thrust=self._dithered(out.thrust, strat.lower, strat.upper))
        self._last = (t, state, out.thrust.copy(), strat.effectiveness.copy())
        return out

    def _dithered(self, thrust: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """[T_l - d + c, T_r + d + c] with d ~ N(0, dither^2), c ~ N(0, dither_common^2) (N), each
        shrunk so both thrusts stay within their bounds (without c the sum, the surge force, is
        unchanged)."""
        rbf = self.config.rbf
        if rbf.dither > 0.0:
            d = float(self._dither.normal(0.0, rbf.dither))
            d_lo = max(thrust[0] - upper[0], lower[1] - thrust[1])
            d_hi = min(thrust[0] - lower[0], upper[1] - thrust[1])
            d = min(max(d, d_lo), d_hi) if d_lo <= d_hi else 0.0
            thrust = np.array([thrust[0] - d, thrust[1] + d])
        if rbf.dither_common > 0.0:
            c = float(self._dither.normal(0.0, rbf.dither_common))
            c = min(max(c, float(np.max(lower - thrust))), float(np.min(upper - thrust)))
            thrust = thrust + c
        return thrust

    def _fallback(self, sol, strat, errors) -> ControlOutput:
        if self._plan is not None and self._plan_age < self.config.max_fallback_steps:
            self._plan_age += 1
            thrust = np.clip(self._plan[self._plan_age], strat.lower, strat.upper)
            return ControlOutput(thrust=thrust, ok=False, fallback=Fallback.SHIFTED,
                                 message=f"solver failed ({sol.status}); shifted previous plan, "
                                         f"step {self._plan_age}/{self.config.max_fallback_steps}",
                                 solver_status=sol.status, solve_time=sol.solve_time, cost=math.nan,
                                 prediction=np.zeros((0, 6)), nn_residual=self.nn_residual(), **errors)
        self._plan = None
        return ControlOutput(thrust=np.zeros(2), ok=False, fallback=Fallback.ZERO,
                             message=f"solver failed ({sol.status}); no usable previous plan: zero thrust",
                             solver_status=sol.status, solve_time=sol.solve_time, cost=math.nan,
                             prediction=np.zeros((0, 6)), nn_residual=self.nn_residual(), **errors)

    # --- online learning -------------------------------------------------------------------
    def _train_on_transition(self, t: float, state: np.ndarray) -> None:
        """Feed (previous state, thrust delivered then = lam .* command, with the lam in force then,
        or the command with `rbf.thrust_feature: commanded`) -> state to the network:
        y = (nu - F_nom(x_prev, lam .* command)_nu) / dt."""
        if self.network is None or not self.config.rbf.train or self._last is None:
            return
        t_prev, x_prev, command, lam = self._last
        dt = t - t_prev
        if not 0.0 < dt <= self.config.rbf.max_transition_dt:
            return
        if self._model_step is None:
            self._model_step = CFunction(self.model.step)
        (predicted,) = self._model_step(x_prev, command, lam, dt)
        target = (state[3:] - predicted[3:]) / dt
        try:
            self.network.train(np.concatenate([x_prev[3:], self.network.thrust_features(command, lam)]),
                               target, dt)
        except RBFError:
            self.training_errors += 1

    def nn_residual(self) -> float:
        return self.network.residual() if self.network is not None else 0.0
