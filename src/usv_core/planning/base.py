"""What the four planners share: the planning context (map, validity checker, model, steering),
the settings, the result, and the `solve(termination) -> result` skeleton (OMPL's Planner::solve
returning a PlannerStatus, errors.py)."""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from usv_core.maps.occupancy import OccupancyMap
from usv_core.params import check_params, param, section
from usv_core.planning.cost import CostWeights, edge_cost
from usv_core.planning.errors import InvalidRequestError, PlannerStatus
from usv_core.planning.kinodynamic_model import KinodynamicLimits
from usv_core.planning.problem import ProblemDefinition
from usv_core.planning.state_space import PositionSpace
from usv_core.planning.steering import SteeringFunction
from usv_core.planning.termination import Termination, TerminationReason
from usv_core.planning.trajectory import Trajectory
from usv_core.planning.tree import Tree
from usv_core.planning.validity import ValidityChecker
from usv_core.vessel import VesselConfig, load_vessel_config


#: tree_growth values: the sampler of the proposed planner's Alg. 1 (uniform / RRT*-smart's beacons).
TREE_GROWTHS = ("rrt_star", "rrt_star_smart")


@dataclasses.dataclass(frozen=True)
class PlannerSettings:
    """Tunable parameters of the planners (the planner node declares them under these names)."""

    max_step: float = param(50.0, "RRT steer range eta", unit="m", lo=0.1, hi=1e4)
    goal_bias: float = param(0.05, "Probability of sampling the goal position", lo=0.0, hi=0.99)
    near_radius_scale: float = param(1.0, "Multiplier of RRT*'s near radius gamma (the radius is "
                                     "capped at max_step)", lo=0.01, hi=100.0)
    stop_at_first_solution: bool = param(False, "Stop the tree growth when the goal region is first "
                                         "reached (Alg. 1 'Break') instead of using all K samples")
    weights: CostWeights = section(CostWeights, flat=True)   # omega1..omega3 of eq. 11-12
    cruise_speed: float = param(0.0, "Speed the steering drives at (0 = the vessel's v_max); at "
                                "most v_max", unit="m/s", lo=0.0, hi=100.0)
    stop_at_goal: bool = param(True, "Kinodynamic planners arrive in the goal region at rest")
    bias_ratio: int = param(10, "RRT*-smart b: every b-th sample after the first path is drawn "
                            "around a beacon", lo=1, hi=10_000)
    beacon_radius: float = param(10.0, "RRT*-smart beacon sampling radius R_beacons", unit="m",
                                 lo=0.01, hi=1e4)
    bias_constant: float = param(100.0, "B of eq. 10 (bias radius sqrt(|X_free| / (pi B n)))",
                                 lo=1e-6, hi=1e9)
    beacon_samples: int = param(20, "k of Alg. 3: intelligent biased samples per beacon", lo=0,
                                hi=10_000)
    feasible_point_attempts: int = param(60, "FindFeasiblePoint samples per unreachable beacon",
                                         lo=0, hi=10_000)
    tree_growth: str = param("rrt_star", "Sampling of the proposed planner's Alg. 1 tree: uniform "
                             "(rrt_star) or RRT*-smart's beacon-biased sampling (rrt_star_smart)",
                             choices=TREE_GROWTHS)
    post_processing_reserve: float = param(0.05, "Part of a finite time limit kept for the proposed "
                                           "planner's Alg. 2-3 (at most half the limit)", unit="s",
                                           lo=0.0, hi=10.0)

    def validate(self) -> "PlannerSettings":
        check_params(self, InvalidRequestError)
        return self


class PlanningContext:
    """Everything that depends only on the map and the vessel: built once per map."""

    def __init__(self, occ_map: OccupancyMap, vessel: VesselConfig | None = None,
                 check_step: float | None = None):
        vessel = vessel or load_vessel_config()
        self.map = occ_map
        self.vessel = vessel
        self.validity = ValidityChecker(occ_map, vessel.hull.radius + vessel.hull.safety_margin, check_step)
        self.space = PositionSpace.of_map(occ_map, self.validity.free_area)
        self.limits = KinodynamicLimits.from_planning(vessel.planning)   # cruise speed = v_max


@dataclasses.dataclass
class PlanResult:
    status: PlannerStatus
    message: str
    planner: str
    seed: int
    trajectory: Trajectory | None = None
    iterations: int = 0
    tpbvp_calls: int = 0
    planning_time: float = 0.0          # s, wall clock
    path_length: float = math.nan       # m, driven distance of the trajectory
    path_cost: float = math.nan         # eq. 11-12 summed over the trajectory's edges
    termination: TerminationReason | None = None
    first_solution_iteration: int | None = None
    tree_edges: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 4)))
    tree_size: int = 0
    beacons: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    geometric_path: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    goal_distance: float = math.nan     # m, closest approach to the goal position
    phase_times: dict = dataclasses.field(default_factory=dict)  # s per step (tree growth, Alg. 2, Alg. 3...)

    @property
    def solved(self) -> bool:
        return self.status.solved


