"""One planning request as the planner service answers it, without ROS: the request's fields
(0 / '' = the service's default), the defaults and caps it is completed with, and the solve.

    req = PlanRequest(start=(250.0, 150.0, 0.0), goal=(1000.0, 1250.0), seed=7)
    planned = solve_request(context, req, PlannerSettings(), PlanRequestDefaults(), vessel)
    planned.result.trajectory, planned.limits, planned.notes

The planner node answers /plan_path with it, and the core loop (usv_core.scenario_plan) plans a
scenario's requests with it, so both make the same plan from the same request.
"""
from __future__ import annotations

import dataclasses
import math
import threading

import numpy as np

from usv_core.faults import FaultState
from usv_core.params import check_params, param
from usv_core.planning import PLANNER_NAMES, make_planner
from usv_core.planning.base import PlannerSettings, PlanningContext, PlanResult
from usv_core.planning.errors import InvalidRequestError
from usv_core.planning.kinodynamic_model import KinodynamicLimits
from usv_core.planning.problem import ProblemDefinition
from usv_core.planning.termination import Termination
from usv_core.planning.vessel_limits import degraded_limits
from usv_core.vessel import VesselConfig


@dataclasses.dataclass(frozen=True)
class PlanRequestDefaults:
    """What completes a request that leaves a field at 0 / '', the caps, and the output sampling
    (the planner node declares them under these names)."""

    default_planner: str = param("kino_rrt_star_smart", "Planner when the request names none",
                                 choices=PLANNER_NAMES)
    default_max_iterations: int = param(5000, "Samples K when the request gives 0", lo=1,
                                        hi=10_000_000)
    max_iterations_cap: int = param(200_000, "Node-side cap on a request's max_iterations (larger "
                                    "values are reduced to it)", lo=1, hi=100_000_000)
    default_time_limit: float = param(10.0, "Planning time limit when the request gives 0", unit="s",
                                      lo=0.01, hi=3600.0)
    max_time_limit: float = param(60.0, "Node-side cap on a request's time_limit", unit="s", lo=0.01,
                                  hi=3600.0)
    default_goal_radius: float = param(10.0, "Goal region radius when the request gives 0", unit="m",
                                       lo=0.01, hi=1e4)
    default_seed: int = param(1, "RNG seed when the request gives 0 (recorded in the response)",
                              lo=0, hi=2**32 - 1)
    check_step: float = param(0.0, "Collision-check spacing along motions (0 = half a map cell)",
                              unit="m", lo=0.0, hi=100.0)
    path_sample_period: float = param(0.5, "Time between the poses of the returned trajectory",
                                      unit="s", lo=0.01, hi=60.0)

    def validate(self) -> "PlanRequestDefaults":
        check_params(self, InvalidRequestError)
        return self


@dataclasses.dataclass(frozen=True)
class PlanRequest:
    """PlanPath's request fields (map frame; yaw already read from the orientation)."""

    start: tuple[float, float, float]     # x (m), y (m), yaw (rad)
    goal: tuple[float, float]             # m
    start_speed: float = 0.0              # m/s
    start_yaw_rate: float = 0.0           # rad/s
    goal_radius: float = 0.0              # m; 0 = default
    planner: str = ""                     # '' = default
    max_iterations: int = 0               # 0 = default
    time_limit: float = 0.0               # s; 0 = default
    seed: int = 0                         # 0 = default
    faults: FaultState = FaultState()     # the vessel's condition (healthy: none)


@dataclasses.dataclass
class PlannedRequest:
    result: PlanResult
    notes: list[str]                 # what the request was changed to (caps) and what to know
    limits: KinodynamicLimits        # the limits planned with (derived from the faults)


def solve_request(context: PlanningContext, request: PlanRequest, settings: PlannerSettings,
                  defaults: PlanRequestDefaults, vessel: VesselConfig,
                  cancel: threading.Event | None = None) -> PlannedRequest:
    """Complete `request` with `defaults`, derive the vessel condition's limits, plan. Raises
    PlanningError (status INVALID_REQUEST, UNKNOWN_PLANNER, UNCONTROLLABLE) for a request refused
    before a planner runs."""
    limits = degraded_limits(vessel, request.faults, settings.cruise_speed)
    radius = request.goal_radius if request.goal_radius != 0.0 else defaults.default_goal_radius
    problem = ProblemDefinition.create(request.start[:2], request.start[2], request.start_speed, request.goal,
                                       radius, context.limits, start_yaw_rate=request.start_yaw_rate)
    notes = []
    iterations = request.max_iterations or defaults.default_max_iterations
    if iterations > defaults.max_iterations_cap:
        notes.append(f"max_iterations {iterations} capped to {defaults.max_iterations_cap}")
        iterations = defaults.max_iterations_cap
    time_limit = request.time_limit if request.time_limit != 0.0 else defaults.default_time_limit
    if not (math.isfinite(time_limit) and time_limit > 0.0):
        raise InvalidRequestError(f"time_limit must be a finite number of seconds > 0, got {time_limit}")
    if time_limit > defaults.max_time_limit:
        notes.append(f"time_limit {time_limit:g} s capped to {defaults.max_time_limit:g} s")
        time_limit = defaults.max_time_limit
    name = request.planner or defaults.default_planner
    planner = make_planner(name, context, problem, settings, request.seed or defaults.default_seed, limits)
    if not planner.kinodynamic:
        notes.append(f"{name} is geometric: the trajectory is its polyline at cruise speed, "
                     "not kinodynamically feasible")
    if request.faults.faults:
        notes.append(f"planned for {request.faults.describe()}: v_max {limits.v_max:.3f} m/s, yaw rate "
                     f"[{limits.w_min:.3f}, {limits.w_max:.3f}] rad/s")
    result = planner.solve(Termination(iterations, time_limit, cancel=cancel))
    return PlannedRequest(result, notes, limits)


def sampled_path(result: PlanResult, defaults: PlanRequestDefaults) -> tuple[np.ndarray, np.ndarray]:
    """(planned times (s), states [x, y, theta, v, w]) every path_sample_period: the poses of the
    response's path and of /usv/reference_path."""
    return result.trajectory.sample(defaults.path_sample_period)
