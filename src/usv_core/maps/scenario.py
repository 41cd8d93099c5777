"""Chart scenarios: an ENC cell, a window, rasterisation options, a start and a goal, in one YAML.

The default is `homer_harbour` (config/homer_harbour.yaml): the paper's S2 harbour case on the
NOAA cell US5AK5SI. Start and goal are given both in map metres and in lat/lon; the two must
agree within `LATLON_TOLERANCE` metres, so neither can drift from the other.

    sc = load_scenario("homer_harbour")     # or a path to a scenario YAML
    chart = sc.load_chart()                   # EncChart: .map (raw), .projection
    sc.start, sc.goal, sc.goal_radius
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from usv_core.maps.enc import ChartWindow, EncChart, EncOptions, load_enc
from usv_core.maps.errors import MapMetadataError, MapWindowError
from usv_core.maps.yaml_keys import Keys, read_yaml_mapping

#: Directory of the named scenarios shipped with the library.
SCENARIO_DIR = Path(__file__).resolve().parents[1] / "config"
DEFAULT_SCENARIO = "homer_harbour"
#: Path of the default scenario file.
DEFAULT_SCENARIO_PATH = SCENARIO_DIR / f"{DEFAULT_SCENARIO}.yaml"
LATLON_TOLERANCE = 1.0  # m


@dataclasses.dataclass(frozen=True)
class ChartScenario:
    name: str
    path: Path                          # the scenario YAML
    chart: Path                         # the ENC cell
    options: EncOptions                 # resolution, safety depth, window...
    start: tuple[float, float, float]   # x (m), y (m), yaw (rad) in map
    goal: tuple[float, float]           # x (m), y (m) in map
    start_latlon: tuple[float, float]   # deg
    goal_latlon: tuple[float, float]    # deg
    goal_radius: float                  # m

    @property
    def window(self) -> ChartWindow:
        return self.options.window

    def load_chart(self, **overrides) -> EncChart:
        """Rasterise the scenario's chart; `overrides` replace EncOptions fields (e.g. resolution)."""
        return load_enc(self.chart, dataclasses.replace(self.options, **overrides))


def scenario_path(name_or_path) -> Path:
    """A scenario name (e.g. 'homer_harbour') or a path -> the YAML path."""
    text = str(name_or_path)
    if "/" not in text and "\\" not in text and not text.endswith((".yaml", ".yml")):
        return SCENARIO_DIR / f"{text}.yaml"
    return Path(text)


def load_scenario(name_or_path=DEFAULT_SCENARIO) -> ChartScenario:
    """Read and validate a scenario YAML (errors name the key)."""
    path = scenario_path(name_or_path)
    doc = read_yaml_mapping(path, "scenario file")
    keys = Keys(doc, f"scenario file {path}")
    chart = Path(keys.string("chart"))
    if not chart.is_absolute():
        chart = path.parent / chart
    win = keys.mapping("window")
    try:
        window = ChartWindow(win.number("origin_lat"), win.number("origin_lon"),
                             win.number("width"), win.number("height"))
    except MapWindowError as exc:
        raise MapMetadataError(f"scenario file {path}: {exc}") from exc
    options = EncOptions(resolution=keys.number("resolution", lo=0.0, lo_open=True),
                         safety_depth=keys.number("safety_depth"),
                         point_obstacle_radius=keys.number("point_obstacle_radius", 5.0, lo=0.0),
                         line_obstacle_width=keys.number("line_obstacle_width", 2.0, lo=0.0),
                         window=window)
    start, goal = keys.mapping("start"), keys.mapping("goal")
    start_xy = (start.number("x"), start.number("y"))
    goal_xy = (goal.number("x"), goal.number("y"))
    start_ll = (start.number("lat", lo=-90, hi=90), start.number("lon", lo=-180, hi=180))
    goal_ll = (goal.number("lat", lo=-90, hi=90), goal.number("lon", lo=-180, hi=180))
    for key, xy, ll in (("start", start_xy, start_ll), ("goal", goal_xy, goal_ll)):
        if not (0.0 <= xy[0] <= window.width and 0.0 <= xy[1] <= window.height):
            raise keys.fail(key, f"({xy[0]}, {xy[1]}) m lies outside the {window.width} x "
                                 f"{window.height} m window")
        projected = window.projection.to_local(*ll)[0]
        error = float(np.hypot(*(projected - np.asarray(xy))))
        if error > LATLON_TOLERANCE:
            raise keys.fail(key, f"lat/lon {ll} is map ({projected[0]:.2f}, {projected[1]:.2f}) m, "
                                 f"{error:.2f} m from its x/y {xy}")
    return ChartScenario(name=keys.string("name", path.stem), path=path, chart=chart,
                         options=options,
                         start=(*start_xy, start.number("yaw", 0.0, lo=-math.pi, hi=math.pi)),
                         goal=goal_xy, start_latlon=start_ll, goal_latlon=goal_ll,
                         goal_radius=keys.number("goal_radius", 10.0, lo=0.0, lo_open=True))
