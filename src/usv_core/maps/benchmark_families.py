"""Benchmark map families with longer detours than the open maps (`benchmark:<family>:<seed>`).

The open maps of benchmark.py leave the straight line nearly free: the geodesic optimum is
within 1-2 % of it, so every planner's path is too. These families keep the paper's problem
(500 x 500 m at 1 m per cell, start (20, 20), goal (480, 480), goal region 10 m) and constrain
it more, so that L* / (straight-line distance to the goal region) spans about 1.02 to 1.3:

* ``clutter``: the open maps' circles and rotated rectangles, denser (100 circles of radius
  3-20 m, 80 rectangles of sides 5-35 m: about 27 % of the area);
* ``corridor``: a winding fairway through land - a channel of width w (24-40 m) around the
  polyline start -> 4 bends -> goal, the bends offset across the start-goal line alternately
  left and right by a * U(0.5, 1), a ~ U(40, 110) m drawn per map; open water of 25 m radius
  around start and goal;
* ``maze``: 5 x 5 rooms of 100 m with walls 4 m thick; the walls of a random spanning tree of
  the rooms (Kruskal in a random order) get a door, every other wall one with probability 0.5;
  a door is 22-30 m wide at a uniform position along its wall.

Seeding: family f's map s is drawn from ``numpy.random.default_rng([s, FAMILY_STREAMS[f]])``
(a SeedSequence over both numbers, so the families' streams differ from each other and from the
open maps'). A draw is kept only if the straight start-goal line is blocked for a 3 m hull
clearance (non-trivial) and start and goal are 8-connected with `solvable_clearance` = 5.5 m
(solvable: the planners' validity checker needs 3 m + its 1.16 m discretisation margin, and a
path of 5.5 m clearance stays 4-connected at 4.5 m, so the fast marching of L* reaches the goal);
otherwise the same generator draws again.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from usv_core.maps.benchmark import (BENCHMARK_GOAL, BENCHMARK_SIZE_M, BENCHMARK_START,
                                     BENCHMARK_RESOLUTION, BenchmarkMapError, BenchmarkOptions,
                                     BenchmarkScenario, Rectangle, check_seed, grid_centres,
                                     is_non_trivial, is_solvable, map_label,
                                     random_obstacle_scenario, rasterise)
from usv_core.maps.occupancy import OccupancyMap

#: The second entry of each family's seed sequence.
FAMILY_STREAMS = {"clutter": 1, "corridor": 2, "maze": 3}
FAMILIES = tuple(FAMILY_STREAMS)
#: Hull 1 m + margin 2 m: the straight line must be blocked for this clearance (m).
TRIVIAL_CLEARANCE = 3.0

CLUTTER_OPTIONS = BenchmarkOptions(n_circles=100, n_rectangles=80, circle_radius=(3.0, 20.0),
                                   rectangle_side=(5.0, 35.0), solvable_clearance=5.5,
                                   max_attempts=100)


def _range_ok(value) -> bool:
    lo, hi = value
    return 0.0 < lo <= hi


@dataclasses.dataclass(frozen=True)
class CorridorOptions:
    """The winding fairway (lengths in m)."""

    bends: int = 4
    amplitude: tuple[float, float] = (40.0, 110.0)   # lateral offset scale a, drawn per map
    width: tuple[float, float] = (24.0, 40.0)        # channel width w, drawn per map
    keep_free_radius: float = 25.0                   # open water around start and goal
    solvable_clearance: float = 5.5
    max_attempts: int = 50

    def validate(self) -> None:
        if self.bends < 1:
            raise BenchmarkMapError(f"corridor bends must be >= 1, got {self.bends}")
        for name in ("amplitude", "width"):
            if not _range_ok(getattr(self, name)):
                raise BenchmarkMapError(f"corridor {name} must be (lo, hi) with 0 < lo <= hi, "
                                        f"got {getattr(self, name)}")
        if self.max_attempts < 1:
            raise BenchmarkMapError(f"max_attempts must be >= 1, got {self.max_attempts}")


@dataclasses.dataclass(frozen=True)
class MazeOptions:
    """Rooms with doors (lengths in m)."""

    rooms: int = 5                                   # per side: 100 m rooms on the 500 m map
    wall_thickness: float = 4.0
    door_width: tuple[float, float] = (22.0, 30.0)
    extra_door_probability: float = 0.5             # doors beyond the spanning tree (loops)
    solvable_clearance: float = 5.5
    max_attempts: int = 50

    def validate(self) -> None:
        if self.rooms < 2:
            raise BenchmarkMapError(f"maze rooms must be >= 2 per side, got {self.rooms}")
        room = BENCHMARK_SIZE_M / self.rooms
        if not (_range_ok(self.door_width) and self.wall_thickness > 0
                and self.door_width[1] + 2 * self.wall_thickness < room):
            raise BenchmarkMapError(f"maze door_width {self.door_width} and wall_thickness "
                                    f"{self.wall_thickness} m do not fit a {room:g} m room")
        if not 0.0 <= self.extra_door_probability <= 1.0:
            raise BenchmarkMapError("extra_door_probability must lie in [0, 1], got "
                                    f"{self.extra_door_probability}")
        if self.max_attempts < 1:
            raise BenchmarkMapError(f"max_attempts must be >= 1, got {self.max_attempts}")


def family_scenario(family: str, seed: int, options=None) -> BenchmarkScenario:
    """Map `seed` of `family` (one of FAMILIES); raises BenchmarkMapError naming the problem."""
    if family not in FAMILY_STREAMS:
        raise BenchmarkMapError(f"unknown benchmark map family {family!r}; one of: "
                                f"{', '.join(FAMILIES)}")
    check_seed(seed)
    rng = np.random.default_rng([int(seed), FAMILY_STREAMS[family]])
    if family == "clutter":
        opts = options or CLUTTER_OPTIONS
        opts.validate()
        return random_obstacle_scenario(rng, int(seed), opts, "clutter")
    draw = _draw_corridor if family == "corridor" else _draw_maze
    opts = options or (CorridorOptions() if family == "corridor" else MazeOptions())
    opts.validate()
    for attempt in range(1, opts.max_attempts + 1):
        occ_map, obstacles, layout = draw(rng, opts)
        if (is_non_trivial(occ_map, TRIVIAL_CLEARANCE)
                and is_solvable(occ_map, opts.solvable_clearance)):
            return BenchmarkScenario(map=occ_map, start=BENCHMARK_START, goal=BENCHMARK_GOAL,
                                     seed=int(seed), obstacles=tuple(obstacles), attempts=attempt,
                                     options=opts, family=family, layout=layout)
    raise BenchmarkMapError(f"{map_label(family, int(seed))}: no draw in {opts.max_attempts} "
                            f"attempts gave a solvable, non-trivial map")


# --- corridor -----------------------------------------------------------------------------------------
def _draw_corridor(rng: np.random.Generator, opts: CorridorOptions):
    start, goal = np.array(BENCHMARK_START), np.array(BENCHMARK_GOAL)
    along = goal - start
    across = np.array([-along[1], along[0]]) / np.hypot(*along)
    amplitude = float(rng.uniform(*opts.amplitude))
    width = float(rng.uniform(*opts.width))
    side = 1.0 if rng.random() < 0.5 else -1.0
    lo, hi = 0.5 * width + 5.0, BENCHMARK_SIZE_M - 0.5 * width - 5.0
    bends = [np.clip(start + along * i / (opts.bends + 1)
                     + across * side * (-1) ** i * amplitude * rng.uniform(0.5, 1.0), lo, hi)
             for i in range(1, opts.bends + 1)]
    centreline = np.array([start, *bends, goal])
    xs, ys = grid_centres()
    near = np.full(xs.shape, np.inf)
    for a, b in zip(centreline[:-1], centreline[1:]):
        near = np.minimum(near, _segment_distance(xs, ys, a, b))
    water = near <= 0.5 * width
    for end in (start, goal):
        water |= np.hypot(xs - end[0], ys - end[1]) <= opts.keep_free_radius
    occ_map = OccupancyMap(occupied=~water, resolution=BENCHMARK_RESOLUTION)
    return occ_map, (), {"centreline": centreline.round(3).tolist(), "width": width,
                         "amplitude": amplitude}


def _segment_distance(xs: np.ndarray, ys: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (m) from points to the segment a-b."""
    ab = b - a
    t = np.clip(((xs - a[0]) * ab[0] + (ys - a[1]) * ab[1]) / float(ab @ ab), 0.0, 1.0)
    return np.hypot(xs - (a[0] + t * ab[0]), ys - (a[1] + t * ab[1]))


