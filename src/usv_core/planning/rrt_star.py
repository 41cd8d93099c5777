"""RRT* (Karaman & Frazzoli 2011), geometric, on positions: the tree growth of the paper's
Algorithm 1 and the first baseline of Table 1.

Per iteration: Random_Sampling (uniform in the map bounds, the goal position with probability
goal_bias) -> Nearest_Neighbor -> steer (at most max_step m) -> Obstacle_free (motion check) ->
Parent (choose_parent: the near vertex minimising cost-to-come + distance among collision-free
connections) -> insert -> rewire (near vertices re-parented through x_new when shorter). The cost
is path length; the tree keeps growing to K samples unless stop_at_first_solution (Alg. 1, line
12-13 "Break").

The geometric result is returned as its polyline timed at the cruise speed (Trajectory with
kinodynamic = False).
"""
from __future__ import annotations

import math
import time

import numpy as np

from usv_core.planning.base import Planner, PlannerStatus, PlanResult
from usv_core.planning.cost import path_cost
from usv_core.planning.termination import Termination, TerminationReason
from usv_core.planning.trajectory import Trajectory
from usv_core.planning.tree import Tree

class RRTStar(Planner):
    name = "rrt_star"
    kinodynamic = False

    # --- Planner ---------------------------------------------------------------------------------
    def _solve(self, termination: Termination) -> PlanResult:
        t0 = time.perf_counter()
        reason = self.grow_tree(termination)
        t1 = time.perf_counter()
        goal_vertex = self.best_goal_vertex()
        if goal_vertex < 0:
            return self.failure(reason, self.closest_goal_distance(), phase_times={"tree_growth": t1 - t0},
                                **self.display())
        path = self.tree.pos[self.tree.path(goal_vertex)]
        path = self.final_geometric_path(path)
        traj = Trajectory.from_polyline(path, self.limits.cruise_speed, self.problem.start[2])
        cost = path_cost(traj.waypoints, traj.edge_durations, self.weights)
        return self._result(PlannerStatus.EXACT_SOLUTION,
                            f"geometric path of {len(path)} vertices (not kinodynamically checked)",
                            trajectory=traj, path_cost=cost, termination=reason,
                            goal_distance=float(self.goal.distance(path[-1])[0]), geometric_path=path,
                            phase_times={"tree_growth": t1 - t0, "path_extraction": time.perf_counter() - t1},
                            **self.display())

    def final_geometric_path(self, path: np.ndarray) -> np.ndarray:
        """Hook: RRT*-smart returns its optimised path."""
        return path

    def display(self) -> dict:
        return {"tree_edges": self.tree.edges(), "tree_size": self.tree.n,
                "beacons": np.asarray(getattr(self, "beacons", np.zeros((0, 2))))}

    # --- Alg. 1: tree growth ---------------------------------------------------------------------
    def grow_tree(self, termination: Termination) -> TerminationReason:
        """Grow the RRT* tree until the termination condition fires; returns why it stopped."""
        start = np.asarray(self.problem.start[:2], dtype=float)
        self.tree = Tree(min(termination.max_iterations, 20_000) + 2, start)
        self.goal_vertices: list[int] = []   # (a start in the goal region is handled by Planner.solve)
        tree = self.tree
        eta = self.settings.max_step
        while True:
            reason = termination.reason(self.iterations)
            if reason is not None:
                return reason
            self.iterations += 1
            steered = tree.steer(*self.random_sampling(), eta)   # Nearest_Neighbor, at most eta away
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
            if (xr - self.goal.x) ** 2 + (yr - self.goal.y) ** 2 <= self.goal.radius ** 2:
                self.goal_vertices.append(i_new)
                if self.first_solution_iteration is None:
                    self.first_solution_iteration = self.iterations
                if self.settings.stop_at_first_solution:
                    return TerminationReason.ITERATIONS
            self.on_iteration_end()

    def random_sampling(self) -> tuple[float, float]:
        """Random_Sampling: uniform in the map bounds, the goal with probability goal_bias."""
        return self.uniform_sampling()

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

    def on_iteration_end(self) -> None:
        """Hook after every added vertex (RRT*-smart: path optimisation on improvement)."""

    # --- solution queries --------------------------------------------------------------------------
    def best_goal_vertex(self) -> int:
        """The goal-region vertex of least cost-to-come, or -1 when none."""
        if not self.goal_vertices:
            return -1
        idx = np.asarray(self.goal_vertices)
        return int(idx[np.argmin(self.tree.cost[idx])])

    def closest_goal_distance(self) -> float:
        return float(math.sqrt(self.tree.sq_distances(self.goal.x, self.goal.y).min()))