class Planner:
    """Base class: validates the problem, grows the tree (Alg. 1), runs the variant's `solution`
    once a vertex reached the goal region, fills the result's common fields.

    The tree growth (Alg. 1, a TreeGrowth class) and the sampler it draws from are handed in; the
    registry (usv_core.planning.planner_variants) says which each planner name runs. Both are
    built with this planner, whose seeded Generator, context, problem and settings they share.
    """

    kinodynamic = False

    def __init__(self, context: PlanningContext, problem: ProblemDefinition,
                 settings: PlannerSettings | None = None, seed: int = 0, *, name: str,
                 growth: type[TreeGrowth], sampler: type):
        if isinstance(seed, bool) or int(seed) != seed or seed < 0:
            raise InvalidRequestError(f"seed must be an integer >= 0, got {seed!r}")
        self.name = name
        self.context = context
        self.problem = problem
        self.settings = (settings or PlannerSettings()).validate()
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.validity = context.validity
        self.space = context.space
        self.limits = KinodynamicLimits.from_planning(context.vessel.planning, self.settings.cruise_speed)
        self.steering = SteeringFunction(self.limits)
        self.weights = self.settings.weights
        self.goal = problem.goal
        self.sampler = sampler(self)
        self.growth = growth(self, self.sampler)

    # --- the OMPL-shaped entry point --------------------------------------------------------------
    def solve(self, termination: Termination) -> PlanResult:
        termination.start()
        t0 = time.perf_counter()
        invalid = self._check_start_goal()
        if invalid is not None:
            invalid.planning_time = time.perf_counter() - t0
            return invalid
        start_in_goal = bool(self.goal.contains([self.problem.start[:2]])[0])
        result = self._start_in_goal() if start_in_goal else None
        if result is None:
            result = self._plan(termination)
        result.planning_time = time.perf_counter() - t0
        result.iterations = self.growth.iterations
        result.tpbvp_calls = self.steering.calls
        result.first_solution_iteration = self.growth.first_solution_iteration
        if result.trajectory is not None:
            result.path_length = result.trajectory.length
        return result

    def _start_in_goal(self) -> PlanResult | None:
        """The start already lies in the goal region: stay there (at rest), or - kinodynamic, under
        way, stop_at_goal - brake straight ahead if that stays free and in the region; else None
        (plan normally)."""
        start = self.problem.start_state
        v0 = float(start[3])
        if not self.kinodynamic:
            traj = Trajectory.from_polyline(start[None, :2], self.limits.cruise_speed, float(start[2]))
        elif v0 == 0.0 or not self.settings.stop_at_goal:
            traj = Trajectory.from_phases(start, [], self.limits.v_max, self.limits.w_max)
        else:
            brake = -self.limits.a_min
            traj = Trajectory.from_phases(start, [[(v0 / brake, -brake, 0.0)]], self.limits.v_max,
                                          self.limits.w_max)
            end = traj.knot_states[-1]
            if not (self.validity.segment_valid(start[:2], end[:2]) and self.goal.contains([end[:2]])[0]):
                return None
        return self._result(PlannerStatus.EXACT_SOLUTION, "the start lies in the goal region",
                            trajectory=traj, path_cost=0.0 if len(traj.waypoints) < 2 else
                            float(edge_cost(traj.waypoints[:1, :2], traj.waypoints[:1, 2], traj.waypoints[1:, :2],
                                            traj.edge_durations, self.weights)[0]),
                            goal_distance=float(self.goal.distance(traj.knot_states[-1, :2])[0]))

    def _plan(self, termination: Termination) -> PlanResult:
        """Alg. 1, then the variant's `solution`; the failure result when no vertex reached the goal."""
        t0 = time.perf_counter()
        reason = self.growth.grow(termination.reserving(self.reserve(termination)))
        display = self.display()
        display["phase_times"] = {"tree_growth": time.perf_counter() - t0}
        if not self.growth.goal_vertices:
            return self.failure(reason, self.growth.closest_goal_distance(), **display)
        return self.solution(termination, reason, display)

    def reserve(self, termination: Termination) -> float:
        """Seconds of the time limit the tree growth leaves for `solution` (none here)."""
        return 0.0

    def solution(self, termination: Termination, reason: TerminationReason,
                 display: dict) -> PlanResult:  # pragma: no cover - abstract
        """The variant's steps after the tree growth (`display`: the tree, beacons, phase_times)."""
        raise NotImplementedError

    def _result(self, status: PlannerStatus, message: str, **kw) -> PlanResult:
        return PlanResult(status=status, message=message, planner=self.name, seed=self.seed, **kw)

    def _check_start_goal(self) -> PlanResult | None:
        sx, sy = self.problem.start[:2]
        gx, gy = self.goal.x, self.goal.y
        clearance = self.validity.required_clearance
        for what, (x, y), outside, occupied in (
                ("start", (sx, sy), PlannerStatus.START_OUTSIDE_MAP, PlannerStatus.START_OCCUPIED),
                ("goal", (gx, gy), PlannerStatus.GOAL_OUTSIDE_MAP, PlannerStatus.GOAL_OCCUPIED)):
            if not self.validity.in_map([(x, y)])[0]:
                return self._result(outside, f"{what} ({x:.2f}, {y:.2f}) m lies outside the map")
            if not self.validity.valid([(x, y)])[0]:
                return self._result(occupied, f"{what} ({x:.2f}, {y:.2f}) m is in an obstacle or closer than "
                                              f"{clearance:.2f} m (hull radius + safety margin) to one")
        return None

    # --- helpers shared by the planners ---------------------------------------------------------------
    def display(self) -> dict:
        """The grown tree and the sampler's beacons, for /planner/tree."""
        tree = self.growth.tree
        return {"tree_edges": tree.edges(), "tree_size": tree.n, "beacons": np.asarray(self.sampler.beacons)}

    def edges_collision_free(self, edges) -> np.ndarray:
        """Bool per steering edge (EdgeBatch): every point along it is valid."""
        if len(edges) == 0:
            return np.zeros(0, dtype=bool)
        pts, owner = self.steering.edge_points(edges, self.validity.check_step)
        return self.validity.owners_valid(self.validity.valid(pts), owner, len(edges))

    def edge_costs(self, edges) -> np.ndarray:
        """Eq. 12 of solved edges: chord, heading deviation at the start, TPBVP duration."""
        return edge_cost(np.column_stack((edges.x0, edges.y0)), edges.th0,
                         np.column_stack((edges.x1, edges.y1)), edges.duration, self.weights)

    def failure(self, reason: TerminationReason | None, goal_distance: float, **kw) -> PlanResult:
        """The result when the goal region was not reached: status from the termination reason."""
        where = f"closest approach {goal_distance:.1f} m from the goal (region radius {self.goal.radius:.1f} m)"
        iterations = self.growth.iterations
        if reason is TerminationReason.DEADLINE:
            return self._result(PlannerStatus.TIMEOUT, f"time limit reached after {iterations} "
                                f"iterations without reaching the goal region; {where}", termination=reason,
                                goal_distance=goal_distance, **kw)
        if reason is TerminationReason.CANCELED:
            return self._result(PlannerStatus.ABORT, f"canceled after {iterations} iterations",
                                termination=reason, goal_distance=goal_distance, **kw)
        status = PlannerStatus.APPROXIMATE_SOLUTION if math.isfinite(goal_distance) else PlannerStatus.NO_SOLUTION
        return self._result(status, f"no feasible path into the goal region within {iterations} "
                            f"iterations; {where}", termination=reason, goal_distance=goal_distance, **kw)


