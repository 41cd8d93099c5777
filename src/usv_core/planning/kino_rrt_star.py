"""Kino-RRT* (Zheng et al., the paper's ref. [14]): kinodynamic RRT* with a reduced sampling
dimension - the baseline of Table 1.

Samples are positions only; a vertex's heading and speed are those its incoming edge arrives
with. Every edge is a TPBVP of the SPEC §2 model (steering.py), and the tree cost is eq. 11-12
summed over the edges:

* extend: steer from the nearest vertex (Euclidean) to the sample clipped at max_step: a
  free-heading TPBVP (turn + straight, arriving at cruise speed), collision-checked;
* choose_parent: free-heading TPBVPs from the near vertices whose cost lower bound (eq. 12 with
  the time at v_max) beats the current best, solved as one batch; the cheapest collision-free
  one becomes the parent;
* rewire: full-state TPBVPs (turn + straight + turn, arriving with the near vertex's exact
  heading and speed, so its subtree stays valid) from x_new to the near vertices whose lower
  bound improves on their cost; collision-free improvements are re-parented and the cost change
  propagated down their subtrees.

The TPBVP per candidate edge is what makes it expensive (the paper's point); the lower-bound
pruning and the batched solves keep it as fast as this code base allows. `KinoRRTStarGrowth` grows
the tree; `KinoRRTStar` returns the cheapest goal vertex's chain of edges (`connect_goal`).
"""
from __future__ import annotations

import numpy as np

from usv_core.planning.base import Planner, PlanResult, TreeGrowth
from usv_core.planning.cost import cost_lower_bound, path_cost
from usv_core.planning.errors import PlannerStatus
from usv_core.planning.steering import EdgeBatch
from usv_core.planning.termination import Termination, TerminationReason
from usv_core.planning.trajectory import Trajectory
from usv_core.planning.tree import KinoTree


class KinoRRTStarGrowth(TreeGrowth):
    """Kino-RRT*'s tree growth: RRT* with TPBVP edges on a KinoTree, sampling from the handed-in
    sampler (uniform: RRT*-smart's BeaconSampler re-parents along straight chords)."""

    def grow(self, termination: Termination) -> TerminationReason:
        p = self.planner
        start = np.asarray(p.problem.start, dtype=float)
        self.tree = KinoTree(min(termination.max_iterations, 20_000) + 2, start)
        tree = self.tree
        eta = self.settings.max_step
        steering = p.steering
        while True:
            reason = termination.reason(self.iterations)
            if reason is not None:
                return reason
            if self.goal_vertices and self.settings.stop_at_first_solution:
                return TerminationReason.ITERATIONS
            self.iterations += 1
            steered = tree.steer(*self.sampler.random_sampling(self), eta)   # Nearest_Neighbor, at most eta away
            if steered is None:
                continue
            i_nearest, xr, yr, _ = steered
            target = np.array([[xr, yr]])
            edge = steering.connect(tree.states([i_nearest]), target)          # extend (TPBVP)
            if not (edge.ok[0] and p.edges_collision_free(edge)[0]):
                continue
            best_cost = tree.cost[i_nearest] + p.edge_costs(edge)[0]
            near, _ = tree.near(xr, yr, self.near_radius(tree.n + 1))
            parent, edge, best_cost = self.choose_parent(near, i_nearest, edge, best_cost, target)
            i_new = tree.add_state(edge.end_states()[0, :4], parent, best_cost, _edge_row(edge))
            self.rewire(near, i_new)
            if self.goal.contains(target)[0]:
                self.reached_goal(i_new)
            self.sampler.on_new_vertex(self)

    def choose_parent(self, near, i_nearest, edge, best_cost, target):
        """The near vertex of least cost-to-come + eq. 12 edge cost with a feasible, free edge."""
        p, tree = self.planner, self.tree
        cand = near[near != i_nearest]
        if len(cand) == 0:
            return i_nearest, edge, best_cost
        lb = tree.cost[cand] + cost_lower_bound(tree.pos[cand], tree.theta[cand], target, p.limits.v_max,
                                                p.weights)
        cand = cand[lb < best_cost]
        if len(cand) == 0:
            return i_nearest, edge, best_cost
        edges = p.steering.connect(tree.states(cand), target)
        total = np.where(edges.ok, tree.cost[cand] + p.edge_costs(edges), np.inf)
        order = np.argsort(total)
        order = order[total[order] < best_cost]
        if len(order) == 0:
            return i_nearest, edge, best_cost
        free = p.edges_collision_free(edges.take(order))
        if not free.any():
            return i_nearest, edge, best_cost
        j = order[int(np.argmax(free))]          # cheapest collision-free
        return int(cand[j]), edges.take([j]), float(total[j])

    def rewire(self, near, i_new: int) -> None:
        """Re-parent near vertices through x_new with full-state TPBVPs when that is cheaper."""
        p, tree = self.planner, self.tree
        cand = near[(near != tree.parent[i_new]) & (near != i_new)]
        if len(cand) == 0:
            return
        c_new = tree.cost[i_new]
        p_new = tree.pos[i_new]
        lb = c_new + cost_lower_bound(np.broadcast_to(p_new, (len(cand), 2)), np.full(len(cand), tree.theta[i_new]),
                                      tree.pos[cand], p.limits.v_max, p.weights)
        cand = cand[lb < tree.cost[cand] - 1e-9]
        if len(cand) == 0:
            return
        edges = p.steering.connect(tree.states([i_new]), tree.pos[cand], target_theta=tree.theta[cand],
                                   target_speed=tree.speed[cand], exact_speed=True)
        through = c_new + p.edge_costs(edges)
        better = edges.ok & (through < tree.cost[cand] - 1e-9)
        if not better.any():
            return
        idx = np.flatnonzero(better)
        free = p.edges_collision_free(edges.take(idx))
        for j in idx[free]:
            v = int(cand[j])
            tree.reparent(v, i_new, float(through[j]))
            tree.edge[v] = _edge_row(edges.take([j]))


