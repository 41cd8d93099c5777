"""load_map_url: every scheme, options, and the errors of bad URLs."""
import numpy as np
import pytest

from conftest import SHARED_DATA
from usv_core.maps.benchmark import benchmark_map
from usv_core.maps.benchmark_families import FAMILIES, family_scenario
from usv_core.maps.errors import (MapMetadataError, MapNotFoundError, MapTooLargeError, MapUrlError,
                                  MapWindowError)
from usv_core.maps.nav2_yaml import save_nav2_map
from usv_core.maps.scenario import DEFAULT_SCENARIO_PATH
from usv_core.maps.url import DEFAULT_MAP_URL, load_map_url

CELL = SHARED_DATA / "enc" / "US5AK5SI" / "US5AK5SI.000"


def test_default_url_is_the_homer_harbour_scenario():
    assert DEFAULT_MAP_URL == "scenario:homer_harbour"
    loaded = load_map_url(DEFAULT_MAP_URL)
    assert loaded.kind == "scenario" and (loaded.map.width, loaded.map.height) == (1000, 750)
    assert loaded.start == (250.0, 150.0, 0.0) and loaded.goal == (1000.0, 1250.0)
    assert loaded.projection is not None and loaded.goal_radius == 10.0
    assert np.array_equal(load_map_url("scenario:").map.occupied, loaded.map.occupied)
    by_path = load_map_url(str(DEFAULT_SCENARIO_PATH))
    assert by_path.kind == "scenario" and np.array_equal(by_path.map.occupied, loaded.map.occupied)


def test_benchmark_url():
    loaded = load_map_url("benchmark:4")
    assert loaded.kind == "benchmark" and np.array_equal(loaded.map.occupied, benchmark_map(4).occupied)
    assert loaded.start == (20.0, 20.0) and loaded.goal == (480.0, 480.0)


@pytest.mark.parametrize("family", FAMILIES)
def test_benchmark_family_url(family):
    loaded = load_map_url(f"benchmark:{family}:2")
    assert loaded.kind == "benchmark" and family in loaded.description
    assert np.array_equal(loaded.map.occupied, family_scenario(family, 2).map.occupied)
    assert loaded.start == (20.0, 20.0) and loaded.goal == (480.0, 480.0)


def test_enc_path_and_enc_scheme_with_options(tmp_path):
    plain = load_map_url(f"{CELL}?resolution=25")
    assert plain.kind == "enc" and plain.map.resolution == 25.0 and plain.projection.lat0 == 59.55
    bbox = load_map_url(f"enc:{CELL}?bbox=59.59,-151.43,59.61,-151.39&resolution=4&safety_depth=2")
    assert bbox.map.resolution == 4.0 and bbox.projection.lat0 == 59.59
    metric = load_map_url(f"enc:{CELL}?origin=59.5935,-151.4285&size=2000,1500&resolution=4")
    assert (metric.map.width, metric.map.height) == (500, 375)
    relative = load_map_url(f"file://{CELL.name}?resolution=25", base_dir=CELL.parent)
    assert np.array_equal(relative.map.occupied, plain.map.occupied)


def test_scenario_url_options_override_the_file():
    loaded = load_map_url("scenario:homer_harbour?resolution=4")
    assert (loaded.map.width, loaded.map.height, loaded.map.resolution) == (500, 375, 4.0)


def test_nav2_yaml_url(tmp_path):
    path = save_nav2_map(benchmark_map(1), tmp_path / "bench1.yaml")
    loaded = load_map_url(str(path))
    assert loaded.kind == "nav2" and np.array_equal(loaded.map.occupied, benchmark_map(1).occupied)
    assert load_map_url("bench1.yaml", base_dir=tmp_path).kind == "nav2"


@pytest.mark.parametrize("url,error,match", [
    ("", MapUrlError, "empty map URL"),
    ("http://example.com/map.yaml", MapUrlError, "unknown map URL scheme 'http:'"),
    ("benchmark:", MapUrlError, "seed"),
    ("benchmark:-3", MapUrlError, "seed"),
    ("benchmark:abc", MapUrlError, "seed"),
    ("benchmark:maze:", MapUrlError, "needs a seed >= 0, 'benchmark:maze:<seed>'"),
    ("benchmark:maze:-1", MapUrlError, "needs a seed"),
    ("benchmark:corridor:x", MapUrlError, "needs a seed"),
    ("benchmark:forest:3", MapUrlError, "unknown benchmark map family 'forest'.*clutter, corridor, maze"),
    ("benchmark:Maze:3", MapUrlError, "unknown benchmark map family 'Maze'"),
    ("benchmark:maze:3:4", MapUrlError, "unknown benchmark map family 'maze:3'"),
    ("benchmark::3", MapUrlError, "unknown benchmark map family ''"),
    ("/tmp/map.tif", MapUrlError, "cannot tell what map"),
    ("scenario:homer_harbour?zoom=3", MapUrlError, "unknown map URL option 'zoom'"),
    ("scenario:homer_harbour?resolution=fine", MapMetadataError, "resolution"),
    ("scenario:homer_harbour?resolution=-1", MapMetadataError, "resolution must be > 0"),
    ("scenario:homer_harbour?resolution=0.1", MapTooLargeError, "cells"),
    ("scenario:homer_harbour?origin=59.6,-151.4", MapUrlError, "both origin"),
    ("scenario:homer_harbour?bbox=61,-150,61.1,-149.9", MapWindowError, "outside the coverage"),
    ("scenario:no_such_scenario", MapNotFoundError, "does not exist"),
    ("/no/such/cell.000", MapNotFoundError, "does not exist"),
    ("/no/such/map.yaml", MapNotFoundError, "does not exist"),
])
def test_bad_urls(url, error, match):
    with pytest.raises(error, match=match):
        load_map_url(url)


def test_nav2_yaml_takes_no_options(tmp_path):
    path = save_nav2_map(benchmark_map(1), tmp_path / "b.yaml")
    with pytest.raises(MapUrlError, match="no options"):
        load_map_url(f"{path}?resolution=2")


def test_shipped_chart_image_is_the_rasterised_harbour():
    """The binarised chart image (paper Fig. 6 route: image + YAML) equals the ENC raster."""
    from usv_core.maps.scenario import SCENARIO_DIR
    image_yaml = SCENARIO_DIR.parent / "data" / "maps" / "homer_harbour_chart.yaml"
    from_image = load_map_url(str(image_yaml))
    from_enc = load_map_url(DEFAULT_MAP_URL)
    assert from_image.kind == "nav2"
    assert np.array_equal(from_image.map.occupied, from_enc.map.occupied)


def test_export_cli_writes_raw_and_inflated(tmp_path, capsys):
    from usv_core.maps.export import main
    assert main(["benchmark:2", str(tmp_path / "raw.yaml")]) == 0
    assert main(["benchmark:2", str(tmp_path / "inf.yaml"), "--format", "png",
                 "--inflate", "1.0", "2.0"]) == 0
    raw = load_map_url(str(tmp_path / "raw.yaml")).map
    inflated = load_map_url(str(tmp_path / "inf.yaml")).map
    assert np.array_equal(raw.occupied, benchmark_map(2).occupied)
    assert inflated.occupied.sum() > raw.occupied.sum() and np.all(inflated.occupied[raw.occupied])
    assert main(["benchmark:x", str(tmp_path / "bad.yaml")]) == 1
    assert "seed" in capsys.readouterr().err
