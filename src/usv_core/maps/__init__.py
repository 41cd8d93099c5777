"""Occupancy maps: the map type and its queries (occupancy.py), and the loaders.

One entry point loads any map: `load_map_url(url)` (url.py) for ``benchmark:<seed>``,
``benchmark:<family>:<seed>``, ``scenario:<name>``, an S-57 ``.000`` cell or a Nav2 map YAML.
geodesic.py gives a map's geodesic optimum L* (fast marching), the planner benchmark's yardstick. Errors are MapError subclasses
(errors.py), one per LoadMap result code.
"""
from usv_core.maps.occupancy import OccupancyMap, MapError  # noqa: F401
from usv_core.maps.errors import (MapDataError, MapMetadataError, MapNotFoundError,  # noqa: F401
                                  MapTooLargeError, MapUrlError, MapWindowError)
