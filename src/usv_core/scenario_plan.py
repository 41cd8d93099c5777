"""Planning in the core loop: a scenario file's requests planned with the core planner on its
chart, as the graph's planner node plans them (the `planner` section's settings and request
defaults, the `map_loader` section's map_url, the map as /map carries it).

    planner = ScenarioPlanner(spec)                 # the chart and its planning context, cached
    outcome = planner(plan_request_of(spec))        # S5: the `plan_request` section
    outcome = planner(request)                      # the mission manager's requests

Maps, planning contexts and plans are cached in the process (per map URL, and per chart +
settings + request), so the runs of a campaign that make the same request plan once.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from usv_core.maps.occupancy import OccupancyMap
from usv_core.maps.url import DEFAULT_MAP_URL, load_map_url
from usv_core.mission_manager import PlanOutcome
from usv_core.planning.base import PlannerSettings, PlanningContext
from usv_core.planning.errors import PlanningError
from usv_core.planning.request import PlanRequest, PlanRequestDefaults, sampled_path, solve_request
from usv_core.vessel import VesselConfig, load_vessel_config

_PLANS: dict = {}
_MAX_PLANS = 512


def transmitted(occ: OccupancyMap) -> OccupancyMap:
    """`occ` as a nav_msgs/OccupancyGrid carries it (what the planner and the plant nodes get on
    /map): the grid values, the resolution as float32, the origin's yaw through its quaternion."""
    x, y, yaw = occ.origin
    z, w = math.sin(0.5 * yaw), math.cos(0.5 * yaw)
    yaw = math.atan2(2.0 * (w * z), w * w - z * z)
    return OccupancyMap.from_grid_values(occ.to_grid_values(), occ.width, occ.height,
                                         float(np.float32(occ.resolution)), (x, y, yaw), occ.frame_id)


@functools.lru_cache(maxsize=4)
def chart(map_url: str) -> OccupancyMap:
    """The map of `map_url` as /map carries it."""
    return transmitted(load_map_url(map_url).map)


@functools.lru_cache(maxsize=4)
def planning_context(map_url: str, vessel: VesselConfig, check_step: float) -> PlanningContext:
    return PlanningContext(chart(map_url), vessel, check_step or None)


def plan_request_of(spec) -> PlanRequest:
    """The `plan_request` section of a scenario file (scripts/plan_request.py's fields)."""
    p = spec.section("plan_request")
    start = [float(v) for v in p.get("start", (0.0, 0.0, 0.0))]
    return PlanRequest(start=(start[0], start[1], start[2]), goal=tuple(float(v) for v in p.get("goal", (0.0, 0.0))),
                       start_speed=float(p.get("start_speed", 0.0)), goal_radius=float(p.get("goal_radius", 0.0)),
                       planner=str(p.get("planner", "")), max_iterations=int(p.get("max_iterations", 0)),
                       time_limit=float(p.get("time_limit", 0.0)), seed=int(p.get("seed", 0)))


class ScenarioPlanner:
    """The planner node of a scenario file, in the process: `planner(request) -> PlanOutcome`."""

    def __init__(self, spec, vessel: VesselConfig | None = None):
        self.vessel = vessel or load_vessel_config()
        self.map_url = str(spec.section("map_loader").get("map_url", DEFAULT_MAP_URL))
        self.settings = spec.config(PlannerSettings, "planner").validate()
        self.defaults = spec.config(PlanRequestDefaults, "planner")

    @property
    def chart(self) -> OccupancyMap:
        return chart(self.map_url)

    @property
    def context(self) -> PlanningContext:
        return planning_context(self.map_url, self.vessel, self.defaults.check_step)

    def __call__(self, request: PlanRequest) -> PlanOutcome:
        key = (self.map_url, self.vessel, self.settings, self.defaults, request)
        if key not in _PLANS:
            if len(_PLANS) >= _MAX_PLANS:
                _PLANS.pop(next(iter(_PLANS)))
            _PLANS[key] = self._plan(request)
        return _PLANS[key]

    def _plan(self, request: PlanRequest) -> PlanOutcome:
        try:
            planned = solve_request(self.context, request, self.settings, self.defaults, self.vessel)
        except PlanningError as exc:
            return PlanOutcome(False, -1, exc.status.name, str(exc))
        result = planned.result
        if not result.solved:
            return PlanOutcome(False, -1, result.status.name, result.message, limits=planned.limits,
                               planning_time=result.planning_time)
        times, states = sampled_path(result, self.defaults)
        times = np.array([int(round(float(t) * 1e9)) * 1e-9 for t in times])   # as pose stamps carry them
        points = np.ascontiguousarray(states[:, :2])
        speeds, yaw_rates = np.ascontiguousarray(states[:, 3]), np.ascontiguousarray(states[:, 4])
        for a in (times, points, speeds, yaw_rates):
            a.setflags(write=False)
        return PlanOutcome(True, 0, result.status.name, "; ".join(planned.notes), points, times, speeds,
                           yaw_rates, planned.limits, result.planning_time, path_length=float(result.path_length))
