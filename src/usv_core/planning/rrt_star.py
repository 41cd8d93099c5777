"""RRT* (Karaman & Frazzoli 2011), geometric, on positions: the tree growth of the paper's
Algorithm 1 (`RRTStarGrowth`, also the proposed planner's and RRT*-smart's), its uniform
Random_Sampling (`UniformSampler`) and the first baseline of Table 1 (`RRTStar`).

Per iteration: Random_Sampling (the handed-in sampler; here uniform in the map bounds, the goal
position with probability goal_bias) -> Nearest_Neighbor -> steer (at most max_step m) ->
Obstacle_free (motion check) -> Parent (choose_parent: the near vertex minimising cost-to-come +
distance among collision-free connections) -> insert -> rewire (near vertices re-parented through
x_new when shorter). The cost is path length; the tree keeps growing to K samples unless
stop_at_first_solution (Alg. 1, line 12-13 "Break").

The geometric result is returned as its polyline timed at the cruise speed (Trajectory with
kinodynamic = False).
"""
from __future__ import annotations

import time

import numpy as np

from usv_core.planning.base import Planner, PlanResult, TreeGrowth
from usv_core.planning.cost import path_cost
from usv_core.planning.errors import PlannerStatus
from usv_core.planning.termination import Termination, TerminationReason
from usv_core.planning.trajectory import Trajectory
from usv_core.planning.tree import Tree


_BLOCK = 4096  # uniform samples drawn per Generator call


class UniformSampler:
    """Random_Sampling: uniform in the map bounds, the goal position with probability goal_bias.

    Random numbers come from the planner's seeded Generator in blocks (one call per _BLOCK
    samples), drawn when the first sample of a block is needed.
    """

    def __init__(self, planner: Planner):
        self.rng = planner.rng
        self.space = planner.space
        self.goal = planner.goal
        self.goal_bias = planner.settings.goal_bias
        self.beacons = np.zeros((0, 2))   # uniform sampling places no beacons
        self._u = np.zeros((0, 3))
        self._k = _BLOCK

    def random_sampling(self, growth: TreeGrowth) -> tuple[float, float]:
        if self._k == _BLOCK:
            self._u = self.rng.random((_BLOCK, 3))
            self._k = 0
        u = self._u[self._k]
        self._k += 1
        if u[0] < self.goal_bias:
            return self.goal.x, self.goal.y
        s = self.space
        return s.x_min + u[1] * (s.x_max - s.x_min), s.y_min + u[2] * (s.y_max - s.y_min)

    def on_new_vertex(self, growth: TreeGrowth) -> None:
        """Nothing to update."""


class RRTStarGrowth(TreeGrowth):
    """Alg. 1: the geometric RRT* loop on positions, sampling from the handed-in sampler."""

    def grow(self, termination: Termination) -> TerminationReason:
        """Grow the RRT* tree until the termination condition fires; returns why it stopped."""
        start = np.asarray(self.planner.problem.start[:2], dtype=float)
        self.tree = Tree(min(termination.max_iterations, 20_000) + 2, start)
        tree = self.tree
        eta = self.settings.max_step
        goal = self.goal
        while True:
            reason = termination.reason(self.iterations)
            if reason is not None:
                return reason
            self.iterations += 1
            steered = tree.steer(*self.sampler.random_sampling(self), eta)   # Nearest_Neighbor, at most eta away
            if steered is None:
                continue
            i_nearest, xr, yr, dist = steered
            px, py = tree.pos[i_nearest]
            if not self.validity.segment_valid((px, py), (xr, yr)):   # Obstacle_free
                continue
            near, d2 = tree.near(xr, yr, self.near_radius(tree.n + 1))
            parent, cost = self.choose_parent(near, np.sqrt(d2), i_nearest, dist, (xr, yr))
            i_new = tree.add((xr, yr), parent, cost)
            self.rewire(near, np.sqrt(d2), i_new)
            if (xr - goal.x) ** 2 + (yr - goal.y) ** 2 <= goal.radius ** 2:
                self.reached_goal(i_new)
                if self.settings.stop_at_first_solution:
                    return TerminationReason.ITERATIONS
            self.sampler.on_new_vertex(self)

    def choose_parent(self, near: np.ndarray, dist: np.ndarray, i_nearest: int, d_nearest: float, x_new):
        """Parent: the near vertex of least cost-to-come + distance with a free connection."""
        tree = self.tree
        best, best_cost = i_nearest, tree.cost[i_nearest] + d_nearest
        if len(near) == 0:
            return best, best_cost
        costs = tree.cost[near] + dist
        for j in np.argsort(costs):
            if costs[j] >= best_cost:
                break
            cand = int(near[j])
            if cand == i_nearest or self.validity.segment_valid(tree.pos[cand], x_new):
                return cand, float(costs[j])
        return best, float(best_cost)

    def rewire(self, near: np.ndarray, dist: np.ndarray, i_new: int) -> None:
        """Re-parent near vertices through x_new when that shortens their cost-to-come."""
        tree = self.tree
        c_new = tree.cost[i_new]
        through = c_new + dist
        better = through < tree.cost[near] - 1e-9
        better &= near != tree.parent[i_new]
        if not better.any():
            return
        cand = near[better]
        ok = self.validity.segments_valid(np.broadcast_to(tree.pos[i_new], (len(cand), 2)), tree.pos[cand])
        for j, c in zip(cand[ok], through[better][ok]):
            tree.reparent(int(j), i_new, float(c))


class RRTStar(Planner):
    """The grown tree's best path to the goal region, as a polyline timed at the cruise speed."""

    kinodynamic = False

    def solution(self, termination: Termination, reason: TerminationReason, display: dict) -> PlanResult:
        t1 = time.perf_counter()
        tree = self.growth.tree
        path = self.final_geometric_path(tree.pos[tree.path(self.growth.best_goal_vertex())])
        traj = Trajectory.from_polyline(path, self.limits.cruise_speed, self.problem.start[2])
        cost = path_cost(traj.waypoints, traj.edge_durations, self.weights)
        display["phase_times"]["path_extraction"] = time.perf_counter() - t1
        return self._result(PlannerStatus.EXACT_SOLUTION,
                            f"geometric path of {len(path)} vertices (not kinodynamically checked)",
                            trajectory=traj, path_cost=cost, termination=reason,
                            goal_distance=float(self.goal.distance(path[-1])[0]), geometric_path=path, **display)

    def final_geometric_path(self, path: np.ndarray) -> np.ndarray:
        """The returned path (RRT*-smart shortcuts it)."""
        return path
