"""Local tangent plane (WGS-84 ENU): axes, distances, round trip."""
import math

import numpy as np
import pytest

from usv_core.maps.errors import MapMetadataError
from usv_core.maps.projection import LocalTangentPlane


def test_axes_point_east_and_north_and_scale_is_metric():
    p = LocalTangentPlane(59.5935, -151.4285)
    north = p.to_local(59.5935 + 0.01, -151.4285)[0]
    east = p.to_local(59.5935, -151.4285 + 0.01)[0]
    assert north[1] > 0 and abs(north[0]) < 1e-6
    assert east[0] > 0 and abs(east[1]) < 1.0  # the parallel curves away from the plane
    # meridian arc of 0.01 deg at 59.6 deg N: M = a (1 - e2) / (1 - e2 sin^2)^1.5 * dphi
    a, e2 = 6378137.0, 0.00669437999014
    s = math.sin(math.radians(59.5985))
    m = a * (1 - e2) / (1 - e2 * s * s) ** 1.5 * math.radians(0.01)
    assert north[1] == pytest.approx(m, abs=0.05)
    n = a / math.sqrt(1 - e2 * math.sin(math.radians(59.5935)) ** 2)
    assert east[0] == pytest.approx(n * math.cos(math.radians(59.5935)) * math.radians(0.01), abs=0.05)


def test_round_trip_is_exact_to_a_micrometre_over_5_km():
    p = LocalTangentPlane(59.5935, -151.4285)
    xy = np.random.default_rng(42).uniform(-5000.0, 5000.0, size=(500, 2))
    latlon = p.to_geodetic(xy[:, 0], xy[:, 1])
    assert np.abs(p.to_local(latlon[:, 0], latlon[:, 1]) - xy).max() < 1e-6


@pytest.mark.parametrize("lat,lon", [(91.0, 0.0), (0.0, 181.0), (math.nan, 0.0)])
def test_bad_reference_is_refused(lat, lon):
    with pytest.raises(MapMetadataError):
        LocalTangentPlane(lat, lon)