class TreeGrowth:
    """What both tree growths (Alg. 1) share: the goal-region bookkeeping and RRT*'s near radius.

    A subclass's `grow(termination)` builds `tree` and returns why it stopped; each iteration
    draws its sample from the sampler (`random_sampling(growth)`, called after the iteration count
    is incremented) and tells it of every added vertex (`on_new_vertex(growth)`).
    """

    def __init__(self, planner: Planner, sampler):
        self.planner = planner
        self.sampler = sampler
        self.settings = planner.settings
        self.validity = planner.validity
        self.space = planner.space
        self.goal = planner.goal
        self.tree: Tree | None = None
        self.goal_vertices: list[int] = []   # (a start in the goal region is handled by Planner.solve)
        self.iterations = 0
        self.first_solution_iteration: int | None = None

    def grow(self, termination: Termination) -> TerminationReason:  # pragma: no cover - abstract
        raise NotImplementedError

    def near_radius(self, n: int) -> float:
        """RRT*'s shrinking near radius gamma (log n / n)^(1/2), capped at the steer range."""
        gamma = self.settings.near_radius_scale * 2.0 * math.sqrt(1.5) * math.sqrt(self.space.free_area / math.pi)
        n = max(n, 2)
        return min(gamma * math.sqrt(math.log(n) / n), self.settings.max_step)

    def reached_goal(self, vertex: int) -> None:
        """Record a vertex in the goal region (and the iteration of the first one)."""
        self.goal_vertices.append(vertex)
        if self.first_solution_iteration is None:
            self.first_solution_iteration = self.iterations

    def best_goal_vertex(self) -> int:
        """The goal-region vertex of least cost-to-come, or -1 when none."""
        if not self.goal_vertices:
            return -1
        idx = np.asarray(self.goal_vertices)
        return int(idx[np.argmin(self.tree.cost[idx])])

    def closest_goal_distance(self) -> float:
        """Distance (m) from the goal position to the nearest vertex."""
        return float(math.sqrt(self.tree.sq_distances(self.goal.x, self.goal.y).min()))
