"""Occupancy maps: the map type and its queries (occupancy.py), and the loaders."""
from usv_core.maps.occupancy import OccupancyMap, MapError  # noqa: F401
