"""Kinodynamic RRT*-smart, the paper's proposed planner (Song et al. 2023, §2.3, Algorithms 1-3).

Algorithm 1 (tree growth): the geometric RRT* loop on positions (rrt_star.py's RRTStarGrowth),
by default with uniform sampling (`tree_growth = "rrt_star"`; `"rrt_star_smart"` hands it
RRT*-smart's beacon-biased BeaconSampler instead), over the whole budget K (or until the goal
region is reached with stop_at_first_solution).

Algorithm 2 (`path_optimization`): the triangular-inequality shortcut of the best path; the kept
vertices are the beacons b_0 = start, b_1 .. b_m (b_m in the goal region).

Algorithm 3 (`rewire_edges`): from s_begin = the start state, for each beacon b_i:

* TrajectoryFeasible(s_begin, b_i): the TPBVP (steering.py) from s_begin to b_i is solved, the
  edge is collision-checked, and - the paper's "checked for if it is Path Feasible to the other
  nodes" - the edge from the arrival state on to b_{i+1} must be feasible too (one-step look-
  ahead, so the chain never strands the vessel); the last edge must end in the goal region, at
  rest when stop_at_goal;
* if not: `find_feasible_point` samples points near b_i (radius growing to max_step) and keeps
  the feasible one of least cost; if none exists, the vessel arrives at b_i at rest (the same
  geometry with the straight's speed ramped down), from where it turns on the spot onto the
  beacon segment, which is collision-free - so the chain always completes;
* `intelligent_biased_sampling` draws k points around the current s_end within the bias radius of
  eq. 10, and `cost_judgement` keeps a point only if it lowers the cost (eq. 11-12: the edge from
  s_begin plus the look-ahead edge to b_{i+1});
* the edge s_begin -> s_end is committed and s_begin becomes its arrival state.

A finite time limit keeps `post_processing_reserve` s for Algorithms 2-3 (the tree growth stops
that much earlier), which then run to the end; a cancel (the node shutting down) is honoured
between the beacons of Algorithm 3 as during the tree growth: the result is ABORT.

Eq. 10, BiasRatio = f(n, |X_free|, B), is flattened in the available text ("n chi_free B"). Our
reading: BiasRatio = |X_free| / (B n) is the area (m^2) of the bias disc at the n-th biased
sample, i.e. radius r_n = sqrt(|X_free| / (pi B n)), clamped to [resolution, max_step]: the disc
shrinks as the samples accumulate (faster convergence for a larger B) and scales with the free
space.
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np

from usv_core.planning.base import Planner, PlanResult
from usv_core.planning.cost import path_cost
from usv_core.planning.errors import PlannerStatus
from usv_core.planning.rrt_star_smart import path_optimization
from usv_core.planning.steering import EdgeBatch
from usv_core.planning.termination import Termination, TerminationReason
from usv_core.planning.trajectory import Trajectory


class RewireFailure(Exception):
    """Internal: Algorithm 3 could not connect a beacon (message names it)."""


class RewireCanceled(Exception):
    """Internal: the cancel flag was set during Algorithm 3."""


class KinoRRTStarSmart(Planner):
    """Algorithm 2 on the grown tree's best path, then Algorithm 3 through its beacons."""

    kinodynamic = True

    def reserve(self, termination: Termination) -> float:
        """A finite time limit keeps post_processing_reserve s (tens of ms) for Algorithms 2-3."""
        return min(self.settings.post_processing_reserve, 0.5 * termination.time_limit)

    def solution(self, termination: Termination, reason: TerminationReason, display: dict) -> PlanResult:
        times = display["phase_times"]
        t1 = time.perf_counter()
        tree = self.growth.tree
        path = tree.pos[tree.path(self.growth.best_goal_vertex())]
        beacons = path[path_optimization(path, self.validity.segment_valid)]   # Algorithm 2
        t2 = time.perf_counter()
        times["path_optimization"] = t2 - t1
        display["beacons"] = beacons[1:]
        try:
            edges = self.rewire_edges(beacons, termination.cancel)   # Algorithm 3
        except RewireCanceled:
            return self.failure(TerminationReason.CANCELED, float(self.goal.distance(path[-1])[0]), **display)
        except RewireFailure as exc:
            return self._result(PlannerStatus.NO_SOLUTION, f"rewire_edges failed: {exc}", termination=reason,
                                geometric_path=beacons, **display)
        times["rewire_edges"] = time.perf_counter() - t2
        traj = Trajectory.from_phases(self.problem.start_state, [self.steering.phases(e, 0) for e in edges],
                                      self.limits.v_max, self.limits.w_max)
        cost = path_cost(traj.waypoints, traj.edge_durations, self.weights)
        end = traj.knot_states[-1]
        return self._result(PlannerStatus.EXACT_SOLUTION,
                            f"{len(edges)} kinodynamic edges through {len(beacons) - 2} beacons",
                            trajectory=traj, path_cost=cost, termination=reason, geometric_path=beacons,
                            goal_distance=float(self.goal.distance(end[:2])[0]), **display)

    # --- Algorithm 3 -----------------------------------------------------------------------------------
    def rewire_edges(self, beacons: np.ndarray, cancel: threading.Event | None = None) -> list[EdgeBatch]:
        """Kinodynamic edges through the beacons (b_0 = start); raises RewireFailure, or
        RewireCanceled when `cancel` is set before a beacon."""
        s_begin = np.asarray(self.problem.start, dtype=float)   # x, y, theta, v
        edges: list[EdgeBatch] = []
        m = len(beacons) - 1
        for i in range(1, m + 1):
            if cancel is not None and cancel.is_set():
                raise RewireCanceled
            target = beacons[i]
            nxt = beacons[i + 1] if i < m else None
            nxt_final = i + 1 == m
            best = self.trajectory_feasible(s_begin, target[None, :], nxt, nxt_final)
            if not best.feasible[0]:
                best = self.find_feasible_point(s_begin, target, nxt, nxt_final)
            if best is None:
                best = self.arrive_at_rest(s_begin, target, nxt, i)
            else:
                centre = np.array([best.edge.x1[0], best.edge.y1[0]])
                cands = self.intelligent_biased_sampling(centre)
                if len(cands):
                    best = self.cost_judgement(best, self.trajectory_feasible(s_begin, cands, nxt, nxt_final))
            edges.append(best.edge)
            s_begin = best.edge.end_states()[0, :4]
        return edges

    def trajectory_feasible(self, s_begin, targets: np.ndarray, nxt, nxt_final: bool = False) -> "_Candidates":
        """TPBVP + collision check of s_begin -> targets, and of the look-ahead edge to `nxt`
        (or, for the last edge, the goal region and stopping). Costs per eq. 11-12."""
        n = len(targets)
        final = nxt is None
        stop = final and self.settings.stop_at_goal
        edge = self.steering.connect(s_begin[None, :], targets, target_speed=0.0 if stop else None,
                                     exact_speed=stop)
        feasible = edge.ok.copy()
        feasible[feasible] &= self.edges_collision_free(edge.take(feasible))
        cost = np.full(n, np.inf)
        if final:
            feasible &= self.goal.contains(np.column_stack((edge.x1, edge.y1)))
            cost[feasible] = self.edge_costs(edge.take(feasible))
            return _Candidates(edge, feasible, cost)
        idx = np.flatnonzero(feasible)
        if len(idx):
            sub = edge.take(idx)
            stop_next = nxt_final and self.settings.stop_at_goal
            look = self.steering.connect(sub.end_states()[:, :4], nxt[None, :],
                                         target_speed=0.0 if stop_next else None, exact_speed=stop_next)
            ok = look.ok.copy()
            ok[ok] &= self.edges_collision_free(look.take(ok))
            feasible[idx] = ok
            good = idx[ok]
            cost[good] = self.edge_costs(edge.take(good)) + self.edge_costs(look.take(ok))
        return _Candidates(edge, feasible, cost)

    def find_feasible_point(self, s_begin, target: np.ndarray, nxt, nxt_final: bool) -> "_Candidates | None":
        """FindFeasiblePoint: the least-cost feasible point among samples around `target` whose
        distance grows to max_step; None when no sample is feasible."""
        n = int(self.settings.feasible_point_attempts)
        if n == 0:
            return None
        radii = self.settings.max_step * (np.arange(1, n + 1) / n)
        pts = self.space.sample_disc(self.rng, target, radii, n)
        cands = self.trajectory_feasible(s_begin, pts, nxt, nxt_final)
        if not cands.feasible.any():
            return None
        return cands.pick(int(np.argmin(cands.cost)))

    def intelligent_biased_sampling(self, centre: np.ndarray) -> np.ndarray:
        """k samples, the j-th uniform in the disc of radius r_j = sqrt(|X_free| / (pi B j))."""
        k = int(self.settings.beacon_samples)
        if k == 0:
            return np.zeros((0, 2))
        j = np.arange(1, k + 1)
        r = np.sqrt(self.space.free_area / (math.pi * self.settings.bias_constant * j))
        r = np.clip(r, self.context.map.resolution, self.settings.max_step)
        return self.space.sample_disc(self.rng, centre, r, k)

    @staticmethod
    def cost_judgement(current: "_Candidates", cands: "_Candidates") -> "_Candidates":
        """CostJudgement: keep the candidate of least cost if it is lower than the current one."""
        if not cands.feasible.any():
            return current
        j = int(np.argmin(cands.cost))
        return cands.pick(j) if cands.cost[j] < current.cost[0] else current

    def arrive_at_rest(self, s_begin, target, nxt, i: int) -> "_Candidates":
        """Fallback: reach b_i exactly at rest (turn on the spot there onto the beacon segment)."""
        edge = self.steering.connect(s_begin[None, :], target[None, :], target_speed=0.0, exact_speed=True)
        if not (edge.ok[0] and self.edges_collision_free(edge)[0]):
            raise RewireFailure(f"beacon {i} at ({target[0]:.1f}, {target[1]:.1f}) m is not reachable "
                                f"from ({s_begin[0]:.1f}, {s_begin[1]:.1f}) m, even stopping there")
        if nxt is None and not self.goal.contains(np.array([[edge.x1[0], edge.y1[0]]]))[0]:
            raise RewireFailure("the last edge does not end in the goal region")
        return _Candidates(edge, np.array([True]), self.edge_costs(edge))


class _Candidates:
    """Solved candidate edges with feasibility and eq. 11-12 cost (inf when infeasible)."""

    def __init__(self, edge: EdgeBatch, feasible: np.ndarray, cost: np.ndarray):
        self.edge = edge
        self.feasible = feasible
        self.cost = cost

    def pick(self, j: int) -> "_Candidates":
        return _Candidates(self.edge.take([j]), self.feasible[[j]], self.cost[[j]])
