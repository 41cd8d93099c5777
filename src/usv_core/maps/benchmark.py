"""The paper's planning benchmark maps (Song et al. 2023, §4.1, Fig. 5, Table 1).

"The global map is represented as a rectangular area with pixels of 500 x 500 representing an
ocean area of 500 x 500 m. The obstacles are randomly set to represent floats or observation
stations." The paper gives no obstacle counts or sizes; this module's reading:

* 500 x 500 m at 1 m per cell, frame `map`, origin (0, 0, 0);
* `n_circles` round floats (radius 3-25 m) and `n_rectangles` rotated rectangular stations
  (sides 5-40 m), centres uniform over the map, drawn from ``numpy.random.default_rng(seed)``;
* no obstacle comes within `keep_free_radius` (m) of the start (20, 20) or the goal (480, 480);
* the problem is non-trivial and solvable: the straight start-goal line must be blocked for the
  hull with its margin, and start and goal must be connected in the map inflated by
  `solvable_clearance` (m). A draw that fails either test is discarded and the same generator
  draws again (so the result is still a pure function of the seed).

With the defaults the obstacles cover about 15 % of the area: a path has to weave between
several obstacles, as in the paper's Fig. 5. These are the "open" family (`benchmark:<seed>`);
benchmark_families.py adds denser and more constrained families on the same problem.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_core.maps.occupancy import MapError, OccupancyMap

#: Map size (m) and resolution (m per cell) of the paper's benchmark.
BENCHMARK_SIZE_M = 500.0
BENCHMARK_RESOLUTION = 1.0
#: Start and goal positions (m, in `map`) of the benchmark problem.
BENCHMARK_START = (20.0, 20.0)
BENCHMARK_GOAL = (480.0, 480.0)


class BenchmarkMapError(MapError):
    """A benchmark map could not be generated (bad options, or no valid draw)."""


@dataclasses.dataclass(frozen=True)
class BenchmarkOptions:
    """How the random obstacles are drawn (lengths in m)."""

    n_circles: int = 40
    n_rectangles: int = 30
    circle_radius: tuple[float, float] = (3.0, 25.0)
    rectangle_side: tuple[float, float] = (5.0, 40.0)
    keep_free_radius: float = 25.0   # m around start and goal (goal region 10 m + hull + margin)
    solvable_clearance: float = 3.0  # m, hull radius 1 m + safety margin 2 m (vessel.yaml)
    max_attempts: int = 50

    def validate(self) -> None:
        if self.n_circles < 0 or self.n_rectangles < 0:
            raise BenchmarkMapError(f"obstacle counts must be >= 0, got n_circles={self.n_circles}, "
                                    f"n_rectangles={self.n_rectangles}")
        for name in ("circle_radius", "rectangle_side"):
            lo, hi = getattr(self, name)
            if not (0.0 < lo <= hi):
                raise BenchmarkMapError(f"{name} must be (lo, hi) with 0 < lo <= hi, got {(lo, hi)}")
        if self.keep_free_radius < 0 or self.solvable_clearance < 0:
            raise BenchmarkMapError("keep_free_radius and solvable_clearance must be >= 0 m")
        if self.max_attempts < 1:
            raise BenchmarkMapError(f"max_attempts must be >= 1, got {self.max_attempts}")


@dataclasses.dataclass(frozen=True)
class Circle:
    cx: float
    cy: float
    radius: float

    def distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance (m) from points to the disc (0 inside)."""
        return np.maximum(np.hypot(x - self.cx, y - self.cy) - self.radius, 0.0)


@dataclasses.dataclass(frozen=True)
class Rectangle:
    cx: float
    cy: float
    length: float   # m, along the rectangle's own x axis
    width: float    # m
    yaw: float      # rad

    def distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance (m) from points to the filled rectangle (0 inside)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = x - self.cx, y - self.cy
        lx = np.abs(c * dx + s * dy) - 0.5 * self.length
        ly = np.abs(-s * dx + c * dy) - 0.5 * self.width
        return np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))


Obstacle = Circle | Rectangle


@dataclasses.dataclass(frozen=True, eq=False)
class BenchmarkScenario:
    """A benchmark map with its problem: start, goal, the obstacles drawn, and how it was made."""

    map: OccupancyMap
    start: tuple[float, float]
    goal: tuple[float, float]
    seed: int
    obstacles: tuple[Obstacle, ...]
    attempts: int            # draws needed to satisfy the non-trivial + solvable tests
    options: object          # the family's options dataclass (BenchmarkOptions here)
    family: str = "open"
    layout: dict = dataclasses.field(default_factory=dict)   # what else was drawn (family-specific)

    @property
    def obstacle_fraction(self) -> float:
        return float(self.map.occupied.mean())


def benchmark_map(seed: int, options: BenchmarkOptions | None = None) -> OccupancyMap:
    """The 500 x 500 m benchmark map of `seed` (1 m cells, start/goal kept free)."""
    return benchmark_scenario(seed, options).map


def benchmark_scenario(seed: int, options: BenchmarkOptions | None = None) -> BenchmarkScenario:
    """Draw the benchmark map of `seed`; raises BenchmarkMapError if no valid draw is found."""
    opts = options or BenchmarkOptions()
    opts.validate()
    check_seed(seed)
    return random_obstacle_scenario(np.random.default_rng(int(seed)), int(seed), opts, "open")


