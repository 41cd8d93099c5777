"""S-57 ENC cells (.000) -> occupancy map, through GDAL's S-57 driver (bundled with pyogrio).

Steps (the paper's Fig. 6 "ECDIS image -> binarisation map", done on the vector chart instead):

1. `read_chart_layers`: read the features from the cell (EPSG:4326 lon/lat), filtered to the
   window's bounding box;
2. `project_to_window`: transform them into the window's local tangent plane (projection.py:
   ENU at the window's south-west corner, x east / y north in metres, so map (0, 0) is that
   corner) and clip them to the window;
3. `rasterise_chart`: a cell is navigable only if it is inside the cell's coverage (M_COVR with
   CATCOV = 1) and inside a depth area (DEPARE, DRGARE) whose shallowest depth DRVAL1 is at least
   `safety_depth`; it is blocked when land (LNDARE), a shoreline construction (SLCONS),
   an obstruction, rock or wreck (OBSTRN, UWTROC, WRECKS), a fixed structure (PONTON, HULKES,
   FLODOC, PILPNT, MORFAC) or a depth area shallower than `safety_depth` touches it. Water with
   no charted depth (no depth area), and everything outside the coverage, is therefore blocked.
   Point features become discs of `point_obstacle_radius`, line features strips of
   `line_obstacle_width` (at least 1.5 cells wide, so a line is never leaky).

The raw chart is returned; inflation by the hull is a separate step (inflation.py).
"""
from __future__ import annotations

import dataclasses
import logging
import math
from pathlib import Path

import numpy as np
import shapely

from usv_core.maps.errors import (MapDataError, MapMetadataError, MapNotFoundError,
                                  MapWindowError, is_file)
from usv_core.maps.occupancy import OccupancyMap
from usv_core.maps.projection import LocalTangentPlane
from usv_core.maps.raster import MAX_CELLS, buffered, grid_shape, rasterise_polygons, validate_resolution

log = logging.getLogger(__name__)

#: Layers whose every feature is an obstacle.
OBSTACLE_LAYERS = ("LNDARE", "SLCONS", "OBSTRN", "UWTROC", "WRECKS",
                   "PONTON", "HULKES", "FLODOC", "PILPNT", "MORFAC")
#: Depth areas: navigable when DRVAL1 (m, shallowest depth of the area) >= safety depth.
DEPTH_LAYERS = ("DEPARE", "DRGARE")
COVERAGE_LAYER = "M_COVR"
CATCOV_COVERED = 1


