"""Nav2 map_server maps: YAML metadata + PGM/PNG image, loading and export.

The semantics are nav2_map_server's (map_io.cpp):

* required keys `image` (path, relative to the YAML file), `resolution` (m/cell, > 0), `origin`
  [x, y, yaw] (pose of the lower-left pixel in `map`), `negate` (0/1), `occupied_thresh`,
  `free_thresh` (0..1); optional `mode` = trinary (default) | scale | raw;
* colour images are averaged to grey; p = (255 - grey) / 255 (or grey / 255 with negate);
* trinary: p > occupied_thresh -> 100, p < free_thresh -> 0, else unknown (-1);
  scale: the same, with values in between scaled to 0..100 and any transparency -> unknown;
  raw: the grey value itself (0..100), anything else unknown;
* the top image row is the map's highest row.

Our OccupancyMap is binary: values >= 65 become occupied (OccupancyMap.from_grid_values), -1
unknown (blocked for the planner). This is also the loader for chart images (a binarised ECDIS
screenshot, as in the paper's Fig. 6): give the image a YAML with its resolution and origin.
Export writes trinary maps as map_saver does (0 occupied, 254 free, 205 unknown).
"""
from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import yaml

from usv_core.maps.errors import MapDataError, MapMetadataError, MapNotFoundError, MapTooLargeError, is_file
from usv_core.limits import MAX_COORDINATE
from usv_core.maps.occupancy import MAX_RESOLUTION, MIN_RESOLUTION, OCCUPIED, UNKNOWN, OccupancyMap
from usv_core.maps.raster import MAX_CELLS
from usv_core.maps.yaml_keys import Keys, read_yaml_mapping

MODES = ("trinary", "scale", "raw")
#: Pixel values written by export (map_saver's trinary convention).
PGM_FREE, PGM_OCCUPIED, PGM_UNKNOWN = 254, 0, 205


@dataclasses.dataclass(frozen=True)
class Nav2MapMetadata:
    image: Path                   # resolved image path
    resolution: float             # m per pixel
    origin: tuple[float, float, float]
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str = "trinary"


def read_nav2_metadata(yaml_path) -> Nav2MapMetadata:
    """Parse and validate a map YAML (errors name the key)."""
    path = Path(yaml_path)
    doc = read_yaml_mapping(path, "map YAML")
    keys = Keys(doc, f"map YAML {path}")
    image = keys.string("image")
    resolution = keys.number("resolution", lo=0.0, lo_open=True)
    if not MIN_RESOLUTION <= resolution <= MAX_RESOLUTION:
        raise keys.fail("resolution", f"{resolution:g} m per cell is implausible (allowed: {MIN_RESOLUTION:g} "
                                      f"to {MAX_RESOLUTION:g})")
    origin = keys.numbers("origin", 3)
    if max(abs(origin[0]), abs(origin[1])) > MAX_COORDINATE:
        raise keys.fail("origin", f"must lie within {MAX_COORDINATE:g} m of the frame's origin, got {origin}")
    negate_raw = keys.value("negate")
    if isinstance(negate_raw, bool):
        negate = negate_raw
    elif isinstance(negate_raw, int) and negate_raw in (0, 1):
        negate = bool(negate_raw)
    else:
        raise keys.fail("negate", f"must be 0 or 1 (or a boolean), got {negate_raw!r}")
    occupied = keys.number("occupied_thresh", lo=0.0, hi=1.0)
    free = keys.number("free_thresh", lo=0.0, hi=1.0)
    if not free < occupied:
        raise keys.fail("free_thresh", f"({free}) must be below occupied_thresh ({occupied})")
    mode = keys.string("mode", "trinary", choices=MODES)
    image_path = Path(image)
    if not image_path.is_absolute():
        image_path = path.parent / image_path
    return Nav2MapMetadata(image=image_path, resolution=resolution, origin=tuple(origin),
                           negate=negate, occupied_thresh=occupied, free_thresh=free, mode=mode)


