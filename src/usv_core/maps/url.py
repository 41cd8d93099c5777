"""The one map-URL dispatcher: `load_map_url(url) -> LoadedMap`, used by the map_loader node,
the planner benchmark, the mission scripts and the tests.

URL forms (LoadMap.srv's `map_url`):

=============================================  =================================================
``benchmark:<seed>``                           the paper's 500 x 500 m random map (benchmark.py)
``benchmark:<family>:<seed>``                  the same problem, family clutter, corridor or maze
                                               (benchmark_families.py)
``scenario:<name or path>[?options]``          a chart scenario (scenario.py); ``scenario:``
                                               alone is the default, ``homer_harbour``
``<path>.000[?options]``, ``enc:<path>[?opt]`` an S-57 ENC cell (enc.py) with the ENC defaults
``<path>.yaml`` / ``.yml``                     a Nav2 map YAML (key ``image``) or a scenario
                                               file (key ``chart``)
``file://<path>``                              the same as ``<path>``
=============================================  =================================================

Options (ENC and scenario URLs), e.g. ``scenario:homer_harbour?resolution=1&safety_depth=2``:
``resolution`` (m/cell), ``safety_depth`` (m), ``point_radius`` (m), ``line_width`` (m),
``bbox=south,west,north,east`` (deg), or ``origin=lat,lon`` with ``size=width,height`` (m).
Relative paths resolve against `base_dir` (default: the working directory).
"""
from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from urllib.parse import parse_qsl

from usv_core.maps.benchmark import benchmark_scenario
from usv_core.maps.benchmark_families import FAMILIES, family_scenario
from usv_core.maps.enc import ChartWindow, EncOptions, load_enc
from usv_core.maps.errors import MapMetadataError, MapUrlError, is_file
from usv_core.maps.nav2_yaml import load_nav2_map
from usv_core.maps.occupancy import OccupancyMap
from usv_core.maps.projection import LocalTangentPlane
from usv_core.maps.scenario import DEFAULT_SCENARIO, load_scenario
from usv_core.maps.yaml_keys import read_yaml_mapping

#: The map_loader node's default URL: the Homer harbour scenario.
DEFAULT_MAP_URL = f"scenario:{DEFAULT_SCENARIO}"
URL_FORMS = ("benchmark:<seed>", "benchmark:<family>:<seed>", "scenario:<name|path>[?options]", "<cell>.000[?options]",
             "enc:<cell>[?options]", "<map>.yaml")
_OPTION_FIELDS = {"resolution": "resolution", "safety_depth": "safety_depth",
                  "point_radius": "point_obstacle_radius", "line_width": "line_obstacle_width"}


@dataclasses.dataclass(frozen=True, eq=False)
class LoadedMap:
    """A map with what is known about where it came from."""

    map: OccupancyMap                               # the raw map (not inflated)
    url: str
    kind: str                                       # benchmark | nav2 | enc | scenario
    description: str
    projection: LocalTangentPlane | None = None     # charts: lat/lon <-> map metres
    start: tuple[float, ...] | None = None          # benchmark / scenario problem, map metres
    goal: tuple[float, float] | None = None
    goal_radius: float | None = None


def load_map_url(url: str, *, enc_defaults: EncOptions | None = None,
                 base_dir: Path | str | None = None) -> LoadedMap:
    """Load the map named by `url`; raises a MapError subclass naming the cause.

    `enc_defaults` are the options of plain ENC URLs (a scenario brings its own); URL options
    override both.
    """
    if not isinstance(url, str) or not url.strip():
        raise MapUrlError(f"empty map URL; expected one of {', '.join(URL_FORMS)}")
    text = url.strip()
    if text.startswith("file://"):
        text = text[len("file://"):]
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    scheme, sep, rest = text.partition(":")
    if sep and scheme == "benchmark":
        return _load_benchmark(url, rest)
    if sep and scheme == "scenario":
        body, options = _split_options(rest)
        return _load_scenario(url, body or DEFAULT_SCENARIO, options, base)
    if sep and scheme == "enc":
        body, options = _split_options(rest)
        return _load_enc(url, _resolve(body, base), options, enc_defaults)
    if sep and len(scheme) > 1 and "/" not in scheme and "\\" not in scheme:
        raise MapUrlError(f"unknown map URL scheme '{scheme}:' in {url!r}; "
                          f"expected one of {', '.join(URL_FORMS)}")
    body, options = _split_options(text)
    suffix = Path(body).suffix.lower()
    if suffix == ".000":
        return _load_enc(url, _resolve(body, base), options, enc_defaults)
    if suffix in (".yaml", ".yml"):
        path = _resolve(body, base)
        if is_file(path):
            doc = read_yaml_mapping(path, "map YAML")
            if "chart" in doc and "image" not in doc:
                return _load_scenario(url, str(path), options, base)
        if options:
            raise MapUrlError(f"a Nav2 map YAML takes no options, got {sorted(options)} in {url!r}")
        occ = load_nav2_map(path)
        return LoadedMap(map=occ, url=url, kind="nav2",
                         description=f"Nav2 map {path.name}: {occ.width} x {occ.height} cells "
                                     f"at {occ.resolution:g} m")
    raise MapUrlError(f"cannot tell what map {url!r} is (suffix {suffix or 'none'}); "
                      f"expected one of {', '.join(URL_FORMS)}")


