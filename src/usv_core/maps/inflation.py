"""Inflation of a raw map by the vessel's hull radius plus a safety margin.

The raw chart is left untouched (the plant checks collisions with the hull circle on it); the
inflated copy is what a planner treating the vessel as a point, or a display, uses.
"""
from __future__ import annotations

import math

from usv_core.maps.errors import MapMetadataError
from usv_core.maps.occupancy import OccupancyMap


def inflation_radius(hull_radius: float, safety_margin: float) -> float:
    """hull_radius + safety_margin (m), both finite and >= 0."""
    for name, value in (("hull_radius", hull_radius), ("safety_margin", safety_margin)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise MapMetadataError(f"{name} must be a finite number >= 0 m, got {value!r}")
    return float(hull_radius) + float(safety_margin)


def inflate(raw: OccupancyMap, hull_radius: float, safety_margin: float) -> OccupancyMap:
    """A new map blocking every cell whose centre is closer than hull_radius + safety_margin (m)
    to a blocked cell of `raw` (exact Euclidean distance transform, OccupancyMap.inflated)."""
    return raw.inflated(inflation_radius(hull_radius, safety_margin))
