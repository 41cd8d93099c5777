"""The geodesic optimum L* (scikit-fmm fast marching) against maps whose L* is known in closed
form, its grid convergence, and its refusals."""
import math

import numpy as np
import pytest

from usv_core.maps.benchmark_families import family_scenario
from usv_core.maps.geodesic import (GeodesicError, fast_marching_length, geodesic_optimum,
                                    straight_line_bound)
from usv_core.maps.occupancy import OccupancyMap

START, GOAL, R = (20.0, 20.0), (480.0, 480.0), 10.0


def _grid(n=500):
    c = np.arange(n) + 0.5
    return np.meshgrid(c, c)


def test_open_water_is_the_straight_line():
    occ = OccupancyMap(np.zeros((500, 500), bool), 1.0)
    exact = math.dist(START, GOAL) - R
    assert straight_line_bound(START, GOAL, R) == pytest.approx(exact)
    assert fast_marching_length(occ, START, GOAL, R, 3.0) == pytest.approx(exact, abs=0.1)
    assert geodesic_optimum(occ, START, GOAL, R, 3.0).length == pytest.approx(exact, abs=0.01)


def test_around_a_square_block_through_its_corner():
    """No clearance: the shortest path runs straight to the block's corner (300, 200) and on to
    the goal region. Fast marching converges to it from above, to first order in the cell size;
    the extrapolated L* is within 0.02 m, inside its own error bound."""
    xs, ys = _grid()
    block = (xs > 200) & (xs < 300) & (ys > 200) & (ys < 300)
    occ = OccupancyMap(block, 1.0)
    corner = (300.0, 200.0)
    exact = math.dist(START, corner) + math.dist(corner, GOAL) - R
    excess = [fast_marching_length(occ, START, GOAL, R, 0.0, upsample=u) - exact for u in (1, 2, 4)]
    assert 0.0 < excess[2] < excess[1] < excess[0] < 0.5
    assert excess[1] / excess[2] == pytest.approx(2.0, rel=0.25)   # first order
    opt = geodesic_optimum(occ, START, GOAL, R, 0.0)
    assert abs(opt.length - exact) <= 0.02 and abs(opt.length - exact) <= opt.error_bound <= 0.1


def test_around_an_inflated_disc():
    """A disc of radius 60 m centred between start and goal, inflated by 4 m: the path is
    tangent - arc - tangent around a disc of radius 64 m (up to a cell of rasterisation)."""
    xs, ys = _grid()
    centre = (250.0, 250.0)
    disc = np.hypot(xs - centre[0], ys - centre[1]) <= 60.0
    occ = OccupancyMap(disc, 1.0)
    d = math.dist(START, centre)

    def around(rho):   # start -> tangent -> arc -> tangent -> goal centre, minus the region
        return 2 * math.sqrt(d * d - rho * rho) + rho * (math.pi - 2 * math.acos(rho / d)) - R
    lstar = geodesic_optimum(occ, START, GOAL, R, 4.0).length
    # the blocked cells reach 60.5-60.7 m from the centre, the 4 m clearance adds to that
    assert around(64.0) <= lstar <= around(65.0)
    assert lstar > geodesic_optimum(occ, START, GOAL, R, 0.0).length + 1.0   # clearance lengthens it


def test_extrapolation_on_a_corridor_converges_with_the_grid():
    """On a fairway with four bends the excess of fast marching over L* halves with the cell
    size, and L* lies below every grid's length within its error bound of the finest."""
    occ = family_scenario("corridor", 6).map
    lengths = [fast_marching_length(occ, START, GOAL, R, 4.16, upsample=u) for u in (1, 2, 4)]
    opt = geodesic_optimum(occ, START, GOAL, R, 4.16)
    assert (opt.coarse, opt.fine) == (lengths[1], lengths[2])
    assert opt.length < lengths[2] < lengths[1] < lengths[0]
    assert (lengths[0] - lengths[1]) / (lengths[1] - lengths[2]) == pytest.approx(2.0, rel=0.2)
    assert opt.error_bound < 2e-3 * opt.length


def test_disconnected_is_infinite_and_start_in_goal_is_zero():
    xs, _ = _grid()
    wall = np.abs(xs - 250.0) < 3.0
    occ = OccupancyMap(wall, 1.0)
    assert geodesic_optimum(occ, START, GOAL, R, 1.0).length == math.inf
    assert geodesic_optimum(occ, GOAL, (485.0, 480.0), R, 1.0).length == 0.0


@pytest.mark.parametrize("kwargs,match", [
    ({"goal_radius": -1.0}, "goal_radius"),
    ({"clearance": math.nan}, "clearance"),
    ({"upsample": 0}, "upsample"),
    ({"start": (-5.0, 20.0)}, "start"),
    ({"start": (250.0, 250.0)}, "start .* not in the free space"),
    ({"goal": (255.0, 250.0)}, "goal"),
])
def test_bad_arguments_are_refused_by_name(kwargs, match):
    xs, ys = _grid()
    occ = OccupancyMap(np.hypot(xs - 250.0, ys - 250.0) <= 30.0, 1.0)
    args = {"start": START, "goal": GOAL, "goal_radius": R, "clearance": 3.0, **kwargs}
    with pytest.raises(GeodesicError, match=match):
        fast_marching_length(occ, args["start"], args["goal"], args["goal_radius"], args["clearance"],
                             upsample=args.get("upsample", 1))
