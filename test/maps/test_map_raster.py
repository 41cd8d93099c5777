"""Polygon rasterisation, cell budget, resolution checks, inflation."""
import tracemalloc

import numpy as np
import pytest
import shapely

from usv_core.maps.errors import MapMetadataError, MapTooLargeError
from usv_core.maps.inflation import inflate
from usv_core.maps.occupancy import OccupancyMap
from usv_core.maps.raster import MAX_CELLS, buffered, grid_shape, rasterise_polygons


def test_square_marks_the_cells_whose_centres_it_covers_within_half_a_cell():
    grid = rasterise_polygons([shapely.box(10.0, 20.0, 30.0, 26.0)], (50, 40), 2.0)
    exact = np.zeros_like(grid)
    exact[10:13, 5:15] = True          # centres inside x in [10, 30] m, y in [20, 26] m
    grown = np.zeros_like(grid)
    grown[9:14, 4:16] = True           # the same grown by one cell (vertices snap by <= 1/2 cell)
    assert np.all(grid[exact]) and not np.any(grid[~grown])


def test_holes_are_free_and_do_not_erase_neighbours():
    ring = shapely.box(0, 0, 40, 40).difference(shapely.box(10, 10, 30, 30))
    inside_hole = shapely.box(18, 18, 22, 22)
    grid = rasterise_polygons([inside_hole, ring], (40, 40), 1.0)
    assert grid[5, 5] and not grid[14, 14] and grid[20, 20]


def test_lines_and_points_get_an_area():
    geoms = buffered([shapely.LineString([(0, 10), (40, 10)]), shapely.Point(20, 30)],
                     point_radius=3.0, line_half_width=1.0)
    grid = rasterise_polygons(geoms, (40, 40), 1.0)
    assert grid[10, :39].all() and grid[30, 20] and grid[30, 22] and not grid[30, 25]


def test_more_than_100_million_cells_is_refused_before_allocating():
    tracemalloc.start()
    try:
        with pytest.raises(MapTooLargeError, match="100,000,000"):
            grid_shape(20_000.0, 20_000.0, 1.0)     # 400 M cells
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000
    assert grid_shape(10_000.0, 10_000.0, 1.0) == (10_000, 10_000)  # exactly at the limit
    assert MAX_CELLS == 100_000_000


@pytest.mark.parametrize("res", [-1.0, 0.0, float("nan"), float("inf"), "2"])
def test_bad_resolution_is_refused(res):
    with pytest.raises(MapMetadataError, match="resolution"):
        grid_shape(100.0, 100.0, res)


def test_inflation_is_separate_from_the_raw_map():
    raw_grid = np.zeros((40, 40), dtype=bool)
    raw_grid[20, 20] = True
    raw = OccupancyMap(raw_grid, 1.0)
    inflated = inflate(raw, hull_radius=1.0, safety_margin=2.0)
    assert raw.occupied.sum() == 1                              # untouched
    assert inflated.is_occupied([[20.5, 23.4]])[0]              # cell centre 2.5 m from the edge
    assert not inflated.is_occupied([[20.5, 24.6]])[0]          # 3.5 m
    with pytest.raises(MapMetadataError, match="safety_margin"):
        inflate(raw, 1.0, -2.0)
