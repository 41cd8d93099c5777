"""The geodesic optimum L*: the shortest path length (m) from a start to a goal region through the
free space of a map inflated by a clearance, by the fast marching method (scikit-fmm).

Free space: the cells whose clearance (OccupancyMap.clearance_grid, distance from the cell
centre to the nearest blocked cell) is at least `clearance`. With the planners' clearance (hull
radius + safety margin + their validity checker's discretisation margin) these are exactly the
cells the checker accepts, and a position is valid iff its cell is one of them: the planners'
free space is the union of these cells. The goal region is the disc of `goal_radius` around the
goal.

Method (`fast_marching_length`): scikit-fmm's `distance` (second-order fast marching, Sethian
1996) solves the eikonal equation |grad T| = 1 on the centres of the free cells, each split into
upsample^2 sub-cells, from the zero level set phi = |x - goal| - goal_radius, the blocked cells
masked out; the length is T at the start, interpolated bilinearly between the four surrounding
centres (or, next to a blocked one, the least T + distance over the free ones). The centres keep
half a (sub-)cell from the free space's edge, so the length converges to the union's geodesic
from above, to first order in the cell size (measured: the excess halves with each halving, 0.3
to 0.7 % at 1 m cells on the benchmark maps). `geodesic_optimum` therefore extrapolates (Richardson)
from upsample 2 and 4: L* = 2 L(4) - L(2), and reports |L(4) - L(2)| as its error bound (the
tests: within 0.02 m of a corner path known in closed form, error bound 0.07 m there).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_core.maps.occupancy import MapError, OccupancyMap


class GeodesicError(MapError):
    """L* cannot be computed: bad arguments, or the start or goal outside the free space."""


@dataclasses.dataclass(frozen=True)
class GeodesicOptimum:
    length: float        # m, L* (Richardson-extrapolated); inf when start and goal are not connected
    error_bound: float   # m, |L(4) - L(2)|: the size of the first-order term removed
    coarse: float        # m, fast marching at 2 x 2 sub-cells per cell
    fine: float          # m, at 4 x 4


def geodesic_optimum(occ_map: OccupancyMap, start, goal, goal_radius: float,
                     clearance: float) -> GeodesicOptimum:
    """L* (m) from `start` to the disc of `goal_radius` (m) around `goal` through the cells of
    clearance >= `clearance` (m), extrapolated from fast marching at 2 and 4 sub-cells per cell."""
    coarse = fast_marching_length(occ_map, start, goal, goal_radius, clearance, upsample=2)
    if not math.isfinite(coarse) or coarse == 0.0:
        return GeodesicOptimum(coarse, 0.0, coarse, coarse)
    fine = fast_marching_length(occ_map, start, goal, goal_radius, clearance, upsample=4)
    return GeodesicOptimum(2.0 * fine - coarse, abs(fine - coarse), coarse, fine)


def fast_marching_length(occ_map: OccupancyMap, start, goal, goal_radius: float, clearance: float,
                         upsample: int = 1) -> float:
    """The fast-marching length (m) from `start` to the disc of `goal_radius` (m) around `goal`
    through the cells of clearance >= `clearance` (m), each split into upsample^2 sub-cells;
    math.inf when the free space does not connect them."""
    import skfmm
    for name, value in (("goal_radius", goal_radius), ("clearance", clearance)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise GeodesicError(f"{name} must be a finite number >= 0 m, got {value!r}")
    if isinstance(upsample, bool) or not isinstance(upsample, int) or upsample < 1:
        raise GeodesicError(f"upsample must be an integer >= 1, got {upsample!r}")
    start = np.asarray(start, dtype=float)[:2]
    goal = np.asarray(goal, dtype=float)[:2]
    if math.dist(start, goal) <= goal_radius:
        return 0.0
    free = occ_map.clearance_grid >= clearance
    for what, point in (("start", start), ("goal", goal)):
        ix, iy, inside = occ_map.cell_index(point[None, :])
        if not (inside[0] and free[iy[0], ix[0]]):
            raise GeodesicError(f"{what} ({point[0]:.2f}, {point[1]:.2f}) m is not in the free space "
                                f"of clearance {clearance:g} m")
    if upsample > 1:
        free = np.kron(free, np.ones((upsample, upsample), dtype=bool))
    h = occ_map.resolution / upsample                       # m per FMM cell
    (gx, gy), = occ_map.world_to_grid(goal[None, :]) * upsample   # goal in FMM cells
    cx = np.arange(free.shape[1]) + 0.5
    cy = np.arange(free.shape[0]) + 0.5
    phi = np.hypot(cx[None, :] - gx, cy[:, None] - gy) * h - goal_radius
    phi = np.ma.MaskedArray(phi, mask=~free)
    travel = skfmm.distance(phi, dx=h, order=2)
    return _at(travel, occ_map.world_to_grid(start[None, :])[0] * upsample, h)


def _at(travel: np.ma.MaskedArray, cell: np.ndarray, h: float) -> float:
    """T at a point given in FMM cells: bilinear between the four surrounding centres when all
    are reached, else the least T + distance over those that are (inf when none is)."""
    fx, fy = cell[0] - 0.5, cell[1] - 0.5
    ix, iy = int(math.floor(fx)), int(math.floor(fy))
    ny, nx = travel.shape
    values, weights, upper = [], [], math.inf
    for dy in (0, 1):
        for dx in (0, 1):
            jx, jy = min(max(ix + dx, 0), nx - 1), min(max(iy + dy, 0), ny - 1)
            t = travel[jy, jx]
            w = (1 - abs(fx - (ix + dx))) * (1 - abs(fy - (iy + dy)))
            if np.ma.is_masked(t):
                weights.append(None)
                continue
            values.append(float(t))
            weights.append(w)
            upper = min(upper, float(t) + h * math.hypot(fx - jx, fy - jy))
    if None not in weights:
        return float(sum(v * w for v, w in zip(values, weights)))
    return upper


def straight_line_bound(start, goal, goal_radius: float) -> float:
    """The Euclidean lower bound of L* (m): |goal - start| - goal_radius (>= 0)."""
    return max(math.dist(np.asarray(start, float)[:2], np.asarray(goal, float)[:2]) - goal_radius, 0.0)