class KinoRRTStar(Planner):
    """The cheapest goal vertex that can stop in the goal region, as its chain of TPBVP edges."""

    kinodynamic = True

    def solution(self, termination: Termination, reason: TerminationReason, display: dict) -> PlanResult:
        solution = self.connect_goal()
        if solution is None:
            return self._result(PlannerStatus.NO_SOLUTION,
                                f"{len(self.growth.goal_vertices)} vertices reached the goal region but none "
                                "can stop there without a collision", termination=reason, **display)
        edges, path_idx = solution
        traj = Trajectory.from_phases(self.problem.start_state, [self.steering.phases(e, 0) for e in edges],
                                      self.limits.v_max, self.limits.w_max)
        cost = path_cost(traj.waypoints, traj.edge_durations, self.weights)
        end = traj.knot_states[-1]
        return self._result(PlannerStatus.EXACT_SOLUTION, f"{len(edges)} kinodynamic edges",
                            trajectory=traj, path_cost=cost, termination=reason,
                            geometric_path=self.growth.tree.pos[path_idx],
                            goal_distance=float(self.goal.distance(end[:2])[0]), **display)

    # --- solution ----------------------------------------------------------------------------------------
    def connect_goal(self):
        """(edges, vertex path) to the cheapest goal vertex that can stop in the goal region (when
        stop_at_goal, the last edge is re-solved arriving at rest); None when none can."""
        tree = self.growth.tree
        goal_idx = np.asarray(self.growth.goal_vertices)
        for g in goal_idx[np.argsort(tree.cost[goal_idx])]:
            path = tree.path(int(g))
            edges = [self.tree_edge(v) for v in path[1:]]
            if self.settings.stop_at_goal:
                last = self.steering.connect(tree.states([path[-2]]), tree.pos[[path[-1]]], target_speed=0.0,
                                             exact_speed=True)
                if not (last.ok[0] and self.edges_collision_free(last)[0]
                        and self.goal.contains(np.array([[last.x1[0], last.y1[0]]]))[0]):
                    continue
                edges[-1] = last
            return edges, path
        return None

    def tree_edge(self, v: int) -> EdgeBatch:
        """The stored edge from v's parent to v as a one-row EdgeBatch."""
        tree = self.growth.tree
        p = int(tree.parent[v])
        d1, length, vm, v1, d2, duration = tree.edge[v]
        one = lambda x: np.array([x], dtype=float)  # noqa: E731
        return EdgeBatch(x0=one(tree.pos[p, 0]), y0=one(tree.pos[p, 1]), th0=one(tree.theta[p]),
                         v0=one(tree.speed[p]), d1=one(d1), length=one(length), vm=one(vm), v1=one(v1),
                         d2=one(d2), duration=one(duration), x1=one(tree.pos[v, 0]), y1=one(tree.pos[v, 1]),
                         th1=one(tree.theta[v]), ok=np.array([True]))


def _edge_row(edge: EdgeBatch) -> list[float]:
    return [float(edge.d1[0]), float(edge.length[0]), float(edge.vm[0]), float(edge.v1[0]),
            float(edge.d2[0]), float(edge.duration[0])]
