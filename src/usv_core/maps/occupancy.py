"""Occupancy-grid map type with the fast queries the planner and the plant need.

Layout is nav_msgs/OccupancyGrid's: `occupied[iy, ix]`, row 0 at the map origin (bottom of the
chart), rows growing along +y of the grid frame; cell (ix, iy) covers
[ix*res, (ix+1)*res) x [iy*res, (iy+1)*res) in the grid frame, which sits at `origin` (x, y, yaw)
in the `frame_id` frame (REP-105 `map`).

Every geometric query reduces to `clearance(points)`: the signed distance (m) from a point to the
nearest occupied cell, read from a Euclidean distance transform computed once per map. A hull
circle of radius R at p is collision-free iff clearance(p) >= R; a swept circle along a segment or
trajectory is checked by sampling it at `check_step` metres (default: half a cell).
Points outside the grid count as occupied (clearance = -inf).
"""
from __future__ import annotations

import dataclasses
import math
from functools import cached_property

import numpy as np

from usv_core.errors import UsvError
from usv_core.limits import MAX_COORDINATE

#: Values of nav_msgs/OccupancyGrid.data.
FREE, OCCUPIED, UNKNOWN = 0, 100, -1
#: Plausible map geometry (beyond it every query is meaningless: a 1e300 m cell made the
#: float32 clearance grid infinite, i.e. everything free): 1 mm to 1 km per cell, and an
#: origin within MAX_COORDINATE (usv_core.limits) of the frame's origin.
MIN_RESOLUTION, MAX_RESOLUTION = 1e-3, 1e3   # m per cell


class MapError(UsvError):
    """A map could not be built or used; the message names the cause."""


