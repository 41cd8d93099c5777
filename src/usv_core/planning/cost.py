"""Path cost of the paper's eq. 11-12 (SPEC §3.4).

For an edge from x1 (velocity direction theta1) to x2 taking t(x1, x2) seconds:

    Cost(x1, x2) = w1 ||x2 - x1|| + w2 arccos( v1 . (x2 - x1) / (||v1|| ||x2 - x1||) ) + w3 t(x1, x2)

distance (m), heading deviation (rad) and travel time (s), weighted by omega1..omega3. The
velocity direction is the heading theta1 (also when the vessel is at rest, where v1 = 0 leaves
the formula undefined). Eq. 11's CostJudgement picks x_check = argmin_i Cost(x_i, x_goal).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from usv_core.params import check_params, param
from usv_core.planning.errors import InvalidRequestError


@dataclasses.dataclass(frozen=True)
class CostWeights:
    """omega1..omega3 of eq. 12."""

    omega1: float = param(0.5, "Eq. 12 weight of distance", unit="1/m", lo=0.0, hi=1e6)
    omega2: float = param(5.0, "Eq. 12 weight of heading deviation", unit="1/rad", lo=0.0, hi=1e6)
    omega3: float = param(0.25, "Eq. 12 weight of travel time", unit="1/s", lo=0.0, hi=1e6)

    def validate(self) -> "CostWeights":
        check_params(self, InvalidRequestError)
        return self


def heading_deviation(theta1, p1, p2) -> np.ndarray:
    """arccos term of eq. 12 (rad, in [0, pi]): angle between heading theta1 and the chord p1 -> p2.

    0 for a zero-length chord.
    """
    p1 = np.asarray(p1, dtype=float).reshape(-1, 2)
    p2 = np.asarray(p2, dtype=float).reshape(-1, 2)
    d = p2 - p1
    dist = np.hypot(d[:, 0], d[:, 1])
    theta1 = np.asarray(theta1, dtype=float)
    dot = (np.cos(theta1) * d[:, 0] + np.sin(theta1) * d[:, 1]) / np.where(dist > 0, dist, 1.0)
    return np.where(dist > 0, np.arccos(np.clip(dot, -1.0, 1.0)), 0.0)


def edge_cost(p1, theta1, p2, duration, weights: CostWeights) -> np.ndarray:
    """Eq. 12 for edges p1[i] -> p2[i] (arrays), heading theta1[i] at p1, travel time duration[i] s."""
    p1 = np.asarray(p1, dtype=float).reshape(-1, 2)
    p2 = np.asarray(p2, dtype=float).reshape(-1, 2)
    dist = np.hypot(p2[:, 0] - p1[:, 0], p2[:, 1] - p1[:, 1])
    return (weights.omega1 * dist + weights.omega2 * heading_deviation(theta1, p1, p2)
            + weights.omega3 * np.asarray(duration, dtype=float))


def cost_lower_bound(p1, theta1, p2, v_max: float, weights: CostWeights) -> np.ndarray:
    """A lower bound of eq. 12 over all feasible edges p1 -> p2: the time term is at least the
    chord length at v_max. Used to skip TPBVPs that cannot win (Kino-RRT*'s pruning)."""
    p1 = np.asarray(p1, dtype=float).reshape(-1, 2)
    p2 = np.asarray(p2, dtype=float).reshape(-1, 2)
    dist = np.hypot(p2[:, 0] - p1[:, 0], p2[:, 1] - p1[:, 1])
    return edge_cost(p1, theta1, p2, dist / v_max, weights)


def path_cost(waypoints, durations, weights: CostWeights) -> float:
    """Eq. 12 summed over consecutive waypoints [x, y, theta, ...] (N, >=3) with edge durations (N-1,)."""
    w = np.asarray(waypoints, dtype=float)
    if len(w) < 2:
        return 0.0
    return float(edge_cost(w[:-1, :2], w[:-1, 2], w[1:, :2], durations, weights).sum())
