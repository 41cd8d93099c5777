"""Sampling-based planners of the paper (SPEC §2-3), OMPL-shaped and ROS-free.

    ctx = PlanningContext(occ_map)                       # validity checker, model, steering
    problem = ProblemDefinition.create(start_xy, yaw, speed, goal_xy, radius, ctx.limits)
    planner = make_planner("kino_rrt_star_smart", ctx, problem, settings, seed=7)
    result = planner.solve(Termination(max_iterations=5000, time_limit=5.0))
    result.status, result.trajectory, result.path_length, result.path_cost, result.seed

Planners: `rrt_star`, `rrt_star_smart` (geometric), `kino_rrt_star`, `kino_rrt_star_smart`.
"""
from __future__ import annotations

from usv_core.planning.base import PlannerSettings, PlanningContext, PlanResult, Planner  # noqa: F401
from usv_core.planning.cost import CostWeights  # noqa: F401
from usv_core.planning.errors import (InvalidRequestError, PlannerStatus, PlanningError,  # noqa: F401
                                      UnknownPlannerError)
from usv_core.planning.problem import GoalRegion, ProblemDefinition  # noqa: F401
from usv_core.planning.termination import Termination, TerminationReason  # noqa: F401
from usv_core.planning.trajectory import Trajectory  # noqa: F401


def planner_classes() -> dict[str, type[Planner]]:
    """Name -> class of every planner (imported lazily to keep this package light)."""
    from usv_core.planning.kino_rrt_star import KinoRRTStar
    from usv_core.planning.kino_rrt_star_smart import KinoRRTStarSmart
    from usv_core.planning.rrt_star import RRTStar
    from usv_core.planning.rrt_star_smart import RRTStarSmart
    return {cls.name: cls for cls in (KinoRRTStarSmart, KinoRRTStar, RRTStarSmart, RRTStar)}


PLANNER_NAMES = ("kino_rrt_star_smart", "kino_rrt_star", "rrt_star_smart", "rrt_star")


def make_planner(name: str, context: PlanningContext, problem: ProblemDefinition,
                 settings: PlannerSettings | None = None, seed: int = 0) -> Planner:
    """The planner registered as `name`; raises UnknownPlannerError naming the valid names."""
    classes = planner_classes()
    if name not in classes:
        raise UnknownPlannerError(f"unknown planner {name!r}; one of: {', '.join(PLANNER_NAMES)}")
    return classes[name](context, problem, settings, seed)
