"""The benchmark map families (clutter, corridor, maze): size, seeded determinism, free ends,
solvable and non-trivial, the spread of their detours, and bad arguments refused by name."""
import numpy as np
import pytest

from usv_core.maps.benchmark import (BENCHMARK_GOAL, BENCHMARK_START, BenchmarkMapError,
                                     BenchmarkOptions, benchmark_scenario, is_non_trivial,
                                     is_solvable)
from usv_core.maps.benchmark_families import (FAMILIES, TRIVIAL_CLEARANCE, CorridorOptions,
                                              MazeOptions, family_scenario)
from usv_core.maps.geodesic import fast_marching_length, straight_line_bound
from usv_core.planning.validity import ValidityChecker


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("seed", [0, 5])
def test_family_map_is_the_papers_problem_solvable_and_not_a_straight_line(family, seed):
    sc = family_scenario(family, seed)
    m = sc.map
    assert (m.width, m.height, m.resolution, m.origin) == (500, 500, 1.0, (0.0, 0.0, 0.0))
    assert (sc.start, sc.goal, sc.family, sc.seed) == (BENCHMARK_START, BENCHMARK_GOAL, family, seed)
    assert is_non_trivial(m, TRIVIAL_CLEARANCE)
    assert is_solvable(m, sc.options.solvable_clearance)
    # start and goal have open water around them (beyond the 10 m goal region + hull + margin)
    assert m.clearance([sc.start, sc.goal]).min() >= 15.0


@pytest.mark.parametrize("family", FAMILIES)
def test_same_seed_same_map_other_seed_or_family_differs(family):
    a, b, c = family_scenario(family, 3), family_scenario(family, 3), family_scenario(family, 4)
    assert np.array_equal(a.map.occupied, b.map.occupied) and a.layout == b.layout
    assert not np.array_equal(a.map.occupied, c.map.occupied)
    assert not np.array_equal(a.map.occupied, benchmark_scenario(3).map.occupied)
    for other in FAMILIES:
        if other != family:
            assert not np.array_equal(a.map.occupied, family_scenario(other, 3).map.occupied)


def test_family_maps_are_pinned():
    """The pre-registered maps: any change to a generator changes these numbers."""
    assert family_scenario("clutter", 0).map.occupied.sum() == 62_365
    assert family_scenario("corridor", 0).map.occupied.sum() == 226_948
    assert family_scenario("maze", 0).map.occupied.sum() == 11_992


def test_clutter_is_the_open_generator_denser():
    sc = family_scenario("clutter", 1)
    assert len(sc.obstacles) == 180 and 0.2 < sc.obstacle_fraction < 0.35
    assert sc.obstacle_fraction > benchmark_scenario(1).obstacle_fraction + 0.05


def test_corridor_is_a_channel_through_its_bends():
    sc = family_scenario("corridor", 2)
    line = np.array(sc.layout["centreline"])
    assert len(line) == 2 + CorridorOptions().bends
    assert 24.0 <= sc.layout["width"] <= 40.0 and 40.0 <= sc.layout["amplitude"] <= 110.0
    # the centreline is water with half the channel width of clearance (up to a cell)
    t = np.linspace(0, 1, 50)[:, None]
    pts = np.concatenate([a + t * (b - a) for a, b in zip(line[:-1], line[1:])])
    assert sc.map.clearance(pts).min() >= 0.5 * sc.layout["width"] - 1.5
    assert sc.obstacle_fraction > 0.8


def test_maze_walls_and_doors():
    sc = family_scenario("maze", 1)
    # a spanning tree of 25 rooms has 24 doors; 40 walls in all; about half the rest get one too
    assert sc.layout["walls"] == 40 and 24 <= sc.layout["doors"] <= 40
    assert len(sc.obstacles) == sc.layout["walls"] + sc.layout["doors"]   # a door splits its wall
    assert all(min(o.length, o.width) == 4.0 for o in sc.obstacles)


def test_families_span_detours_of_2_to_30_percent():
    """L* (planners' free space; fast marching at 1 m, within 1 % above L*) / straight-line
    bound over the 12 pre-registered maps of each family spans about 1.02 to 1.3."""
    ratios = {}
    bound = straight_line_bound(BENCHMARK_START, BENCHMARK_GOAL, 10.0)
    for family in FAMILIES:
        for seed in range(12):
            sc = family_scenario(family, seed)
            vc = ValidityChecker(sc.map, 3.0)
            lstar = fast_marching_length(sc.map, sc.start, sc.goal, 10.0, 3.0 + vc.discretisation_margin)
            ratios[family, seed] = lstar / bound
    values = np.array(list(ratios.values()))
    assert np.isfinite(values).all()
    assert values.min() < 1.03 and values.max() > 1.25 and np.median(values) > 1.05


@pytest.mark.parametrize("family,seed,match", [
    ("atlantis", 0, "unknown benchmark map family 'atlantis'"),
    ("open", 0, "unknown benchmark map family"),
    ("maze", -1, "seed"),
    ("maze", 1.5, "seed"),
    ("corridor", True, "seed"),
])
def test_bad_family_or_seed_is_refused_by_name(family, seed, match):
    with pytest.raises(BenchmarkMapError, match=match):
        family_scenario(family, seed)


@pytest.mark.parametrize("family,options,match", [
    ("corridor", CorridorOptions(bends=0), "bends"),
    ("corridor", CorridorOptions(width=(30.0, 20.0)), "width"),
    ("maze", MazeOptions(rooms=1), "rooms"),
    ("maze", MazeOptions(door_width=(50.0, 99.0)), "door_width"),
    ("maze", MazeOptions(extra_door_probability=1.5), "extra_door_probability"),
    ("clutter", BenchmarkOptions(circle_radius=(5.0, 1.0)), "circle_radius"),
])
def test_bad_options_are_refused_by_name(family, options, match):
    with pytest.raises(BenchmarkMapError, match=match):
        family_scenario(family, 0, options)


def test_no_valid_draw_is_reported():
    # walls with doors narrower than the solvable clearance allows
    with pytest.raises(BenchmarkMapError, match=r"benchmark:maze:0: no draw in 2 attempts"):
        family_scenario("maze", 0, MazeOptions(door_width=(8.0, 9.0), max_attempts=2))
