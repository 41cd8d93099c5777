"""S-57 ENC rasterisation on the real NOAA cell US5AK5SI (Homer Harbor) and its bad inputs.

The test points were chosen on a rendering of the chart (lat/lon, WGS-84):
on the Homer Spit (LNDARE), in open water of Kachemak Bay (DEPARE >= 18 m), in the dredged
channel of the small-boat harbour (DRGARE 3.6 m) and across the cell's coverage edge (M_COVR:
lat 59.55..59.625, lon -151.50..-151.35).
"""
import filecmp
import tracemalloc

import numpy as np
import pytest

from conftest import REPO, SHARED_DATA
from usv_core.maps.enc import ChartWindow, EncOptions, load_enc
from usv_core.maps.errors import (MapDataError, MapMetadataError, MapNotFoundError,
                                  MapTooLargeError, MapWindowError)
from usv_core.maps.scenario import load_scenario

CELL = SHARED_DATA / "enc" / "US5AK5SI" / "US5AK5SI.000"
PACKAGED = REPO / "src" / "usv_core" / "data" / "enc" / "US5AK5SI"

ON_THE_SPIT = [(59.6020, -151.4150), (59.6010, -151.4110), (59.6060, -151.4200)]
OPEN_WATER = [(59.5950, -151.4200),   # Kachemak Bay, south of the spit (18 m)
              (59.6000, -151.4000),   # east of the spit's tip (55 m)
              (59.6060, -151.4080)]   # north-east of the spit, off the harbour (18 m)
HARBOUR_BASIN = (59.6045, -151.4200)  # inside the small-boat harbour, charted 0..1.8 m
DREDGED_CHANNEL = (59.603299, -151.419000)  # DRGARE, dredged to 3.6 m


@pytest.fixture(scope="module")
def harbour():
    return load_scenario("homer_harbour").load_chart()


def occupied_at(chart, lat, lon) -> bool:
    return bool(chart.map.is_occupied(chart.to_map(lat, lon))[0])


def test_packaged_cell_is_the_noaa_cell_with_its_readme_and_catalogue():
    for name in ("US5AK5SI.000", "README.TXT", "CATALOG.031"):
        assert filecmp.cmp(PACKAGED / name, CELL.parent / name, shallow=False), name


def test_harbour_window_is_2000_by_1500_m_at_2_m(harbour):
    m = harbour.map
    assert (m.width, m.height, m.resolution, m.origin, m.frame_id) == (1000, 750, 2.0, (0.0, 0.0, 0.0), "map")
    assert harbour.projection.lat0 == 59.5935 and harbour.projection.lon0 == -151.4285


@pytest.mark.parametrize("lat,lon", ON_THE_SPIT)
def test_points_on_the_spit_are_occupied(harbour, lat, lon):
    import pyogrio
    import shapely
    wkb = pyogrio.raw.read(str(CELL), layer="LNDARE")[2]
    land = shapely.union_all([g for g in shapely.from_wkb(wkb) if g.geom_type == "Polygon"])
    assert land.contains(shapely.Point(lon, lat)), "test point must be charted land"
    assert occupied_at(harbour, lat, lon)
    assert harbour.map.clearance(harbour.to_map(lat, lon))[0] < -5.0   # well inside the land


@pytest.mark.parametrize("lat,lon", OPEN_WATER)
def test_open_water_is_free(harbour, lat, lon):
    assert harbour.map.clearance(harbour.to_map(lat, lon))[0] > 20.0


def test_safety_depth_decides_the_shallow_harbour_and_the_dredged_channel(harbour):
    assert occupied_at(harbour, *HARBOUR_BASIN)            # 0 m < 1 m safety depth
    assert not occupied_at(harbour, *DREDGED_CHANNEL)      # 3.6 m >= 1 m
    deep_only = load_scenario("homer_harbour").load_chart(safety_depth=4.0)
    assert occupied_at(deep_only, *DREDGED_CHANNEL)        # 3.6 m < 4 m
    drying_ok = load_scenario("homer_harbour").load_chart(safety_depth=-6.0)
    assert not occupied_at(drying_ok, *HARBOUR_BASIN)      # every depth area is deep enough
    assert occupied_at(drying_ok, *ON_THE_SPIT[0])         # land stays land


def test_outside_the_coverage_is_an_obstacle():
    # a window across the cell's north-east corner: open water inside, no coverage outside
    chart = load_enc(CELL, EncOptions(resolution=5.0,
                                      window=ChartWindow.from_bounds(59.615, -151.39, 59.635, -151.33)))
    assert not occupied_at(chart, 59.6230, -151.3850)      # 18 m, inside the coverage
    assert occupied_at(chart, 59.6270, -151.3850)          # north of lat 59.625
    assert not occupied_at(chart, 59.6200, -151.3520)      # inside, next to the east edge
    assert occupied_at(chart, 59.6200, -151.3480)          # east of lon -151.35
    m = chart.map
    north_edge = chart.to_map(59.625, -151.36)[0, 1]
    iy = int(north_edge / m.resolution)
    assert m.occupied[iy + 2:, :].all()                    # every cell beyond the edge


