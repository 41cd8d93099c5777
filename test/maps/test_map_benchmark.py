"""The paper's benchmark maps: size, determinism, free start/goal, solvable and non-trivial."""
import numpy as np
import pytest
from scipy.ndimage import label

from usv_core.maps.benchmark import (BENCHMARK_GOAL, BENCHMARK_START, BenchmarkMapError,
                                     BenchmarkOptions, benchmark_map, benchmark_scenario)


@pytest.mark.parametrize("seed", [0, 1, 7])
def test_benchmark_map_is_500_m_square_at_1_m_with_free_ends(seed):
    sc = benchmark_scenario(seed)
    m = sc.map
    assert (m.width, m.height, m.resolution, m.origin) == (500, 500, 1.0, (0.0, 0.0, 0.0))
    assert sc.start == BENCHMARK_START == (20.0, 20.0) and sc.goal == BENCHMARK_GOAL == (480.0, 480.0)
    # start and goal keep the configured clearance from every obstacle (not from the map border)
    iy, ix = np.nonzero(m.occupied)
    centres = m.cell_centers(ix, iy)
    for end in (BENCHMARK_START, BENCHMARK_GOAL):
        assert np.hypot(*(centres - end).T).min() >= sc.options.keep_free_radius
    assert 0.08 < sc.obstacle_fraction < 0.30   # cluttered, but far from blocked


def test_same_seed_same_map_and_different_seeds_differ():
    a, b, c = benchmark_map(3), benchmark_map(3), benchmark_map(4)
    assert np.array_equal(a.occupied, b.occupied)
    assert not np.array_equal(a.occupied, c.occupied)


@pytest.mark.parametrize("seed", range(10))
def test_problem_is_solvable_and_not_a_straight_line(seed):
    sc = benchmark_scenario(seed)
    clearance = sc.options.solvable_clearance
    assert not sc.map.segment_free(sc.start, sc.goal, radius=clearance)
    labels, _ = label(sc.map.clearance_grid >= clearance, structure=np.ones((3, 3)))
    (sx, gx), (sy, gy), _ = sc.map.cell_index([sc.start, sc.goal])
    assert labels[sy, sx] != 0 and labels[sy, sx] == labels[gy, gx]


def test_obstacles_are_circles_and_rectangles_of_the_configured_sizes():
    sc = benchmark_scenario(2)
    kinds = {type(o).__name__ for o in sc.obstacles}
    assert kinds == {"Circle", "Rectangle"}
    assert len(sc.obstacles) == sc.options.n_circles + sc.options.n_rectangles
    for ob in sc.obstacles:
        if type(ob).__name__ == "Circle":
            assert 3.0 <= ob.radius <= 25.0
        else:
            assert 5.0 <= ob.length <= 40.0 and 5.0 <= ob.width <= 40.0


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True])
def test_bad_seed_is_refused(seed):
    with pytest.raises(BenchmarkMapError, match="seed"):
        benchmark_scenario(seed)


def test_impossible_options_are_refused_with_a_reason():
    with pytest.raises(BenchmarkMapError, match="circle_radius"):
        benchmark_scenario(0, BenchmarkOptions(circle_radius=(5.0, 1.0)))
    # so many huge obstacles that no draw is solvable
    with pytest.raises(BenchmarkMapError, match="no draw"):
        benchmark_scenario(0, BenchmarkOptions(n_circles=400, circle_radius=(20.0, 25.0),
                                               n_rectangles=0, max_attempts=2))
