"""Rasterisation of metric (map-frame) shapely geometries onto an occupancy grid.

A cell is marked when its centre lies inside or on the boundary of a polygon (Pillow's polygon
fill, whose vertices snap to the nearest cell centre: shapes grow by at most half a cell, the
conservative side for obstacles). Lines and points are given an area first by the caller
(`shapely.buffer`). The grid size is checked against the cell limit before allocating.
"""
from __future__ import annotations

import math

import numpy as np
import shapely
from PIL import Image, ImageDraw

from usv_core.maps.errors import MapMetadataError, MapTooLargeError
from usv_core.maps.occupancy import MAX_RESOLUTION, MIN_RESOLUTION

#: Largest grid any loader builds (cells); bigger requests are refused before allocating.
MAX_CELLS = 100_000_000


def validate_resolution(resolution, what: str = "resolution") -> float:
    """The resolution as a float (m per cell), or MapMetadataError if not finite and > 0."""
    if isinstance(resolution, bool) or not isinstance(resolution, (int, float, np.floating, np.integer)):
        raise MapMetadataError(f"{what} must be a number of metres per cell, got {resolution!r}")
    value = float(resolution)
    if not (math.isfinite(value) and value > 0.0):
        raise MapMetadataError(f"{what} must be > 0 m per cell, got {value}")
    if not MIN_RESOLUTION <= value <= MAX_RESOLUTION:
        raise MapMetadataError(f"{what} must be in [{MIN_RESOLUTION:g}, {MAX_RESOLUTION:g}] m per cell, got {value:g}")
    return value


def grid_shape(width_m: float, height_m: float, resolution: float,
               max_cells: int = MAX_CELLS) -> tuple[int, int]:
    """(height, width) in cells covering width_m x height_m; refuses > max_cells before allocating."""
    resolution = validate_resolution(resolution)
    nx = max(1, int(math.ceil(width_m / resolution - 1e-9)))
    ny = max(1, int(math.ceil(height_m / resolution - 1e-9)))
    if nx * ny > max_cells:
        raise MapTooLargeError(
            f"a {width_m:.0f} m x {height_m:.0f} m window at {resolution:g} m per cell needs "
            f"{nx} x {ny} = {nx * ny:,} cells, more than the limit of {max_cells:,}; "
            f"use a coarser resolution or a smaller window")
    return ny, nx


def rasterise_polygons(geometries, shape: tuple[int, int], resolution: float,
                       origin_xy: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Boolean (height, width) grid, True where a cell centre is covered by a polygon.

    `geometries`: iterable of shapely geometries in map metres (polygonal parts are used; other
    parts are ignored). Row iy covers y in [oy + iy*res, oy + (iy+1)*res) (OccupancyGrid layout).
    """
    height, width = shape
    ox, oy = origin_xy
    canvas = Image.new("1", (width, height), 0)
    draw = ImageDraw.Draw(canvas)
    out = np.zeros(shape, dtype=bool)
    holes_done = False
    for geom in geometries:
        for poly in _polygons(geom):
            exterior = _to_pixels(poly.exterior.coords, resolution, ox, oy)
            if len(exterior) < 3:
                continue
            if not poly.interiors:
                draw.polygon(exterior, fill=1)
                continue
            # A polygon with holes is drawn alone, so its holes erase nothing of its neighbours.
            x0, y0, x1, y1 = _pixel_bbox(exterior, width, height)
            if x0 > x1 or y0 > y1:
                continue
            sub = Image.new("1", (x1 - x0 + 1, y1 - y0 + 1), 0)
            sub_draw = ImageDraw.Draw(sub)
            sub_draw.polygon([(px - x0, py - y0) for px, py in exterior], fill=1)
            for ring in poly.interiors:
                hole = _to_pixels(ring.coords, resolution, ox, oy)
                if len(hole) >= 3:
                    sub_draw.polygon([(px - x0, py - y0) for px, py in hole], fill=0)
            out[y0:y1 + 1, x0:x1 + 1] |= np.asarray(sub, dtype=bool)
            holes_done = True
    filled = np.asarray(canvas, dtype=bool)
    return (out | filled) if holes_done else filled.copy()


def _polygons(geom):
    if geom is None or geom.is_empty:
        return
    kind = geom.geom_type
    if kind == "Polygon":
        yield geom
    elif kind in ("MultiPolygon", "GeometryCollection"):
        for part in geom.geoms:
            yield from _polygons(part)


def _to_pixels(coords, resolution: float, ox: float, oy: float) -> list[tuple[float, float]]:
    """Map metres -> Pillow pixel coordinates (integers at cell centres)."""
    xy = np.asarray(coords, dtype=float)[:, :2]
    px = (xy[:, 0] - ox) / resolution - 0.5
    py = (xy[:, 1] - oy) / resolution - 0.5
    return list(zip(px.tolist(), py.tolist()))


def _pixel_bbox(pixels, width: int, height: int) -> tuple[int, int, int, int]:
    arr = np.asarray(pixels)
    x0 = max(int(math.floor(arr[:, 0].min())), 0)
    y0 = max(int(math.floor(arr[:, 1].min())), 0)
    x1 = min(int(math.ceil(arr[:, 0].max())), width - 1)
    y1 = min(int(math.ceil(arr[:, 1].max())), height - 1)
    return x0, y0, x1, y1


def buffered(geometries, point_radius: float, line_half_width: float) -> list:
    """Give points and lines an area: points -> discs of point_radius, lines -> strips."""
    out = []
    for geom in geometries:
        if geom is None or geom.is_empty:
            continue
        dim = shapely.get_dimensions(geom)
        if dim == 2:
            out.append(geom)
        elif dim == 1:
            out.append(shapely.buffer(geom, line_half_width, quad_segs=4))
        else:
            out.append(shapely.buffer(geom, point_radius, quad_segs=8))
    return out
