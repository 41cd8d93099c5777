"""State space of the planners (OMPL's StateSpace + StateSampler), in the reduced sampling
dimension: samples are positions (x, y) in the map's bounds; heading and speed follow from the
steering (Kino-RRT*'s reduced sampling, Zheng et al.). Distance is Euclidean on positions (the
paper's Nearest_Neighbor)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_core.maps.occupancy import OccupancyMap


@dataclasses.dataclass(frozen=True)
class PositionSpace:
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    free_area: float   # m^2, |X_free| (cells whose centre is valid for the hull)

    @classmethod
    def of_map(cls, occ_map: OccupancyMap, free_area: float) -> "PositionSpace":
        corners = occ_map.grid_to_world([(0, 0), (occ_map.width, 0), (0, occ_map.height),
                                         (occ_map.width, occ_map.height)])
        return cls(float(corners[:, 0].min()), float(corners[:, 0].max()),
                   float(corners[:, 1].min()), float(corners[:, 1].max()), float(free_area))

    @staticmethod
    def sample_disc(rng: np.random.Generator, center, radius, n: int) -> np.ndarray:
        """n positions uniform in the disc(s) of `radius` (scalar or (n,)) around `center`."""
        r = np.asarray(radius, dtype=float) * np.sqrt(rng.random(n))
        a = rng.random(n) * (2.0 * math.pi)
        c = np.asarray(center, dtype=float).reshape(-1, 2)
        return np.column_stack((c[:, 0] + r * np.cos(a), c[:, 1] + r * np.sin(a)))
