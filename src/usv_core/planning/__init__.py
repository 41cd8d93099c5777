"""Sampling-based planners of the paper (SPEC §2-3), OMPL-shaped and ROS-free.

    ctx = PlanningContext(occ_map)                       # validity checker, model, steering
    problem = ProblemDefinition.create(start_xy, yaw, speed, goal_xy, radius, ctx.limits)
    planner = make_planner("kino_rrt_star_smart", ctx, problem, settings, seed=7)
    result = planner.solve(Termination(max_iterations=5000, time_limit=5.0))
    result.status, result.trajectory, result.path_length, result.path_cost, result.seed

Planners: `rrt_star`, `rrt_star_smart` (geometric), `kino_rrt_star`, `kino_rrt_star_smart`; each
is a planner class (its steps around the tree), a tree growth (Alg. 1) and a sampler, composed in
`planner_variants` below.
"""
from __future__ import annotations

from usv_core.planning.base import PlannerSettings, PlanningContext, PlanResult, Planner  # noqa: F401
from usv_core.planning.cost import CostWeights  # noqa: F401
from usv_core.planning.errors import (InvalidRequestError, PlannerStatus, PlanningError,  # noqa: F401
                                      UnknownPlannerError)
from usv_core.planning.problem import GoalRegion, ProblemDefinition  # noqa: F401
from usv_core.planning.termination import Termination, TerminationReason  # noqa: F401
from usv_core.planning.trajectory import Trajectory  # noqa: F401


PLANNER_NAMES = ("kino_rrt_star_smart", "kino_rrt_star", "rrt_star_smart", "rrt_star")


def planner_variants(tree_growth: str = "rrt_star") -> dict[str, tuple[type[Planner], type, type]]:
    """What each planner runs: name -> (planner class: its steps around the tree growth, tree
    growth of Algorithm 1, the sampler the growth draws from). `tree_growth` (PlannerSettings)
    picks the proposed planner's sampler. (Imported lazily to keep this package light.)"""
    from usv_core.planning.kino_rrt_star import KinoRRTStar, KinoRRTStarGrowth
    from usv_core.planning.kino_rrt_star_smart import KinoRRTStarSmart
    from usv_core.planning.rrt_star import RRTStar, RRTStarGrowth, UniformSampler
    from usv_core.planning.rrt_star_smart import BeaconSampler, RRTStarSmart
    proposed_sampler = {"rrt_star": UniformSampler, "rrt_star_smart": BeaconSampler}[tree_growth]
    return {
        # Song et al. 2023, Alg. 1-3: Alg. 2 + Alg. 3 on the geometric RRT* tree
        "kino_rrt_star_smart": (KinoRRTStarSmart, RRTStarGrowth, proposed_sampler),
        # Zheng et al. [14]: RRT* with TPBVP edges
        "kino_rrt_star": (KinoRRTStar, KinoRRTStarGrowth, UniformSampler),
        # Nasir et al. 2013: beacon-biased sampling, shortcut path
        "rrt_star_smart": (RRTStarSmart, RRTStarGrowth, BeaconSampler),
        # Karaman & Frazzoli 2011
        "rrt_star": (RRTStar, RRTStarGrowth, UniformSampler),
    }


def make_planner(name: str, context: PlanningContext, problem: ProblemDefinition,
                 settings: PlannerSettings | None = None, seed: int = 0) -> Planner:
    """The planner registered as `name`; raises UnknownPlannerError naming the valid names."""
    if name not in PLANNER_NAMES:
        raise UnknownPlannerError(f"unknown planner {name!r}; one of: {', '.join(PLANNER_NAMES)}")
    settings = (settings or PlannerSettings()).validate()
    planner, growth, sampler = planner_variants(settings.tree_growth)[name]
    return planner(context, problem, settings, seed, name=name, growth=growth, sampler=sampler)