def _resolve(body: str, base: Path) -> Path:
    if not body:
        raise MapUrlError("map URL names no file")
    path = Path(body).expanduser()
    return path if path.is_absolute() else base / path


def _split_options(body: str) -> tuple[str, dict[str, str]]:
    if "?" not in body:
        return body, {}
    path, query = body.split("?", 1)
    try:
        pairs = parse_qsl(query, keep_blank_values=True, strict_parsing=True)
    except ValueError as exc:
        raise MapUrlError(f"malformed map URL options {query!r}: {exc}") from exc
    options = {}
    for key, value in pairs:
        if key not in (*_OPTION_FIELDS, "bbox", "origin", "size"):
            raise MapUrlError(f"unknown map URL option {key!r}; known: "
                              f"{', '.join([*_OPTION_FIELDS, 'bbox', 'origin', 'size'])}")
        if key in options:
            raise MapUrlError(f"map URL option {key!r} given twice")
        options[key] = value
    return path, options


def _floats(key: str, value: str, count: int) -> list[float]:
    try:
        numbers = [float(v) for v in value.split(",")]
    except ValueError:
        numbers = []
    if len(numbers) != count or not all(math.isfinite(v) for v in numbers):
        raise MapMetadataError(f"map URL option {key}={value!r} must be {count} comma-separated "
                               f"finite numbers")
    return numbers


def _apply_options(base: EncOptions, options: dict[str, str]) -> EncOptions:
    changes = {}
    for key, field in _OPTION_FIELDS.items():
        if key in options:
            changes[field] = _floats(key, options[key], 1)[0]
    if "bbox" in options:
        if "origin" in options or "size" in options:
            raise MapUrlError("give the window as bbox=... or as origin=...&size=..., not both")
        south, west, north, east = _floats("bbox", options["bbox"], 4)
        changes["window"] = ChartWindow.from_bounds(south, west, north, east)
    elif "origin" in options or "size" in options:
        if not ("origin" in options and "size" in options):
            raise MapUrlError("a metric window needs both origin=lat,lon and size=width,height")
        lat, lon = _floats("origin", options["origin"], 2)
        width, height = _floats("size", options["size"], 2)
        changes["window"] = ChartWindow(lat, lon, width, height)
    return dataclasses.replace(base, **changes)


def _load_benchmark(url: str, body: str) -> LoadedMap:
    family, sep, seed_text = body.strip().rpartition(":")
    if sep and family not in FAMILIES:
        raise MapUrlError(f"unknown benchmark map family {family!r} in {url!r}; one of: "
                          f"{', '.join(FAMILIES)} ('benchmark:<family>:<seed>'), or "
                          f"'benchmark:<seed>' for the open maps")
    if not re.fullmatch(r"[0-9]+", seed_text):  # str.isdigit() also takes '²'...
        form = f"'benchmark:{family}:<seed>'" if sep else "'benchmark:<seed>'"
        raise MapUrlError(f"benchmark map URL needs a seed >= 0, {form}, got {url!r}")
    scenario = family_scenario(family, int(seed_text)) if sep else benchmark_scenario(int(seed_text))
    name = f"{family} " if sep else ""
    return LoadedMap(map=scenario.map, url=url, kind="benchmark",
                     description=f"benchmark map {name}seed {scenario.seed}: 500 x 500 m, "
                                 f"{scenario.obstacle_fraction:.0%} blocked",
                     start=scenario.start, goal=scenario.goal)


def _load_enc(url: str, path: Path, options: dict[str, str], defaults: EncOptions | None) -> LoadedMap:
    opts = _apply_options(defaults or EncOptions(), options)
    chart = load_enc(path, opts)
    return LoadedMap(map=chart.map, url=url, kind="enc", projection=chart.projection,
                     description=_chart_description(chart))


def _load_scenario(url: str, name: str, options: dict[str, str], base: Path) -> LoadedMap:
    path = name if ("/" not in name and not name.endswith((".yaml", ".yml"))) else str(_resolve(name, base))
    sc = load_scenario(path)
    opts = _apply_options(sc.options, options)
    chart = load_enc(sc.chart, opts)
    return LoadedMap(map=chart.map, url=url, kind="scenario", projection=chart.projection,
                     description=f"scenario {sc.name}: " + _chart_description(chart),
                     start=sc.start, goal=sc.goal, goal_radius=sc.goal_radius)


def _chart_description(chart) -> str:
    w = chart.window
    return (f"ENC {chart.cell_path.name}, {w.width:.0f} x {w.height:.0f} m from "
            f"({w.origin_lat:.6f}, {w.origin_lon:.6f}) at {chart.options.resolution:g} m "
            f"({chart.map.width} x {chart.map.height} cells), safety depth "
            f"{chart.options.safety_depth:g} m")
