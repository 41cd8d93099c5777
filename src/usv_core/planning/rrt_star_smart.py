"""RRT*-Smart (Nasir, Islam et al. 2013), geometric: RRT* plus

* path optimisation by the triangular inequality (`path_optimization`, the paper's Algorithm 2
  lines 1-11): walk the path from the start; while the next vertex is visible from s_begin,
  skip it; when it is not, keep the previous vertex and make it the new s_begin. The kept
  vertices are the beacons. In the tree, every kept vertex is re-parented to the previous one,
  so the shortcut is kept by the tree (and the subtrees' costs drop with it);
* intelligent sampling (`BeaconSampler`, handed to RRT*'s tree growth): once the first path is
  found (iteration n_init), every b-th iteration (b = `bias_ratio`) samples uniformly in a disc
  of radius `beacon_radius` around a random beacon instead of the whole map. Whenever the best
  cost improves, the path is optimised again and the beacons move.

`path_optimization` is also the proposed planner's Algorithm 2 (kino_rrt_star_smart), whose
Algorithm 1 can grow its tree with this sampler (tree_growth = "rrt_star_smart").
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from usv_core.planning.base import Planner, TreeGrowth
from usv_core.planning.rrt_star import RRTStar, UniformSampler
from usv_core.planning.tree import Tree


def path_optimization(points: np.ndarray, visible: Callable[[np.ndarray, np.ndarray], bool]) -> list[int]:
    """Algorithm 2 (lines 1-11), triangular inequality: indices of the kept vertices ("beacons").

    `points` (N, 2) is a collision-free path (consecutive vertices visible from each other);
    `visible(a, b)` is the motion check. The first and last vertices are always kept.
    """
    n = len(points)
    if n <= 2:
        return list(range(n))
    keep = [0]
    s_begin = 0
    for i in range(1, n):
        if visible(points[s_begin], points[i]):
            continue
        s_end = max(i - 1, s_begin + 1)
        if s_end != s_begin:
            keep.append(s_end)
            s_begin = s_end
    if keep[-1] != n - 1:
        keep.append(n - 1)
    return keep


class BeaconSampler:
    """RRT*-smart's intelligent sampling, with the path optimisation on every improvement that
    places its beacons (so it needs the geometric tree, whose edges are straight chords)."""

    def __init__(self, planner: Planner):
        self.uniform = UniformSampler(planner)    # the iterations that are not biased
        self.rng = planner.rng
        self.space = planner.space
        self.segment_valid = planner.validity.segment_valid
        self.bias_ratio = planner.settings.bias_ratio
        self.beacon_radius = planner.settings.beacon_radius
        self.beacons = np.zeros((0, 2))
        self._best_cost = math.inf

    # --- intelligent sampling ---------------------------------------------------------------------
    def random_sampling(self, growth: TreeGrowth) -> tuple[float, float]:
        n_init = growth.first_solution_iteration
        if len(self.beacons) and n_init is not None and (growth.iterations - n_init) % self.bias_ratio == 0:
            return self.beacon_sampling()
        return self.uniform.random_sampling(growth)

    def beacon_sampling(self) -> tuple[float, float]:
        """A sample uniform in the disc of radius R_beacons around a random beacon."""
        b = self.beacons[int(self.rng.integers(len(self.beacons)))]
        p = self.space.sample_disc(self.rng, b, self.beacon_radius, 1)[0]
        return float(p[0]), float(p[1])

    # --- path optimisation on every improvement -------------------------------------------------------
    def on_new_vertex(self, growth: TreeGrowth) -> None:
        if not growth.goal_vertices:
            return
        best = growth.best_goal_vertex()
        if growth.tree.cost[best] < self._best_cost - 1e-6:
            self.optimize_tree_path(growth.tree, best)
            self._best_cost = float(growth.tree.cost[growth.best_goal_vertex()])

    def optimize_tree_path(self, tree: Tree, goal_vertex: int) -> list[int]:
        """path_optimization on the tree path to `goal_vertex`; re-parent the kept vertices and
        make the intermediate ones the beacons. Returns the kept tree indices."""
        path = tree.path(goal_vertex)
        kept = [path[i] for i in path_optimization(tree.pos[path], self.segment_valid)]
        for a, b in zip(kept[:-1], kept[1:]):
            if tree.parent[b] != a:
                c = tree.cost[a] + float(np.hypot(*(tree.pos[b] - tree.pos[a])))
                if c < tree.cost[b]:
                    tree.reparent(b, a, c)
        self.beacons = tree.pos[kept[1:-1]].copy()
        return kept


class RRTStarSmart(RRTStar):
    """RRT*'s result with the final path shortcut by path_optimization."""

    def final_geometric_path(self, path: np.ndarray) -> np.ndarray:
        keep = path_optimization(path, self.validity.segment_valid)
        return path[keep]
