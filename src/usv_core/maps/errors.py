"""Typed errors of the map loaders, one per LoadMap result code (usv_interfaces/srv/LoadMap).

Every loader raises a subclass of MapError whose message names the file, key or option at fault;
the map_loader node maps the class to the service's error_code in one place.
"""
from pathlib import Path

from usv_core.maps.occupancy import MapError

__all__ = ["MapError", "MapNotFoundError", "MapDataError", "MapMetadataError", "MapWindowError",
           "MapTooLargeError", "MapUrlError", "is_file"]


def is_file(path: Path) -> bool:
    """Path.is_file(), but False (not OSError) for a path the OS refuses to look up - a name too
    long, a NUL byte, an unreadable directory - so a loader reports such a URL as not found."""
    try:
        return Path(path).is_file()
    except (OSError, ValueError):
        return False


class MapNotFoundError(MapError):
    """A map file (YAML, image, chart cell or scenario) does not exist."""


class MapDataError(MapError):
    """A file exists but cannot be read as what it should be: corrupt chart, not an image..."""


class MapMetadataError(MapError):
    """A YAML key or a loader option is missing, of the wrong type or out of range."""


class MapWindowError(MapError):
    """A chart window is empty, malformed or lies outside the chart's coverage."""


class MapTooLargeError(MapError):
    """The requested grid would exceed the cell limit (checked before anything is allocated)."""


class MapUrlError(MapError):
    """A map URL has an unknown scheme or a malformed body."""