def load_nav2_map(yaml_path, *, frame_id: str = "map", max_cells: int = MAX_CELLS) -> OccupancyMap:
    """Load a Nav2 map (YAML + image) as an OccupancyMap."""
    meta = read_nav2_metadata(yaml_path)
    values = read_map_image(meta, max_cells=max_cells)
    height, width = values.shape
    return OccupancyMap.from_grid_values(np.flipud(values), width, height, meta.resolution,
                                         meta.origin, frame_id)


def read_map_image(meta: Nav2MapMetadata, *, max_cells: int = MAX_CELLS) -> np.ndarray:
    """int16 (rows top-down) OccupancyGrid values of the map image, per `meta.mode`."""
    from PIL import Image, UnidentifiedImageError
    if not is_file(meta.image):
        raise MapNotFoundError(f"map image {meta.image} (key 'image') not found")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            img = Image.open(meta.image)
    except Image.DecompressionBombError as exc:
        raise MapTooLargeError(f"map image {meta.image} is too large (limit {max_cells:,} cells): "
                               f"{exc}") from exc
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        raise MapDataError(f"map image {meta.image} is not a readable image: {exc}") from exc
    with img:
        width, height = img.size
        if width == 0 or height == 0:
            raise MapDataError(f"map image {meta.image} has no pixels ({width} x {height})")
        if width * height > max_cells:  # checked from the header, before decoding
            raise MapTooLargeError(f"map image {meta.image} has {width} x {height} = "
                                   f"{width * height:,} pixels, more than the limit of {max_cells:,}")
        try:
            img.load()
            has_alpha = img.mode in ("LA", "RGBA", "PA") or "transparency" in img.info
            rgba = np.asarray(img.convert("RGBA"), dtype=np.float64)
        except (OSError, ValueError, SyntaxError) as exc:
            raise MapDataError(f"map image {meta.image} cannot be decoded: {exc}") from exc
    grey = rgba[..., :3].mean(axis=2)                      # 0..255, nav2 averages the channels
    if meta.mode == "raw":
        values = np.rint(grey).astype(np.int16)
        return np.where((values >= 0) & (values <= OCCUPIED), values, UNKNOWN).astype(np.int16)
    p = grey / 255.0 if meta.negate else (255.0 - grey) / 255.0
    values = np.full(grey.shape, UNKNOWN, dtype=np.int16)
    values[p > meta.occupied_thresh] = OCCUPIED
    values[p < meta.free_thresh] = 0
    if meta.mode == "scale":
        between = (p >= meta.free_thresh) & (p <= meta.occupied_thresh)
        scaled = (p - meta.free_thresh) / (meta.occupied_thresh - meta.free_thresh) * OCCUPIED
        values[between] = np.rint(scaled[between]).astype(np.int16)
        if has_alpha:
            values[rgba[..., 3] < 255.0] = UNKNOWN
    return values


def save_nav2_map(occ_map: OccupancyMap, yaml_path, image_format: str = "pgm") -> Path:
    """Write `occ_map` as a Nav2 map: <stem>.yaml + <stem>.pgm|png (trinary). Returns the YAML."""
    from PIL import Image
    fmt = image_format.lower()
    if fmt not in ("pgm", "png"):
        raise MapMetadataError(f"image_format must be 'pgm' or 'png', got {image_format!r}")
    path = Path(yaml_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    image_path = path.with_suffix("." + fmt)
    pixels = np.full(occ_map.occupied.shape, PGM_FREE, dtype=np.uint8)
    if occ_map.unknown is not None:
        pixels[occ_map.unknown] = PGM_UNKNOWN
    pixels[occ_map.occupied] = PGM_OCCUPIED
    Image.fromarray(np.flipud(pixels), mode="L").save(image_path)
    meta = {
        "image": image_path.name,
        "mode": "trinary",
        "resolution": float(occ_map.resolution),
        "origin": [float(v) for v in occ_map.origin],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,  # 205 (unknown) stays unknown: (255 - 205) / 255 = 0.196...
    }
    path.write_text(yaml.safe_dump(meta, sort_keys=False), encoding="utf-8")
    return path

