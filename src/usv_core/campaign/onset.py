"""Fault onsets placed on a path scenario's plan: where on the planned route a fault strikes, and on
which side, as a `distance>=D` trigger of the fault injector (D: travelled distance, m).

* `min_clearance`: the plan's pose of least clearance (distance from the planned position to the
  nearest occupied cell, m), D = its distance along the plan minus `lead` m;
* `tightest_turn`: the plan's pose of largest curvature |w| / v (v > MIN_TURN_SPEED; among poses
  of equal curvature, the one in the turn with the largest heading change, the first of them),
  D = its distance along the plan minus `lead`;
* side `toward_obstacle`: the thruster on the side of the nearest obstacle at that pose (left of
  the planned heading: the left thruster) - losing thrust on a side yaws the hull towards it.

The plan is the scenario's first one (usv_core.scenario_plan: its mission manager's first request,
or its `plan_request`), the same the run then tracks: D is reproducible from the spec and seed.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from usv_core.campaign.spec import CampaignError
from usv_core.maps.occupancy import OccupancyMap
from usv_core.dynamics import odometry_view
from usv_core.mission_manager import MissionConfig, MissionManager, PlanOutcome, Request
from usv_core.plant import PlantConfig
from usv_core.scenario_plan import ScenarioPlanner, plan_request_of

MIN_TURN_SPEED = 0.05   # m/s: curvature is not measured below it (a turn on the spot has no radius)
TURN_TOLERANCE = 1e-6   # 1/m: curvatures this close count as equal


def base_plan(scenario, vessel) -> tuple[PlanOutcome, OccupancyMap]:
    """(the scenario's first plan, its chart as /map carries it); CampaignError if it fails."""
    planner = ScenarioPlanner(scenario, vessel)
    if "mission_manager" in scenario.raw:
        manager = MissionManager(scenario.config(MissionConfig, "mission_manager"), vessel)
        x0 = np.array(scenario.config(PlantConfig, "plant_simulator").initial_state, dtype=float)
        request = next(a.request for a in manager.on_odometry(0, odometry_view(x0)) if isinstance(a, Request))
    elif "plan_request" in scenario.raw:
        request = plan_request_of(scenario)
    else:
        raise CampaignError(f"scenario {scenario.name}: a plan onset rule needs a path scenario "
                            "(a mission_manager or plan_request section)")
    plan = planner(request)
    if not plan.ok:
        raise CampaignError(f"scenario {scenario.name}: its first plan failed ({plan.status}: {plan.message})")
    return plan, planner.chart


def travelled(plan: PlanOutcome) -> np.ndarray:
    """Distance (m) along the plan at each pose (sum of the chords)."""
    d = np.hypot(*np.diff(np.asarray(plan.points), axis=0).T)
    return np.concatenate(([0.0], np.cumsum(d)))


def onset_pose(rule: str, plan: PlanOutcome, chart: OccupancyMap) -> int:
    """Index of the plan pose the rule names."""
    pts = np.asarray(plan.points)
    if rule == "min_clearance":
        return int(np.argmin(chart.clearance(pts)))
    if rule == "tightest_turn":
        v, w = np.asarray(plan.speeds), np.asarray(plan.yaw_rates)
        kappa = np.where(v > MIN_TURN_SPEED, np.abs(w) / np.maximum(v, MIN_TURN_SPEED), 0.0)
        if not kappa.max() > 0.0:
            raise CampaignError("tightest_turn: the plan has no turn")
        tight = np.flatnonzero(kappa >= kappa.max() - TURN_TOLERANCE)
        turns = _turns(w)
        heading = np.unwrap(_headings(pts))
        change = {k: abs(heading[min(b, len(heading) - 1)] - heading[a]) for k, (a, b) in enumerate(turns)}
        owner = [next(k for k, (a, b) in enumerate(turns) if a <= i < b) for i in tight]
        best = max(set(owner), key=lambda k: change[k])
        return int(tight[owner.index(best)])
    raise CampaignError(f"unknown onset rule {rule!r}")


def onset_distance(rule: str, lead: float, plan: PlanOutcome, chart: OccupancyMap) -> tuple[float, int]:
    """(trigger distance D >= 0 m, pose index) of an onset rule with `lead` m."""
    i = onset_pose(rule, plan, chart)
    return max(float(travelled(plan)[i]) - float(lead), 0.0), i


def obstacle_side(plan: PlanOutcome, chart: OccupancyMap, index: int) -> str:
    """'left' or 'right': the side of the planned heading at pose `index` the nearest obstacle is on."""
    pts = np.asarray(plan.points)
    blocked = np.argwhere(chart.blocked)
    if len(blocked) == 0:
        raise CampaignError("toward_obstacle: the chart has no obstacle")
    centres = chart.cell_centers(blocked[:, 1], blocked[:, 0])
    _, j = cKDTree(centres).query(pts[index])
    heading = _headings(pts)[index]
    d = centres[j] - pts[index]
    cross = math.cos(heading) * d[1] - math.sin(heading) * d[0]
    return "left" if cross > 0.0 else "right"


def _headings(pts: np.ndarray) -> np.ndarray:
    d = np.diff(pts, axis=0)
    h = np.arctan2(d[:, 1], d[:, 0])
    return np.append(h, h[-1]) if len(h) else np.zeros(len(pts))


def _turns(w: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index ranges of the plan's turns (runs of |w| > 0)."""
    turning = np.abs(w) > 1e-9
    edges = np.flatnonzero(np.diff(np.concatenate(([0], turning.astype(int), [0]))))
    return list(zip(edges[::2], edges[1::2]))
