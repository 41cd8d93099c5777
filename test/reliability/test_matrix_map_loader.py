"""Bad-input matrix of the map_loader: /load_map requests naming bad charts.

Every numeric key of a Nav2 map YAML with NaN, inf and a huge value, malformed and hostile YAML,
bad images (corrupt, truncated, zero-size), truncated and corrupt S-57 cells, ENC URL options
with bad numbers and windows, and malformed URLs. Each gets its exact LoadMap error code with a
message naming the key, option or file; the loader keeps serving the previous map (/get_map
unchanged, nothing new on the latched /map) and loads the next good chart.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from nav_msgs.msg import OccupancyGrid
from nav_msgs.srv import GetMap
from rclpy.parameter import Parameter

from conftest import ENC_CELL
from reliability_harness import BAD_NUMBERS, Peer, ids, module_context  # noqa: F401
from usv_common.qos import LATCHED
from usv_core.maps.nav2_yaml import save_nav2_map
from usv_core.maps.occupancy import OccupancyMap
from usv_interfaces.srv import LoadMap
from usv_planner_pkg.map_loader_node import MapLoaderNode

R = LoadMap.Response
#: A one-byte corruption of the cell that makes GDAL hand out an unclosed polygon ring.
GEOS_CORRUPTION = (970, 0)


class LoaderHarness(Peer):
    def __init__(self, ctx, start_url: str):
        self.loader = MapLoaderNode(context=ctx, parameter_overrides=[
            Parameter("map_url", value=start_url), Parameter("publish_inflated", value=False)])
        super().__init__(self.loader, "map_loader_matrix_peer")
        node = self.node
        self.maps: list[OccupancyGrid] = []
        node.create_subscription(OccupancyGrid, "/map", self.maps.append, LATCHED)
        self.load_client = node.create_client(LoadMap, "/load_map")
        self.get_client = node.create_client(GetMap, "/get_map")
        assert self.spin_until(lambda: self.maps and node.count_publishers("/rosout") > 0)

    def load(self, url: str) -> LoadMap.Response:
        return self.call(self.load_client, LoadMap.Request(map_url=url), timeout=60.0)

    def served_shape(self) -> tuple[int, int]:
        m = self.call(self.get_client, GetMap.Request()).map
        return m.info.width, m.info.height


class Charts:
    """Two good Nav2 maps (A: 40 x 30 cells, B: 50 x 20) and a folder for the bad ones."""

    def __init__(self, root: Path):
        self.root = root
        occ = np.zeros((30, 40), dtype=bool)
        occ[10:15, 10:20] = True
        self.a = str(save_nav2_map(OccupancyMap(occ, 0.5), root / "a.yaml"))
        self.b = str(save_nav2_map(OccupancyMap(np.zeros((20, 50), dtype=bool), 1.0), root / "b.yaml"))
        self.good = yaml.safe_load(Path(self.a).read_text())
        self.good["image"] = str(root / "a.pgm")

    def nav2(self, name: str, text: str | None = None, **changes) -> str:
        """A map YAML: the good one with `changes` (None removes a key), or the raw `text`."""
        path = self.root / f"{name}.yaml"
        if text is None:
            doc = {k: v for k, v in {**self.good, **changes}.items() if v is not None}
            text = yaml.safe_dump(doc)
        path.write_text(text)
        return str(path)

    def raw_nav2(self, name: str, key: str, literal: str) -> str:
        """The good YAML with `key: literal` written verbatim (e.g. .nan, a 400-digit integer)."""
        text = yaml.safe_dump({k: ("LITERALPLACEHOLDER" if k == key else v) for k, v in self.good.items()})
        return self.nav2(name, text.replace("LITERALPLACEHOLDER", literal))

    def image(self, name: str, data: bytes) -> str:
        (self.root / name).write_bytes(data)
        return self.nav2(name.replace(".", "_"), image=str(self.root / name))

    def cell(self, name: str, data: bytes) -> str:
        (self.root / name).write_bytes(data)
        return str(self.root / name)


def _yaml_number(value: float) -> str:
    return {"nan": ".nan", "inf": ".inf", "-inf": "-.inf"}.get(str(value), repr(value))


def _corrupt(data: bytes, offset: int, value: int) -> bytes:
    b = bytearray(data)
    b[offset] = value
    return bytes(b)


# (case, url builder(charts), code, words of the message)
NAV2_NUMERIC = {"resolution": "resolution", "occupied_thresh": "occupied_thresh", "free_thresh": "free_thresh"}
CASES = [
    *[(f"yaml.{key}={name}", (lambda c, k=key, v=value, n=name: c.raw_nav2(f"{k}_{n}", k, _yaml_number(v))),
       R.INVALID_MAP_METADATA, f"key '{key}'") for key in NAV2_NUMERIC for name, value in BAD_NUMBERS.items()],
    *[(f"yaml.origin[{i}]={name}", (lambda c, i=i, v=value, n=name: c.raw_nav2(
        f"origin{i}_{n}", "origin", "[" + ", ".join(_yaml_number(v) if j == i else "0.0" for j in range(3)) + "]")),
       R.INVALID_MAP_METADATA, "key 'origin'") for i in range(3) for name, value in BAD_NUMBERS.items()
      if not (i == 2 and name == "huge")],
    ("yaml.origin[2]=huge", lambda c: c.raw_nav2("yawhuge", "origin", "[0.0, 0.0, 1.0e300]"),
     R.INVALID_MAP_METADATA, "key 'origin'"),
    ("yaml.resolution=400-digit-integer", lambda c: c.raw_nav2("bigint", "resolution", "1" + "0" * 400),
     R.INVALID_MAP_METADATA, "key 'resolution'"),
    ("yaml.origin=400-digit-integer", lambda c: c.raw_nav2("bigint_o", "origin", "[1" + "0" * 400 + ", 0, 0]"),
     R.INVALID_MAP_METADATA, "key 'origin'"),
    ("yaml.resolution=0", lambda c: c.nav2("res0", resolution=0.0), R.INVALID_MAP_METADATA, "key 'resolution'"),
    ("yaml.resolution=-1", lambda c: c.nav2("resneg", resolution=-1.0), R.INVALID_MAP_METADATA, "key 'resolution'"),
    ("yaml.resolution=string", lambda c: c.nav2("resstr", resolution="fine"), R.INVALID_MAP_METADATA, "key 'resolution'"),
    ("yaml.negate=2", lambda c: c.nav2("neg2", negate=2), R.INVALID_MAP_METADATA, "key 'negate'"),
    ("yaml.mode=unknown", lambda c: c.nav2("mode", mode="fancy"), R.INVALID_MAP_METADATA, "key 'mode'"),
    ("yaml.thresholds-inverted", lambda c: c.nav2("inv", free_thresh=0.9, occupied_thresh=0.1),
     R.INVALID_MAP_METADATA, "free_thresh"),
    ("yaml.image-missing", lambda c: c.nav2("noimg", image=None), R.INVALID_MAP_METADATA, "missing key 'image'"),
    ("yaml.image-not-found", lambda c: c.nav2("gone", image="gone.pgm"), R.MAP_DOES_NOT_EXIST, "gone.pgm"),
    ("yaml.not-a-mapping", lambda c: c.nav2("list", "- 1\n- 2\n"), R.INVALID_MAP_METADATA, "mapping"),
    ("yaml.empty-file", lambda c: c.nav2("empty", ""), R.INVALID_MAP_METADATA, "mapping"),
    ("yaml.not-yaml", lambda c: c.nav2("broken", "image: [unclosed\n"), R.INVALID_MAP_METADATA, "not valid YAML"),
    ("yaml.deeply-nested", lambda c: c.nav2("deep", "[" * 20000 + "]" * 20000), R.INVALID_MAP_METADATA, "YAML"),
    ("yaml.python-tag", lambda c: c.nav2("tag", "!!python/object/apply:os.system ['true']\n"),
     R.INVALID_MAP_METADATA, "not valid YAML"),
    ("image.not-an-image", lambda c: c.image("text.pgm", b"not an image\n"), R.INVALID_MAP_DATA, "not a readable image"),
    ("image.truncated-png", lambda c: c.image("cut.png", _png()[:60]),
     R.INVALID_MAP_DATA, "cut.png"),
    ("image.zero-size", lambda c: c.image("zero.pgm", b"P5\n0 0\n255\n"), R.INVALID_MAP_DATA, "zero.pgm"),
    ("image.empty-file", lambda c: c.image("nothing.png", b""), R.INVALID_MAP_DATA, "nothing.png"),
    ("enc.truncated-cell", lambda c: c.cell("TRUNC.000", ENC_CELL.read_bytes()[:100_000]),
     R.INVALID_MAP_DATA, "TRUNC.000"),
    ("enc.empty-cell", lambda c: c.cell("EMPTY.000", b""), R.INVALID_MAP_DATA, "EMPTY.000"),
    ("enc.corrupt-geometry", lambda c: c.cell("RING.000", _corrupt(ENC_CELL.read_bytes(), *GEOS_CORRUPTION)),
     R.INVALID_MAP_DATA, "RING.000"),
    ("enc.not-a-cell", lambda c: c.cell("TEXT.000", b"hello, chart\n" * 100), R.INVALID_MAP_DATA, "TEXT.000"),
    *[(f"enc.option.resolution={name}", (lambda c, v=value: f"{ENC_CELL}?resolution={v}"),
       R.INVALID_MAP_METADATA, "resolution") for name, value in BAD_NUMBERS.items()],
    *[(f"enc.option.{opt}={name}", (lambda c, o=opt, v=value: f"{ENC_CELL}?{o}={v}"),
       R.INVALID_MAP_METADATA, opt) for opt in ("safety_depth", "point_radius", "line_width")
      for name, value in BAD_NUMBERS.items() if name != "huge"],
    *[(f"enc.option.bbox={name}", (lambda c, v=value: f"{ENC_CELL}?bbox=59.59,-151.43,{v},-151.39"),
       R.INVALID_MAP_METADATA, "bbox") for name, value in BAD_NUMBERS.items() if name != "huge"],
    ("enc.option.bbox=huge", lambda c: f"{ENC_CELL}?bbox=59.59,-151.43,1e300,-151.39", R.INVALID_WINDOW, "window"),
    ("enc.option.bbox-outside-cell", lambda c: f"{ENC_CELL}?bbox=61,-150,61.1,-149.9", R.INVALID_WINDOW, "outside the coverage"),
    ("enc.option.bbox-inverted", lambda c: f"{ENC_CELL}?bbox=59.61,-151.43,59.59,-151.39", R.INVALID_WINDOW, "south < north"),
    ("enc.option.resolution-too-fine", lambda c: f"{ENC_CELL}?resolution=0.01", R.MAP_TOO_LARGE, "cells"),
    ("enc.option.unknown", lambda c: f"{ENC_CELL}?colour=red", R.INVALID_URL, "unknown map URL option"),
    ("enc.option.twice", lambda c: f"{ENC_CELL}?resolution=5&resolution=6", R.INVALID_URL, "twice"),
    ("enc.missing-cell", lambda c: str(c.root / "MISSING.000"), R.MAP_DOES_NOT_EXIST, "does not exist"),
    ("url.empty", lambda c: "", R.INVALID_URL, "empty map URL"),
    ("url.unknown-scheme", lambda c: "ftp://charts/cell.000", R.INVALID_URL, "unknown map URL scheme"),
    ("url.no-suffix", lambda c: str(c.root / "chart"), R.INVALID_URL, "cannot tell what map"),
    ("url.name-too-long", lambda c: str(c.root / ("x" * 5000 + ".yaml")), R.MAP_DOES_NOT_EXIST, "does not exist"),
    ("url.benchmark-seed=-1", lambda c: "benchmark:-1", R.INVALID_URL, "seed"),
    ("url.benchmark-seed=non-ascii-digit", lambda c: "benchmark:\u00b2", R.INVALID_URL, "seed"),
    ("url.benchmark-family-unknown", lambda c: "benchmark:forest:3", R.INVALID_URL, "family 'forest'"),
    ("url.benchmark-family-seed-missing", lambda c: "benchmark:maze:", R.INVALID_URL, "seed"),
    ("url.scenario-unknown", lambda c: "scenario:atlantis", R.MAP_DOES_NOT_EXIST, "atlantis"),
]


def _png() -> bytes:
    import io
    from PIL import Image
    buf = io.BytesIO()
    Image.fromarray(np.full((30, 40), 254, dtype=np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


@pytest.fixture(scope="module")
def charts(tmp_path_factory):
    return Charts(tmp_path_factory.mktemp("charts"))


@pytest.fixture(scope="module")
def loader(module_context, charts):
    h = LoaderHarness(module_context, charts.a)
    yield h
    h.close()


@pytest.mark.parametrize("case, build, code, words", CASES, ids=ids(CASES))
def test_service_load_map_refused_keeps_the_previous_map(loader, charts, case, build, code, words):
    if loader.loader.current.url != charts.a:
        assert loader.load(charts.a).error_code == R.RESULT_SUCCESS
    url = build(charts)
    n_maps, since = len(loader.maps), loader.mark()
    resp = loader.load(url)
    assert resp.error_code == code and words in resp.error_msg, (resp.error_code, resp.error_msg)
    assert resp.map.info.width == 0                       # no payload on failure
    assert loader.loader.current.url == charts.a          # the previous map is kept...
    assert loader.served_shape() == (40, 30)              # ...and served
    loader.wait_rejection(since, "/load_map", f"code {code}", "keeping")
    loader.settle(0.1)
    assert len(loader.maps) == n_maps                     # nothing new on /map
    ok = loader.load(charts.b)                            # the next good chart is loaded
    assert ok.error_code == R.RESULT_SUCCESS, ok.error_msg
    assert loader.spin_until(lambda: len(loader.maps) > n_maps and loader.maps[-1].info.width == 50)
    assert loader.served_shape() == (50, 20)