# --- maze ---------------------------------------------------------------------------------------------
def _draw_maze(rng: np.random.Generator, opts: MazeOptions):
    k = opts.rooms
    room = BENCHMARK_SIZE_M / k
    # wall (vertical, i, j): between rooms (i, j) and (i + 1, j); (horizontal, i, j): (i, j) and (i, j + 1)
    walls = [(True, i, j) for i in range(k - 1) for j in range(k)] + \
            [(False, i, j) for i in range(k) for j in range(k - 1)]
    parent = list(range(k * k))

    def root(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    doors = set()
    for w in rng.permutation(len(walls)):           # Kruskal: a random spanning tree of the rooms
        vertical, i, j = walls[w]
        a, b = root(i * k + j), root((i + 1) * k + j if vertical else i * k + j + 1)
        if a != b:
            parent[a] = b
            doors.add(int(w))
    for w in range(len(walls)):                      # loops
        if w not in doors and rng.random() < opts.extra_door_probability:
            doors.add(w)
    t = opts.wall_thickness
    pieces = []
    for w, (vertical, i, j) in enumerate(walls):
        # the wall as an interval [0, room + t] along its length, centred on the room boundary
        line = (i + 1) * room if vertical else (j + 1) * room
        base = (j if vertical else i) * room - 0.5 * t
        spans = [(0.0, room + t)]
        if w in doors:
            width = float(rng.uniform(*opts.door_width))
            centre = 0.5 * t + float(rng.uniform(0.5 * width + t, room - 0.5 * width - t))
            spans = [(0.0, centre - 0.5 * width), (centre + 0.5 * width, room + t)]
        for s0, s1 in spans:
            mid, length = base + 0.5 * (s0 + s1), s1 - s0
            pieces.append(Rectangle(line, mid, t, length, 0.0) if vertical
                          else Rectangle(mid, line, length, t, 0.0))
    xs, ys = grid_centres()
    occ_map = OccupancyMap(occupied=rasterise(pieces, xs, ys), resolution=BENCHMARK_RESOLUTION)
    return occ_map, pieces, {"doors": len(doors), "walls": len(walls)}

