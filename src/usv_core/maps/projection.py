"""Local tangent plane (east-north) on the WGS-84 ellipsoid: the metric frame of chart maps.

A chart window's `map` frame is the ENU tangent plane at a reference point (lat0, lon0, h = 0):
x east, y north, in metres (REP-103/REP-105). Forward: geodetic -> ECEF -> ENU, keeping (e, n).
Inverse: the ellipsoid point whose (e, n) are given, found by Newton steps along the reference
vertical (converges to < 1 um in 3-4 steps). Within a few kilometres of the reference the
horizontal scale error is below 1e-6 (a 2.5 km offset is shortened by ~0.1 mm), far under a
chart's accuracy, and no external projection library is needed.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_core.maps.errors import MapMetadataError

WGS84_A = 6378137.0                 # m, semi-major axis
WGS84_F = 1.0 / 298.257223563       # flattening
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared


def _geodetic_to_ecef(lat_deg, lon_deg, h=0.0):
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    sin_lat = np.sin(lat)
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * sin_lat ** 2)
    return np.stack(((n + h) * np.cos(lat) * np.cos(lon),
                     (n + h) * np.cos(lat) * np.sin(lon),
                     (n * (1.0 - WGS84_E2) + h) * sin_lat), axis=-1)


def _ecef_to_geodetic(xyz):
    x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    lon = np.arctan2(y, x)
    p = np.hypot(x, y)
    lat = np.arctan2(z, p * (1.0 - WGS84_E2))
    h = np.zeros_like(p)
    for _ in range(6):
        n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * np.sin(lat) ** 2)
        h = p / np.cos(lat) - n
        lat = np.arctan2(z, p * (1.0 - WGS84_E2 * n / (n + h)))
    return np.degrees(lat), np.degrees(lon), h


@dataclasses.dataclass(frozen=True)
class LocalTangentPlane:
    """ENU tangent plane at (lat0, lon0) (degrees, WGS-84); x east, y north in metres."""

    lat0: float
    lon0: float

    def __post_init__(self):
        if not (math.isfinite(self.lat0) and -90.0 < self.lat0 < 90.0):
            raise MapMetadataError(f"reference latitude must be in (-90, 90) deg, got {self.lat0}")
        if not (math.isfinite(self.lon0) and -180.0 <= self.lon0 <= 180.0):
            raise MapMetadataError(f"reference longitude must be in [-180, 180] deg, got {self.lon0}")

    @property
    def _rotation(self) -> np.ndarray:
        """Rows: east, north, up unit vectors in ECEF."""
        lat, lon = math.radians(self.lat0), math.radians(self.lon0)
        sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
        return np.array([[-so, co, 0.0],
                         [-sl * co, -sl * so, cl],
                         [cl * co, cl * so, sl]])

    @property
    def _origin_ecef(self) -> np.ndarray:
        return _geodetic_to_ecef(self.lat0, self.lon0)

    def to_local(self, lat_deg, lon_deg) -> np.ndarray:
        """(N, 2) [x east, y north] in metres of geodetic points (degrees) on the ellipsoid."""
        lat = np.atleast_1d(np.asarray(lat_deg, dtype=float))
        lon = np.atleast_1d(np.asarray(lon_deg, dtype=float))
        enu = (_geodetic_to_ecef(lat, lon) - self._origin_ecef) @ self._rotation.T
        return enu[:, :2]

    def to_geodetic(self, x, y) -> np.ndarray:
        """(N, 2) [lat, lon] in degrees of local points (m) lying on the ellipsoid."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.atleast_1d(np.asarray(y, dtype=float))
        rot = self._rotation
        up = -(x ** 2 + y ** 2) / (2.0 * WGS84_A)   # first guess: the sphere's drop
        for _ in range(5):
            ecef = self._origin_ecef + np.column_stack((x, y, up)) @ rot
            lat, lon, h = _ecef_to_geodetic(ecef)
            up = up - h   # h is measured along a vertical within ~1e-3 rad of the reference one
        return np.column_stack((lat, lon))

    def transform_lonlat_array(self, coords: np.ndarray) -> np.ndarray:
        """shapely.transform callback: (N, 2) [lon, lat] -> (N, 2) [x, y]."""
        return self.to_local(coords[:, 1], coords[:, 0])
