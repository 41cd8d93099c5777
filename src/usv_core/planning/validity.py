"""Clearance-aware state validity and motion checking on an OccupancyMap (OMPL's
StateValidityChecker + DiscreteMotionValidator).

A position is valid when the hull circle (radius + safety margin from the vessel configuration)
around it touches no blocked cell and stays on the map. The check reads the map's cached
distance transform (`OccupancyMap.clearance_grid`) through a precomputed boolean grid, so a
batch of points costs a handful of numpy operations. Motions are checked at points spaced at
most `check_step` m apart.

Conservative by construction: the grid value of a cell is the distance from the cell centre
to the nearest blocked cell (minus half a cell), so a point anywhere in the cell, and anywhere
within check_step / 2 of a checked point, is at least

    grid value - resolution * (sqrt(2) - 1/2) - check_step / 2

from every blocked cell. The checker therefore requires grid value >= required clearance +
`discretisation_margin` with that margin; every point of a checked motion then has true
clearance >= the required one (the tests verify this with an independent distance computation).
"""
from __future__ import annotations

import math

import numpy as np

from usv_core.maps.occupancy import OccupancyMap
from usv_core.planning.errors import InvalidRequestError


class ValidityChecker:
    def __init__(self, occ_map: OccupancyMap, required_clearance: float, check_step: float | None = None):
        if not (math.isfinite(required_clearance) and required_clearance >= 0.0):
            raise InvalidRequestError(f"required clearance must be >= 0 m, got {required_clearance}")
        step = 0.5 * occ_map.resolution if check_step is None else float(check_step)
        if not (math.isfinite(step) and step > 0.0):
            raise InvalidRequestError(f"check_step must be > 0 m, got {check_step}")
        self.map = occ_map
        self.required_clearance = float(required_clearance)   # m, hull radius + safety margin
        self.check_step = step                                 # m, motion check resolution
        self.discretisation_margin = occ_map.resolution * (math.sqrt(2.0) - 0.5) + 0.5 * step
        grid = occ_map.clearance_grid
        free = grid >= self.required_clearance + self.discretisation_margin
        # one cell of padding (invalid) so that off-map points need no bounds test
        self._free = np.pad(free, 1, constant_values=False).ravel()
        self._row = free.shape[1] + 2
        self._max_ix = free.shape[1] + 1
        self._max_iy = free.shape[0] + 1
        ox, oy, yaw = occ_map.origin
        self._ox, self._oy = ox, oy
        self._cos, self._sin = math.cos(yaw), math.sin(yaw)
        self._inv_res = 1.0 / occ_map.resolution
        self.free_area = float(free.sum()) * occ_map.resolution ** 2   # m^2, |X_free|

    # --- states ------------------------------------------------------------------------------------
    def valid(self, points) -> np.ndarray:
        """Bool per position (N, 2): the hull circle is clear (with the discretisation margin)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return self._valid_xy(p[:, 0], p[:, 1])

    def _valid_xy(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        dx = x - self._ox
        dy = y - self._oy
        if self._sin != 0.0:
            dx, dy = self._cos * dx + self._sin * dy, -self._sin * dx + self._cos * dy
        # cell index + 1 (padding); clipping first makes the int conversion a floor
        gx = np.minimum(np.maximum(dx * self._inv_res + 1.0, 0.0), self._max_ix)
        gy = np.minimum(np.maximum(dy * self._inv_res + 1.0, 0.0), self._max_iy)
        return self._free[gy.astype(np.intp) * self._row + gx.astype(np.intp)]

    def is_valid(self, x: float, y: float) -> bool:
        """Scalar version of `valid` (the OMPL validity callback)."""
        dx, dy = x - self._ox, y - self._oy
        if self._sin != 0.0:
            dx, dy = self._cos * dx + self._sin * dy, -self._sin * dx + self._cos * dy
        ix = min(max(int(math.floor(dx * self._inv_res)) + 1, 0), self._max_ix)
        iy = min(max(int(math.floor(dy * self._inv_res)) + 1, 0), self._max_iy)
        return bool(self._free[iy * self._row + ix])

    def in_map(self, points) -> np.ndarray:
        return self.map.in_bounds(np.asarray(points, dtype=float).reshape(-1, 2))

    # --- motions -----------------------------------------------------------------------------------
    def segment_valid(self, p0, p1) -> bool:
        """Straight motion p0 -> p1 checked every <= check_step m (both ends included)."""
        x0, y0 = float(p0[0]), float(p0[1])
        x1, y1 = float(p1[0]), float(p1[1])
        n = int(math.hypot(x1 - x0, y1 - y0) / self.check_step) + 2
        t = np.arange(n) * (1.0 / (n - 1))
        return bool(self._valid_xy(x0 + t * (x1 - x0), y0 + t * (y1 - y0)).all())

    def segments_valid(self, p0, p1) -> np.ndarray:
        """Bool per straight motion p0[i] -> p1[i] ((n, 2) arrays)."""
        p0 = np.asarray(p0, dtype=float).reshape(-1, 2)
        p1 = np.asarray(p1, dtype=float).reshape(-1, 2)
        if len(p0) == 0:
            return np.zeros(0, dtype=bool)
        d = p1 - p0
        counts = (np.hypot(d[:, 0], d[:, 1]) / self.check_step).astype(np.int64) + 2
        owner = np.repeat(np.arange(len(p0)), counts)
        starts = np.repeat(np.cumsum(counts) - counts, counts)
        t = (np.arange(owner.size) - starts) / (counts[owner] - 1)
        pts = p0[owner] + t[:, None] * d[owner]
        return self.owners_valid(self.valid(pts), owner, len(p0))

    def polyline_valid(self, points) -> bool:
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(pts) == 1:
            return bool(self.valid(pts)[0])
        return bool(self.segments_valid(pts[:-1], pts[1:]).all())

    @staticmethod
    def owners_valid(point_ok: np.ndarray, owner: np.ndarray, n: int) -> np.ndarray:
        """Reduce per-point validity to per-motion validity (owner[i] = motion of point i)."""
        bad = np.bincount(owner[~point_ok], minlength=n)
        return bad == 0