def check_seed(seed) -> None:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise BenchmarkMapError(f"benchmark seed must be an integer >= 0, got {seed!r}")


def map_label(family: str, seed: int) -> str:
    """The map URL of a benchmark map: benchmark:<seed> (open) or benchmark:<family>:<seed>."""
    return f"benchmark:{seed}" if family == "open" else f"benchmark:{family}:{seed}"


def random_obstacle_scenario(rng: np.random.Generator, seed: int, opts: BenchmarkOptions,
                             family: str) -> BenchmarkScenario:
    """Draw circles and rectangles from `rng` until the problem is non-trivial and solvable."""
    xs, ys = grid_centres()
    for attempt in range(1, opts.max_attempts + 1):
        obstacles = _draw_obstacles(rng, opts)
        occ_map = OccupancyMap(occupied=rasterise(obstacles, xs, ys), resolution=BENCHMARK_RESOLUTION)
        if is_non_trivial(occ_map, opts.solvable_clearance) and is_solvable(occ_map, opts.solvable_clearance):
            return BenchmarkScenario(map=occ_map, start=BENCHMARK_START, goal=BENCHMARK_GOAL,
                                     seed=seed, obstacles=tuple(obstacles), attempts=attempt,
                                     options=opts, family=family)
    raise BenchmarkMapError(f"{map_label(family, seed)}: no draw in {opts.max_attempts} attempts "
                            f"gave a solvable, non-trivial map; reduce the obstacle counts or sizes")


def grid_centres() -> tuple[np.ndarray, np.ndarray]:
    """x, y (m) of the benchmark grid's cell centres, [iy, ix] layout (row = y)."""
    n = int(round(BENCHMARK_SIZE_M / BENCHMARK_RESOLUTION))
    centres = (np.arange(n) + 0.5) * BENCHMARK_RESOLUTION
    return np.meshgrid(centres, centres)


def _draw_obstacles(rng: np.random.Generator, opts: BenchmarkOptions) -> list[Obstacle]:
    """Draw circles then rectangles, each re-drawn until it keeps clear of start and goal."""
    keep = np.array([BENCHMARK_START, BENCHMARK_GOAL])
    obstacles: list[Obstacle] = []

    def far_from_ends(ob: Obstacle) -> bool:
        return bool(np.all(ob.distance(keep[:, 0], keep[:, 1]) >= opts.keep_free_radius))

    for kind, count in (("circle", opts.n_circles), ("rectangle", opts.n_rectangles)):
        for _ in range(count):
            for _try in range(1000):
                cx, cy = rng.uniform(0.0, BENCHMARK_SIZE_M, size=2)
                if kind == "circle":
                    ob: Obstacle = Circle(float(cx), float(cy), float(rng.uniform(*opts.circle_radius)))
                else:
                    length, width = rng.uniform(*opts.rectangle_side, size=2)
                    ob = Rectangle(float(cx), float(cy), float(length), float(width),
                                   float(rng.uniform(0.0, math.pi)))
                if far_from_ends(ob):
                    obstacles.append(ob)
                    break
            else:  # pragma: no cover - only with absurd options
                raise BenchmarkMapError(f"cannot place a {kind} clear of start and goal; "
                                        f"keep_free_radius={opts.keep_free_radius} m is too large")
    return obstacles


def rasterise(obstacles: list[Obstacle], xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Boolean grid: a cell is occupied when its centre lies inside an obstacle."""
    occupied = np.zeros(xs.shape, dtype=bool)
    res = BENCHMARK_RESOLUTION
    n = xs.shape[0]
    for ob in obstacles:
        reach = ob.radius if isinstance(ob, Circle) else 0.5 * math.hypot(ob.length, ob.width)
        i0 = max(int((ob.cx - reach) / res) - 1, 0)
        i1 = min(int((ob.cx + reach) / res) + 2, n)
        j0 = max(int((ob.cy - reach) / res) - 1, 0)
        j1 = min(int((ob.cy + reach) / res) + 2, n)
        if i0 >= i1 or j0 >= j1:
            continue
        sub = (slice(j0, j1), slice(i0, i1))
        occupied[sub] |= ob.distance(xs[sub], ys[sub]) <= 0.0
    return occupied


def is_non_trivial(occ_map: OccupancyMap, clearance: float) -> bool:
    """The straight start-goal segment is blocked for a circle of radius `clearance` (m)."""
    return not occ_map.segment_free(BENCHMARK_START, BENCHMARK_GOAL, radius=clearance)


def is_solvable(occ_map: OccupancyMap, clearance: float) -> bool:
    """Start and goal lie in one 8-connected free component of the map inflated by `clearance` (m)."""
    from scipy.ndimage import label
    free = occ_map.clearance_grid >= clearance
    labels, _ = label(free, structure=np.ones((3, 3), dtype=int))
    (sx, gx), (sy, gy), _inside = occ_map.cell_index([BENCHMARK_START, BENCHMARK_GOAL])
    a, b = labels[sy, sx], labels[gy, gx]
    return bool(a != 0 and a == b)