@dataclasses.dataclass(frozen=True)
class ChartWindow:
    """The map's extent: a width x height (m) rectangle in the ENU tangent plane whose
    south-west corner is (origin_lat, origin_lon) (degrees, WGS-84) and map (0, 0)."""

    origin_lat: float
    origin_lon: float
    width: float   # m, east
    height: float  # m, north

    def __post_init__(self):
        for name in ("origin_lat", "origin_lon", "width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                    or not math.isfinite(value):
                raise MapWindowError(f"window {name} must be a finite number, got {value!r}")
        if not -90.0 < self.origin_lat < 90.0:
            raise MapWindowError(f"window origin_lat must be in (-90, 90) deg, got {self.origin_lat}")
        if not -180.0 <= self.origin_lon <= 180.0:
            raise MapWindowError(f"window origin_lon must be in [-180, 180] deg, got {self.origin_lon}")
        if self.width <= 0 or self.height <= 0:
            raise MapWindowError(f"window must have a positive size, got {self.width} m x {self.height} m")

    @classmethod
    def from_bounds(cls, south: float, west: float, north: float, east: float) -> "ChartWindow":
        """The window enclosing a lat/lon box (degrees); its origin is the box's SW corner."""
        for name, value, limit in (("south", south, 90.0), ("west", west, 180.0),
                                   ("north", north, 90.0), ("east", east, 180.0)):
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                    or not (math.isfinite(value) and -limit <= value <= limit):
                raise MapWindowError(f"window {name} must be a finite angle in [-{limit:g}, {limit:g}] deg, "
                                     f"got {value!r}")
        if not (south < north and west < east):
            raise MapWindowError(f"window bounds need south < north and west < east, got "
                                 f"south={south}, west={west}, north={north}, east={east}")
        lat = np.array([south, south, north, north], dtype=float)
        lon = np.array([west, east, west, east], dtype=float)
        xy = LocalTangentPlane(south, west).to_local(lat, lon)
        return cls(float(south), float(west), float(xy[:, 0].max()), float(xy[:, 1].max()))

    @property
    def projection(self) -> LocalTangentPlane:
        return LocalTangentPlane(self.origin_lat, self.origin_lon)

    def lonlat_bbox(self, margin: float = 0.0) -> tuple[float, float, float, float]:
        """(west, south, east, north) degrees enclosing the window grown by `margin` metres."""
        m = margin
        xs = np.array([-m, self.width + m, -m, self.width + m, 0.5 * self.width, 0.5 * self.width])
        ys = np.array([-m, -m, self.height + m, self.height + m, -m, self.height + m])
        latlon = self.projection.to_geodetic(xs, ys)
        return (float(latlon[:, 1].min()), float(latlon[:, 0].min()),
                float(latlon[:, 1].max()), float(latlon[:, 0].max()))


@dataclasses.dataclass(frozen=True)
class EncOptions:
    """How a cell is turned into a grid (lengths in m)."""

    resolution: float = 2.0             # m per cell
    safety_depth: float = 1.0           # m: depth areas with DRVAL1 < this are obstacles
    point_obstacle_radius: float = 5.0  # m: disc around a point rock / wreck / obstruction
    line_obstacle_width: float = 2.0    # m: width of a line structure (pier, breakwater)
    window: ChartWindow | None = None   # None: the bounding box of the cell's coverage
    frame_id: str = "map"
    max_cells: int = MAX_CELLS

    def validate(self) -> None:
        validate_resolution(self.resolution)
        for name in ("safety_depth", "point_obstacle_radius", "line_obstacle_width"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                    or not math.isfinite(value):
                raise MapMetadataError(f"{name} must be a finite number of metres, got {value!r}")
        if self.point_obstacle_radius < 0 or self.line_obstacle_width < 0:
            raise MapMetadataError("point_obstacle_radius and line_obstacle_width must be >= 0 m")
        if not self.frame_id:
            raise MapMetadataError("frame_id must be a non-empty string")


@dataclasses.dataclass(frozen=True, eq=False)
class EncChart:
    """A rasterised chart window with its projection (lat/lon <-> map metres)."""

    map: OccupancyMap
    window: ChartWindow
    cell_path: Path
    options: EncOptions
    feature_counts: dict[str, int]   # features of each layer that fell in the window

    @property
    def projection(self) -> LocalTangentPlane:
        return self.window.projection

    def to_map(self, lat, lon) -> np.ndarray:
        """(N, 2) map metres of geodetic points (degrees)."""
        return self.projection.to_local(lat, lon)

    def to_latlon(self, x, y) -> np.ndarray:
        """(N, 2) [lat, lon] degrees of map points (m)."""
        return self.projection.to_geodetic(x, y)


@dataclasses.dataclass
class _Layers:
    coverage: list
    depth_areas: list          # (geometry, drval1 or nan)
    obstacles: dict[str, list]


def load_enc(path, options: EncOptions | None = None) -> EncChart:
    """Rasterise the S-57 cell at `path` to an occupancy map (see the module docstring)."""
    opts = options or EncOptions()
    opts.validate()
    cell = Path(path)
    if not is_file(cell):
        raise MapNotFoundError(f"ENC cell {cell} does not exist")
    window = opts.window
    if window is not None:
        grid_shape(window.width, window.height, opts.resolution, opts.max_cells)  # before reading
    names = _list_layers(cell)
    coverage_lonlat = _read_coverage(cell, names)
    if window is None:
        west, south, east, north = shapely.union_all(coverage_lonlat).bounds
        window = ChartWindow.from_bounds(south, west, north, east)
    shape = grid_shape(window.width, window.height, opts.resolution, opts.max_cells)

    margin = opts.point_obstacle_radius + opts.line_obstacle_width + 2.0 * opts.resolution
    layers = read_chart_layers(cell, names, window.lonlat_bbox(margin), coverage_lonlat)
    projected = project_to_window(layers, window, margin)
    if not any(not g.is_empty for g in projected.coverage):
        cw, cs, ce, cn = shapely.union_all(coverage_lonlat).bounds
        raise MapWindowError(
            f"window (SW corner {window.origin_lat:.6f}, {window.origin_lon:.6f}; "
            f"{window.width:.0f} m x {window.height:.0f} m) lies outside the coverage of {cell.name} "
            f"(lat {cs:.4f}..{cn:.4f}, lon {cw:.4f}..{ce:.4f})")
    occupied = rasterise_chart(projected, shape, opts)
    counts = {name: sum(1 for g in geoms if not g.is_empty) for name, geoms in projected.obstacles.items()}
    counts["depth_areas"] = sum(1 for g, _ in projected.depth_areas if not g.is_empty)
    occ_map = OccupancyMap(occupied=occupied, resolution=opts.resolution, frame_id=opts.frame_id)
    log.info("ENC %s: %d x %d cells at %.2f m, %.1f %% blocked", cell.name, shape[1], shape[0],
             opts.resolution, 100.0 * occupied.mean())
    return EncChart(map=occ_map, window=window, cell_path=cell, options=opts, feature_counts=counts)


def _read(cell: Path, layer: str, columns: list[str], bbox=None):
    """(geometries, {column: values}) of one layer; GDAL's errors become MapDataError."""
    import pyogrio
    from pyogrio.errors import DataLayerError, DataSourceError
    try:
        meta, _fids, wkb, fields = pyogrio.raw.read(str(cell), layer=layer, columns=columns,
                                                    bbox=bbox)[:4]
    except (DataSourceError, DataLayerError) as exc:  # CRS, feature, geometry, field errors too
        raise MapDataError(f"ENC cell {cell}: cannot read layer {layer}: {exc}") from exc
    try:
        geoms = shapely.from_wkb(wkb)
    except shapely.errors.ShapelyError as exc:  # e.g. an unclosed ring from a corrupt cell
        raise MapDataError(f"ENC cell {cell}: corrupt geometry in layer {layer}: {exc}") from exc
    keep = np.array([g is not None for g in geoms], dtype=bool)
    values = {name: np.asarray(col)[keep] for name, col in zip(meta["fields"], fields)}
    return list(geoms[keep]), values


def _list_layers(cell: Path) -> set[str]:
    import pyogrio
    from pyogrio.errors import DataSourceError
    try:
        info = pyogrio.read_info(str(cell), layer=0)
        names = {str(row[0]) for row in pyogrio.list_layers(str(cell))}
    except DataSourceError as exc:
        raise MapDataError(f"ENC cell {cell} is not a readable S-57 file "
                           f"(truncated or corrupt?): {exc}") from exc
    if info.get("driver") != "S57":
        raise MapDataError(f"{cell} is read by GDAL's {info.get('driver')} driver, not S57: "
                           f"not an S-57 ENC cell")
    return names


def _read_coverage(cell: Path, names: set[str]) -> list:
    """The cell's covered area (M_COVR with CATCOV = 1), in lon/lat."""
    if COVERAGE_LAYER not in names:
        raise MapDataError(f"ENC cell {cell} has no {COVERAGE_LAYER} (coverage) layer: "
                           f"truncated or not an ENC cell")
    geoms, fields = _read(cell, COVERAGE_LAYER, ["CATCOV"])
    covered = [g for g, cat in zip(geoms, fields["CATCOV"])
               if cat == CATCOV_COVERED and shapely.get_dimensions(g) == 2]
    if not covered:
        raise MapDataError(f"ENC cell {cell}: {COVERAGE_LAYER} has no covered area (CATCOV = 1)")
    return covered


def read_chart_layers(cell: Path, names: set[str], bbox_lonlat, coverage_lonlat: list) -> _Layers:
    """Step 1: coverage, depth areas and obstacle features (lon/lat) inside `bbox_lonlat`."""
    depth_areas = []
    for layer in DEPTH_LAYERS:
        if layer in names:
            geoms, fields = _read(cell, layer, ["DRVAL1"], bbox_lonlat)
            depth_areas += [(g, float(d)) for g, d in zip(geoms, fields["DRVAL1"])]
    obstacles = {}
    for layer in OBSTACLE_LAYERS:
        if layer in names:
            obstacles[layer] = _read(cell, layer, [], bbox_lonlat)[0]
    return _Layers(coverage=list(coverage_lonlat), depth_areas=depth_areas, obstacles=obstacles)


def project_to_window(layers: _Layers, window: ChartWindow, margin: float) -> _Layers:
    """Step 2: lon/lat -> window metres (ENU at the window's SW corner), clipped to the window
    grown by `margin` m (so discs and strips near the edge are complete)."""
    fwd = window.projection.transform_lonlat_array
    box = (-margin, -margin, window.width + margin, window.height + margin)

    def convert(geoms):
        if not geoms:
            return []
        metric = shapely.transform(np.asarray(geoms, dtype=object), fwd)
        return list(shapely.clip_by_rect(metric, *box))

    depth_geoms = convert([g for g, _ in layers.depth_areas])
    return _Layers(coverage=convert(layers.coverage),
                   depth_areas=list(zip(depth_geoms, (d for _, d in layers.depth_areas))),
                   obstacles={name: convert(g) for name, g in layers.obstacles.items()})


def rasterise_chart(layers: _Layers, shape: tuple[int, int], opts: EncOptions) -> np.ndarray:
    """Step 3: occupied = not (covered and deep enough) or touched by an obstacle."""
    res = opts.resolution
    covered = rasterise_polygons(layers.coverage, shape, res)
    deep = rasterise_polygons([g for g, d in layers.depth_areas if d >= opts.safety_depth],
                              shape, res)
    shallow = [g for g, d in layers.depth_areas if not d >= opts.safety_depth]  # NaN -> shallow
    hazards = []
    half_line = max(0.5 * opts.line_obstacle_width, 0.75 * res)
    point_radius = max(opts.point_obstacle_radius, 0.75 * res)
    for geoms in layers.obstacles.values():
        hazards += buffered(geoms, point_radius, half_line)
    blocked = rasterise_polygons(shallow + hazards, shape, res)
    return ~(covered & deep) | blocked