def test_point_hazards_are_discs():
    # the charted obstruction at 59.6082 N 151.4206 W (OBSTRN) in open water near the harbour
    chart = load_enc(CELL, EncOptions(resolution=1.0, point_obstacle_radius=5.0,
                                      window=ChartWindow.from_bounds(59.6070, -151.4230, 59.6095, -151.4180)))
    import pyogrio
    import shapely
    meta, _, wkb, _ = pyogrio.raw.read(str(CELL), layer="OBSTRN",
                                       bbox=(-151.4230, 59.6070, -151.4180, 59.6095))[:4]
    points = [g for g in shapely.from_wkb(wkb) if g.geom_type == "Point"]
    assert points, "the chart has an obstruction in this window"
    xy = chart.to_map(points[0].y, points[0].x)[0]
    assert chart.map.is_occupied([xy, xy + (4.0, 0.0)]).all()


def test_projection_gives_lat_lon_goals():
    sc = load_scenario("homer_harbour")
    chart = sc.load_chart()
    xy = chart.to_map(*sc.goal_latlon)[0]
    assert np.hypot(*(xy - sc.goal)) < 1.0
    assert np.allclose(chart.to_latlon(*xy)[0], sc.goal_latlon, atol=1e-8)


def test_whole_cell_by_default():
    chart = load_enc(CELL, EncOptions(resolution=20.0))
    w = chart.window
    assert (w.origin_lat, w.origin_lon) == (59.55, -151.5)
    assert 8400 < w.width < 8500 and 8300 < w.height < 8400


# --- bad input: each its own test ------------------------------------------------------------------

def test_missing_cell(tmp_path):
    with pytest.raises(MapNotFoundError, match="does not exist"):
        load_enc(tmp_path / "US5XX000.000")


@pytest.mark.parametrize("size", [0, 500, 30_000, 200_000])
def test_truncated_cell(tmp_path, size):
    bad = tmp_path / "TRUNC.000"
    bad.write_bytes(CELL.read_bytes()[:size])
    with pytest.raises(MapDataError, match="TRUNC.000"):
        load_enc(bad, EncOptions(resolution=10.0))


def test_corrupt_cell(tmp_path):
    data = bytearray(CELL.read_bytes())
    data[50_000:60_000] = np.random.default_rng(5).integers(0, 256, 10_000, dtype=np.uint8).tobytes()
    bad = tmp_path / "CORRUPT.000"
    bad.write_bytes(bytes(data))
    with pytest.raises(MapDataError, match="CORRUPT.000"):
        load_enc(bad, EncOptions(resolution=10.0))


def test_not_a_chart(tmp_path):
    bad = tmp_path / "TEXT.000"
    bad.write_text("this is not an S-57 cell\n" * 100)
    with pytest.raises(MapDataError, match="not a readable S-57"):
        load_enc(bad)


def test_window_outside_the_cell():
    far = ChartWindow(60.5, -150.0, 2000.0, 1500.0)   # 100 km away
    with pytest.raises(MapWindowError, match="outside the coverage"):
        load_enc(CELL, EncOptions(window=far))


@pytest.mark.parametrize("bounds", [(59.6, -151.4, 59.6, -151.3), (59.7, -151.4, 59.6, -151.3)])
def test_empty_or_inverted_window(bounds):
    with pytest.raises(MapWindowError, match="south < north"):
        ChartWindow.from_bounds(*bounds)


def test_more_than_100_million_cells_refused_before_allocating():
    tracemalloc.start()
    try:
        with pytest.raises(MapTooLargeError, match="more than the limit"):
            load_enc(CELL, EncOptions(resolution=0.1))     # whole cell: 84,830 x 83,650 cells
        with pytest.raises(MapTooLargeError, match="2000 m x 1500 m"):
            load_scenario("homer_harbour").load_chart(resolution=0.15)   # 133 M cells
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20_000_000   # nothing near a 100 M-cell grid was allocated


@pytest.mark.parametrize("res", [-2.0, 0.0])
def test_negative_or_zero_resolution(res):
    with pytest.raises(MapMetadataError, match="resolution must be > 0"):
        load_enc(CELL, EncOptions(resolution=res))


def test_bad_options_name_the_option():
    with pytest.raises(MapMetadataError, match="safety_depth"):
        load_enc(CELL, EncOptions(safety_depth=float("nan")))
    with pytest.raises(MapMetadataError, match="point_obstacle_radius"):
        load_enc(CELL, EncOptions(point_obstacle_radius=-1.0))