@dataclasses.dataclass(frozen=True, eq=False)
class OccupancyMap:
    occupied: np.ndarray          # bool, shape (height, width); True = obstacle
    resolution: float             # m per cell
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x (m), y (m), yaw (rad) of cell (0, 0)'s corner
    frame_id: str = "map"
    unknown: np.ndarray | None = None  # bool mask of unknown cells (counted as occupied), or None

    def __post_init__(self):
        occ = np.asarray(self.occupied, dtype=bool)
        if occ.ndim != 2 or occ.size == 0:
            raise MapError(f"occupancy grid must be a non-empty 2-D array, got shape {occ.shape}")
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise MapError(f"resolution must be a positive number of metres per cell, got {self.resolution}")
        if not MIN_RESOLUTION <= self.resolution <= MAX_RESOLUTION:
            raise MapError(f"resolution {self.resolution:g} m per cell is implausible (allowed: "
                           f"{MIN_RESOLUTION:g} to {MAX_RESOLUTION:g} m per cell)")
        if len(self.origin) != 3 or not all(math.isfinite(v) for v in self.origin):
            raise MapError(f"origin must be three finite numbers [x, y, yaw], got {self.origin}")
        if max(abs(self.origin[0]), abs(self.origin[1])) > MAX_COORDINATE:
            raise MapError(f"origin ({self.origin[0]:g}, {self.origin[1]:g}) m is implausible: beyond "
                           f"{MAX_COORDINATE:g} m")
        if self.unknown is not None and np.shape(self.unknown) != occ.shape:
            raise MapError(f"unknown mask shape {np.shape(self.unknown)} != grid shape {occ.shape}")
        object.__setattr__(self, "occupied", occ)
        object.__setattr__(self, "origin", tuple(float(v) for v in self.origin))

    # --- size and frames ---------------------------------------------------------------------------
    @property
    def height(self) -> int:
        return self.occupied.shape[0]

    @property
    def width(self) -> int:
        return self.occupied.shape[1]

    @property
    def size_m(self) -> tuple[float, float]:
        """(width, height) in metres."""
        return self.width * self.resolution, self.height * self.resolution

    @property
    def blocked(self) -> np.ndarray:
        """Cells a vessel may not enter: occupied or unknown."""
        return self.occupied if self.unknown is None else (self.occupied | self.unknown)

    def world_to_grid(self, points) -> np.ndarray:
        """(N, 2) frame coordinates -> (N, 2) continuous grid coordinates in cells (x, y)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        ox, oy, yaw = self.origin
        d = p - (ox, oy)
        if yaw != 0.0:
            c, s = math.cos(yaw), math.sin(yaw)
            d = np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))
        return d / self.resolution

    def grid_to_world(self, cells) -> np.ndarray:
        """(N, 2) continuous grid coordinates (x, y in cells) -> (N, 2) frame coordinates (m)."""
        g = np.asarray(cells, dtype=float).reshape(-1, 2) * self.resolution
        ox, oy, yaw = self.origin
        if yaw != 0.0:
            c, s = math.cos(yaw), math.sin(yaw)
            g = np.column_stack((c * g[:, 0] - s * g[:, 1], s * g[:, 0] + c * g[:, 1]))
        return g + (ox, oy)

    def cell_centers(self, ix, iy) -> np.ndarray:
        """World coordinates of the centres of cells (ix, iy)."""
        return self.grid_to_world(np.column_stack((np.asarray(ix) + 0.5, np.asarray(iy) + 0.5)))

    def cell_index(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ix, iy, inside) integer cell indices of points and whether they fall on the grid."""
        g = np.floor(self.world_to_grid(points)).astype(np.int64)
        ix, iy = g[:, 0], g[:, 1]
        inside = (ix >= 0) & (ix < self.width) & (iy >= 0) & (iy < self.height)
        return ix, iy, inside

    def in_bounds(self, points) -> np.ndarray:
        return self.cell_index(points)[2]

    # --- queries -------------------------------------------------------------------------------------
    def is_occupied(self, points) -> np.ndarray:
        """True where a point lies in a blocked cell or outside the grid."""
        ix, iy, inside = self.cell_index(points)
        out = np.ones(len(ix), dtype=bool)
        out[inside] = self.blocked[iy[inside], ix[inside]]
        return out

    @cached_property
    def clearance_grid(self) -> np.ndarray:
        """Signed distance (m) from each cell centre to the nearest blocked cell's edge.

        Positive in free space, negative inside obstacles; from scipy's exact Euclidean distance
        transform. A map without obstacles gets the distance to the grid border instead (outside
        the grid is blocked).
        """
        from scipy.ndimage import distance_transform_edt
        blocked = np.pad(self.blocked, 1, constant_values=True)  # the outside is blocked
        outside = distance_transform_edt(~blocked)[1:-1, 1:-1]   # free cells: cells to nearest blocked
        inside = distance_transform_edt(blocked)[1:-1, 1:-1]     # blocked cells: cells to nearest free
        half = 0.5
        dist = np.where(self.blocked, -(inside - half), outside - half)
        return (dist * self.resolution).astype(np.float32)

    def clearance(self, points) -> np.ndarray:
        """Signed clearance (m) at points (nearest cell); -inf outside the grid."""
        ix, iy, inside = self.cell_index(points)
        out = np.full(len(ix), -np.inf)
        out[inside] = self.clearance_grid[iy[inside], ix[inside]]
        return out

    def circle_free(self, points, radius: float) -> np.ndarray:
        """True where a circle of `radius` (m) centred at each point touches no blocked cell."""
        return self.clearance(points) >= radius

    def segment_free(self, p0, p1, radius: float = 0.0, check_step: float | None = None) -> bool:
        """Swept-circle check of the straight segment p0 -> p1, sampled every `check_step` m."""
        p0 = np.asarray(p0, dtype=float)[:2]
        p1 = np.asarray(p1, dtype=float)[:2]
        step = check_step or 0.5 * self.resolution
        n = max(2, int(math.ceil(np.linalg.norm(p1 - p0) / step)) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        return bool(np.all(self.circle_free(p0 + t * (p1 - p0), radius)))

    def path_free(self, points, radius: float = 0.0, check_step: float | None = None) -> bool:
        """Swept-circle check of a polyline (N, 2), every segment sampled every `check_step` m."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(pts) == 1:
            return bool(self.circle_free(pts, radius)[0])
        return all(self.segment_free(a, b, radius, check_step) for a, b in zip(pts[:-1], pts[1:]))

    # --- derived maps ------------------------------------------------------------------------------------
    def inflated(self, radius: float) -> "OccupancyMap":
        """A new map whose blocked cells are every cell within `radius` (m) of an obstacle.

        The raw map is left untouched, so both can be shown.
        """
        if not (math.isfinite(radius) and radius >= 0):
            raise MapError(f"inflation radius must be >= 0 m, got {radius}")
        grown = self.clearance_grid < radius
        return dataclasses.replace(self, occupied=grown, unknown=None)

    # --- nav_msgs/OccupancyGrid data -----------------------------------------------------------------
    def to_grid_values(self) -> np.ndarray:
        """int8 (height, width) array of 0 / 100 / -1 as in OccupancyGrid.data."""
        values = np.where(self.occupied, OCCUPIED, FREE).astype(np.int8)
        if self.unknown is not None:
            values[self.unknown & ~self.occupied] = UNKNOWN
        return values

    @classmethod
    def from_grid_values(cls, values, width: int, height: int, resolution: float,
                         origin=(0.0, 0.0, 0.0), frame_id: str = "map",
                         occupied_threshold: int = 65) -> "OccupancyMap":
        """Build from OccupancyGrid-style data: >= threshold occupied, -1 unknown."""
        data = np.asarray(values, dtype=np.int16).ravel()
        if width <= 0 or height <= 0 or data.size != width * height:
            raise MapError(f"grid data has {data.size} cells but width x height = {width} x {height}")
        grid = data.reshape(height, width)
        unknown = grid < 0
        return cls(occupied=grid >= occupied_threshold, resolution=resolution, origin=tuple(origin),
                   frame_id=frame_id, unknown=unknown if unknown.any() else None)
