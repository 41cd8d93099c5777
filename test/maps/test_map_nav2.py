"""Nav2 map_server YAML + image: semantics, export round trip, chart images, bad input."""
import numpy as np
import pytest
import yaml
from PIL import Image

from usv_core.maps.benchmark import benchmark_map
from usv_core.maps.errors import MapDataError, MapMetadataError, MapNotFoundError, MapTooLargeError
from usv_core.maps.nav2_yaml import load_nav2_map, save_nav2_map
from usv_core.maps.occupancy import OccupancyMap

GOOD = {"image": "map.pgm", "resolution": 0.5, "origin": [-10.0, 5.0, 0.0], "negate": 0,
        "occupied_thresh": 0.65, "free_thresh": 0.196, "mode": "trinary"}


def write_map(tmp_path, pixels, meta=None, image_name="map.pgm", **changes):
    """A Nav2 map: the image (rows top-down) and its YAML with `changes` applied."""
    arr = np.asarray(pixels, dtype=np.uint8)
    Image.fromarray(arr).save(tmp_path / image_name)
    doc = dict(GOOD if meta is None else meta, image=image_name)
    doc.update(changes)
    doc = {k: v for k, v in doc.items() if v is not DELETE}
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


DELETE = object()


def test_trinary_thresholds_origin_and_row_order(tmp_path):
    # top row: occupied, unknown, free; bottom row: free, free, occupied
    path = write_map(tmp_path, [[0, 205, 254], [254, 254, 0]])
    m = load_nav2_map(path)
    assert (m.width, m.height, m.resolution, m.origin) == (3, 2, 0.5, (-10.0, 5.0, 0.0))
    assert m.occupied.tolist() == [[False, False, True], [True, False, False]]  # row 0 = bottom
    assert m.unknown.tolist() == [[False, False, False], [False, True, False]]
    assert m.is_occupied([[-9.75, 5.25], [-8.75, 5.25], [-8.75, 5.75]]).tolist() == [False, True, False]


def test_negate_inverts_the_shades(tmp_path):
    m = load_nav2_map(write_map(tmp_path, [[0, 254]], negate=1))
    assert m.occupied.tolist() == [[False, True]]


def test_scale_mode_keeps_values_above_65_percent_occupied(tmp_path):
    # p = 1 - grey/255; free_thresh 0.2, occupied_thresh 0.8: grey 102 -> p 0.6 -> 67 -> occupied
    m = load_nav2_map(write_map(tmp_path, [[102, 153, 255, 0]], mode="scale",
                                free_thresh=0.2, occupied_thresh=0.8))
    assert m.occupied.tolist() == [[True, False, False, True]]


def test_raw_mode_reads_values(tmp_path):
    m = load_nav2_map(write_map(tmp_path, [[0, 64, 65, 100, 200]], mode="raw"))
    assert m.occupied.tolist() == [[False, False, True, True, False]]
    assert m.unknown.tolist() == [[False, False, False, False, True]]


def test_colour_chart_image_is_averaged_to_grey(tmp_path):
    """A binarised ECDIS screenshot (paper Fig. 6) saved as RGB PNG: black land, white water,
    and a red symbol (grey 85, p = 0.67 > 0.65: occupied)."""
    rgb = np.zeros((2, 3, 3), dtype=np.uint8)
    rgb[0] = [[0, 0, 0], [255, 255, 255], [255, 0, 0]]
    rgb[1] = [[255, 255, 255]] * 3
    path = write_map(tmp_path, rgb, image_name="chart.png")
    m = load_nav2_map(path)
    assert m.occupied.tolist() == [[False, False, False], [True, False, True]]


