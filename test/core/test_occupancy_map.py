"""OccupancyMap: frames, clearance from the distance transform, swept-circle checks, inflation."""
import math

import numpy as np
import pytest

from usv_core.maps import MapError, OccupancyMap


@pytest.fixture
def box_map():
    """100 x 50 m at 1 m, origin (10, 0): one obstacle block x in [50, 70) m, y in [20, 30) m."""
    grid = np.zeros((50, 100), dtype=bool)
    grid[20:30, 40:60] = True
    return OccupancyMap(grid, 1.0, (10.0, 0.0, 0.0))


def test_cell_layout_follows_occupancy_grid(box_map):
    ix, iy, inside = box_map.cell_index([[10.2, 0.7], [109.9, 49.9], [9.9, 0.0], [110.0, 10.0]])
    assert list(ix[:2]) == [0, 99] and list(iy[:2]) == [0, 49]
    assert list(inside) == [True, True, False, False]
    assert list(box_map.is_occupied([[55, 25], [45, 25], [0, 0]])) == [True, False, True]


def test_clearance_is_distance_to_obstacle_edge(box_map):
    # 5 m left of the block's left edge (x = 50): clearance = 5 m (cell centre at 45.5 -> 4.5 + 0.5).
    c = box_map.clearance([[45.5, 25.5], [60.5, 25.5], [10.5, 0.5]])
    assert c[0] == pytest.approx(4.5, abs=1e-6)          # cell centre 4.5 m from the edge
    assert c[1] < 0                                       # inside the block
    assert c[2] == pytest.approx(0.5, abs=1e-6)           # grid border counts as blocked
    assert box_map.clearance([[0.0, 0.0]])[0] == -math.inf


def test_swept_circle(box_map):
    assert box_map.segment_free([20, 10], [100, 10], radius=2.0)
    assert not box_map.segment_free([20, 25], [100, 25], radius=0.0)      # through the block
    assert not box_map.segment_free([20, 17.6], [100, 17.6], radius=3.0)  # grazes it
    assert box_map.path_free([[20, 10], [100, 10], [100, 40]], radius=2.0)
    assert not box_map.path_free([[20, 10], [60, 10], [60, 40]], radius=2.0)


def test_inflation_keeps_raw_and_grows_by_radius(box_map):
    inflated = box_map.inflated(3.0)
    assert box_map.occupied.sum() == 200
    assert inflated.occupied.sum() > box_map.occupied.sum()
    assert inflated.is_occupied([[47.7, 25.5]])[0] and not box_map.is_occupied([[47.7, 25.5]])[0]
    assert not inflated.is_occupied([[45.5, 25.5]])[0]
    with pytest.raises(MapError, match="inflation radius"):
        box_map.inflated(-1.0)


def test_rotated_origin_round_trip():
    m = OccupancyMap(np.zeros((10, 20), bool), 0.5, (3.0, -2.0, 0.7))
    pts = np.array([[3.0, -2.0], [4.0, 1.0], [-5.0, 2.5]])
    assert np.allclose(m.grid_to_world(m.world_to_grid(pts)), pts)


def test_grid_values_round_trip_with_unknown():
    values = np.array([0, 100, -1, 50, 65, 0], dtype=np.int8)
    m = OccupancyMap.from_grid_values(values, 3, 2, 0.25)
    assert m.occupied.tolist() == [[False, True, False], [False, True, False]]
    assert m.unknown.tolist() == [[False, False, True], [False, False, False]]
    assert m.to_grid_values().ravel().tolist() == [0, 100, -1, 0, 100, 0]
    assert m.is_occupied([[0.6, 0.1]])[0]  # unknown blocks


@pytest.mark.parametrize("kwargs,fragment", [
    (dict(occupied=np.zeros((0, 3), bool), resolution=1.0), "non-empty 2-D"),
    (dict(occupied=np.zeros((3, 3), bool), resolution=-1.0), "resolution"),
    (dict(occupied=np.zeros((3, 3), bool), resolution=float("nan")), "resolution"),
    (dict(occupied=np.zeros((3, 3), bool), resolution=1.0, origin=(0, float("inf"), 0)), "origin"),
])
def test_bad_maps_are_refused(kwargs, fragment):
    with pytest.raises(MapError, match=fragment):
        OccupancyMap(**kwargs)


def test_mismatched_grid_data_is_refused():
    with pytest.raises(MapError, match="width x height"):
        OccupancyMap.from_grid_values(np.zeros(5, np.int8), 2, 2, 1.0)
