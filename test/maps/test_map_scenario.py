"""The Homer harbour scenario file: consistent, and a planning problem that rounds the spit."""
import numpy as np
import pytest
import yaml
from scipy.ndimage import label

from usv_core.maps.errors import MapMetadataError, MapNotFoundError
from usv_core.maps.inflation import inflate
from usv_core.maps.scenario import DEFAULT_SCENARIO_PATH, load_scenario
from usv_core.vessel import load_vessel_config


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("homer_harbour")


@pytest.fixture(scope="module")
def chart(scenario):
    return scenario.load_chart()


def test_scenario_values(scenario):
    assert scenario.window.width == 2000.0 and scenario.window.height == 1500.0
    assert scenario.options.resolution <= 2.0
    assert scenario.chart.name == "US5AK5SI.000" and scenario.chart.is_file()
    assert scenario.start[:2] == (250.0, 150.0) and scenario.goal == (1000.0, 1250.0)


def test_start_and_goal_are_free_for_the_inflated_hull_and_connected(scenario, chart):
    hull = load_vessel_config().hull
    inflated = inflate(chart.map, hull.radius, hull.safety_margin)
    ends = [scenario.start[:2], scenario.goal]
    assert not inflated.is_occupied(ends).any()
    assert (chart.map.clearance(ends) > scenario.goal_radius + hull.radius + hull.safety_margin).all()
    labels, _ = label(~inflated.blocked, structure=np.ones((3, 3)))
    (sx, gx), (sy, gy), _ = inflated.cell_index(ends)
    assert labels[sy, sx] == labels[gy, gx] != 0


def test_every_path_rounds_the_tip_of_the_spit(scenario, chart):
    """Start and goal are on either side of the spit: the straight line crosses land, and the
    free water connecting them passes east of the spit's tip (x > 1180 m)."""
    assert not chart.map.segment_free(scenario.start[:2], scenario.goal)
    hull = load_vessel_config().hull
    free = ~inflate(chart.map, hull.radius, hull.safety_margin).blocked
    tip_x_cell = int(1180 / chart.map.resolution)
    west_only = free.copy()
    west_only[:, tip_x_cell:] = False           # forbid the water east of the tip
    labels, _ = label(west_only, structure=np.ones((3, 3)))
    (sx, gx), (sy, gy), _ = chart.map.cell_index([scenario.start[:2], scenario.goal])
    assert labels[sy, sx] != labels[gy, gx]


def test_lat_lon_and_metres_must_agree(tmp_path):
    doc = yaml.safe_load(DEFAULT_SCENARIO_PATH.read_text())
    doc["chart"] = str((DEFAULT_SCENARIO_PATH.parent / doc["chart"]).resolve())
    doc["goal"]["lat"] += 0.0001  # 11 m north
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(MapMetadataError, match="key 'goal'.*m from its x/y"):
        load_scenario(path)


@pytest.mark.parametrize("key", ["chart", "window", "resolution", "safety_depth", "start", "goal"])
def test_missing_scenario_key_is_named(tmp_path, key):
    doc = yaml.safe_load(DEFAULT_SCENARIO_PATH.read_text())
    del doc[key]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(MapMetadataError, match=f"missing key '{key}'"):
        load_scenario(path)


def test_missing_scenario_file(tmp_path):
    with pytest.raises(MapNotFoundError):
        load_scenario(tmp_path / "none.yaml")