@pytest.mark.parametrize("fmt", ["pgm", "png"])
def test_export_round_trip(tmp_path, fmt):
    raw = benchmark_map(5)
    unknown = np.zeros_like(raw.occupied)
    unknown[:10, :10] = True
    unknown &= ~raw.occupied
    src = OccupancyMap(raw.occupied, 1.0, (3.0, -4.0, 0.25), unknown=unknown)
    path = save_nav2_map(src, tmp_path / "out.yaml", image_format=fmt)
    assert (tmp_path / f"out.{fmt}").is_file()
    if fmt == "pgm":
        assert (tmp_path / "out.pgm").read_bytes()[:2] == b"P5"
    back = load_nav2_map(path)
    assert np.array_equal(back.occupied, src.occupied)
    assert np.array_equal(back.unknown, src.unknown)
    assert back.origin == pytest.approx(src.origin) and back.resolution == src.resolution


# --- bad input: each its own test ------------------------------------------------------------------

def test_missing_yaml(tmp_path):
    with pytest.raises(MapNotFoundError, match="does not exist"):
        load_nav2_map(tmp_path / "nope.yaml")


@pytest.mark.parametrize("key", ["image", "resolution", "origin", "negate", "occupied_thresh",
                                 "free_thresh"])
def test_missing_key_is_named(tmp_path, key):
    path = write_map(tmp_path, [[0]], **{key: DELETE})
    with pytest.raises(MapMetadataError, match=f"missing key '{key}'"):
        load_nav2_map(path)


@pytest.mark.parametrize("key,value", [("resolution", "fine"), ("origin", [1.0, 2.0]),
                                       ("origin", "0 0 0"), ("negate", 2), ("negate", "yes"),
                                       ("occupied_thresh", 1.5), ("free_thresh", [0.1]),
                                       ("mode", "binary"), ("image", 12)])
def test_wrong_typed_key_is_named(tmp_path, key, value):
    path = write_map(tmp_path, [[0]], **{key: value})
    with pytest.raises(MapMetadataError, match=f"key '{key}'"):
        load_nav2_map(path)


def test_negative_resolution(tmp_path):
    with pytest.raises(MapMetadataError, match="key 'resolution' must be > 0"):
        load_nav2_map(write_map(tmp_path, [[0]], resolution=-0.05))


def test_thresholds_out_of_order(tmp_path):
    with pytest.raises(MapMetadataError, match="free_thresh"):
        load_nav2_map(write_map(tmp_path, [[0]], free_thresh=0.7, occupied_thresh=0.6))


def test_not_yaml(tmp_path):
    path = tmp_path / "map.yaml"
    path.write_text("image: [unclosed\n")
    with pytest.raises(MapMetadataError, match="not valid YAML"):
        load_nav2_map(path)


def test_image_not_found(tmp_path):
    path = write_map(tmp_path, [[0]])
    (tmp_path / "map.pgm").unlink()
    with pytest.raises(MapNotFoundError, match="map.pgm.*not found"):
        load_nav2_map(path)


def test_not_an_image(tmp_path):
    path = write_map(tmp_path, [[0]])
    (tmp_path / "map.pgm").write_text("P5 is not enough: this is text\n")
    with pytest.raises(MapDataError, match="not a readable image"):
        load_nav2_map(path)


def test_truncated_image(tmp_path):
    path = write_map(tmp_path, np.zeros((200, 200), dtype=np.uint8), image_name="map.png")
    data = (tmp_path / "map.png").read_bytes()
    (tmp_path / "map.png").write_bytes(data[: len(data) // 2])
    with pytest.raises(MapDataError, match="map.png"):
        load_nav2_map(path)


@pytest.mark.parametrize("width,height,message", [(12000, 9000, "108,000,000 pixels"),
                                                  (20000, 20000, "too large")])
def test_huge_image_refused_from_its_header(tmp_path, width, height, message):
    path = write_map(tmp_path, [[0]])
    header = f"P5\n{width} {height}\n255\n".encode()
    (tmp_path / "map.pgm").write_bytes(header + b"\0" * 1000)  # the header lies: no pixel data
    with pytest.raises(MapTooLargeError, match=message):
        load_nav2_map(path)
