"""map_loader node: default harbour chart on /map (latched), /get_map, /load_map switching, and
every bad input answered with its code while the previous map keeps being served."""
from __future__ import annotations

import signal
import subprocess

import numpy as np
import pytest
import yaml
from nav_msgs.msg import OccupancyGrid
from nav_msgs.srv import GetMap
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from conftest import SHARED_DATA, spin_until
from usv_common.qos import LATCHED
from usv_core.maps.benchmark import benchmark_map
from usv_core.maps.errors import MapNotFoundError
from usv_core.maps.nav2_yaml import save_nav2_map
from usv_interfaces.srv import LoadMap
from usv_planner_pkg import map_loader_node
from usv_planner_pkg.map_loader_node import MapLoaderNode

CELL = SHARED_DATA / "enc" / "US5AK5SI" / "US5AK5SI.000"
R = LoadMap.Response


class Harness:
    """The loader plus a peer node that watches /map, /map_inflated and calls the services."""

    def __init__(self, ctx, **params):
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        self.loader = MapLoaderNode(context=ctx, parameter_overrides=overrides)
        self.peer = Node("map_loader_test_peer", context=ctx)
        self.maps: list[OccupancyGrid] = []
        self.inflated: list[OccupancyGrid] = []
        self.peer.create_subscription(OccupancyGrid, "/map", self.maps.append, LATCHED)
        self.peer.create_subscription(OccupancyGrid, "/map_inflated", self.inflated.append, LATCHED)
        self.load_client = self.peer.create_client(LoadMap, "/load_map")
        self.get_client = self.peer.create_client(GetMap, "/get_map")
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.loader)
        self.executor.add_node(self.peer)

    def call(self, client, request, timeout=30.0):
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(request)
        assert spin_until(self.executor, future.done, timeout)
        return future.result()

    def load(self, url: str) -> LoadMap.Response:
        return self.call(self.load_client, LoadMap.Request(map_url=url))

    def get_map(self) -> OccupancyGrid:
        return self.call(self.get_client, GetMap.Request()).map

    def close(self):
        self.executor.shutdown()
        self.loader.destroy_node()
        self.peer.destroy_node()


@pytest.fixture
def harness(ros_context, request):
    h = Harness(ros_context, **getattr(request, "param", {}))
    yield h
    h.close()


def grid_array(msg: OccupancyGrid) -> np.ndarray:
    return np.asarray(msg.data, dtype=np.int8).reshape(msg.info.height, msg.info.width)


def test_default_publishes_the_raw_harbour_chart_latched(harness):
    h = harness
    assert h.loader.current.url == "scenario:homer_harbour"
    assert spin_until(h.executor, lambda: h.maps and h.inflated, 10.0)
    raw, inflated = h.maps[-1], h.inflated[-1]
    assert (raw.info.width, raw.info.height, raw.info.resolution) == (1000, 750, pytest.approx(2.0))
    assert raw.header.frame_id == "map"
    values = grid_array(raw)
    assert set(np.unique(values)) == {0, 100}
    assert np.array_equal(values == 100, h.loader.current.map.occupied)   # raw, not inflated
    grown = grid_array(inflated) == 100
    assert grown.sum() > (values == 100).sum() and np.all(grown[values == 100])
    got = h.get_map()
    assert np.array_equal(grid_array(got), values)


def test_load_map_switches_between_nav2_yaml_enc_cell_and_benchmark(harness, tmp_path):
    h = harness
    assert spin_until(h.executor, lambda: len(h.maps) >= 1, 10.0)
    yaml_path = save_nav2_map(benchmark_map(3), tmp_path / "bench3.yaml")
    for url, shape in ((str(yaml_path), (500, 500)), (f"{CELL}?resolution=20", (425, 419)),
                       ("benchmark:5", (500, 500))):
        before = len(h.maps)
        resp = h.load(url)
        assert resp.error_code == R.RESULT_SUCCESS, resp.error_msg
        assert (resp.map.info.width, resp.map.info.height) == shape
        assert spin_until(h.executor, lambda: len(h.maps) > before, 10.0)
        assert (h.maps[-1].info.width, h.maps[-1].info.height) == shape
        assert np.array_equal(grid_array(h.get_map()), grid_array(resp.map))
    assert np.array_equal(grid_array(h.maps[-1]) == 100, benchmark_map(5).occupied)


def _bad_inputs(tmp_path):
    """(name -> (url, expected code, words of the message)), files made in tmp_path."""
    truncated = tmp_path / "TRUNC.000"
    truncated.write_bytes(CELL.read_bytes()[:30_000])
    corrupt = bytearray(CELL.read_bytes())
    corrupt[50_000:60_000] = bytes(10_000)
    (tmp_path / "CORRUPT.000").write_bytes(bytes(corrupt))
    good = yaml.safe_load(save_nav2_map(benchmark_map(1), tmp_path / "good.yaml").read_text())

    def nav2(name, **changes):
        doc = {k: v for k, v in {**good, **changes}.items() if v is not None}
        (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump(doc))
        return str(tmp_path / f"{name}.yaml")

    (tmp_path / "text.pgm").write_text("not an image at all\n")
    return {
        "missing_file": (str(tmp_path / "missing.000"), R.MAP_DOES_NOT_EXIST, "does not exist"),
        "missing_yaml": (str(tmp_path / "missing.yaml"), R.MAP_DOES_NOT_EXIST, "does not exist"),
        "truncated_cell": (str(truncated), R.INVALID_MAP_DATA, "TRUNC.000"),
        "corrupt_cell": (str(tmp_path / "CORRUPT.000"), R.INVALID_MAP_DATA, "CORRUPT.000"),
        "yaml_missing_key": (nav2("nokey", resolution=None), R.INVALID_MAP_METADATA,
                             "missing key 'resolution'"),
        "yaml_wrong_type": (nav2("wrongtype", origin="0 0 0"), R.INVALID_MAP_METADATA, "key 'origin'"),
        "image_not_found": (nav2("noimage", image="gone.pgm"), R.MAP_DOES_NOT_EXIST, "gone.pgm"),
        "not_an_image": (nav2("notimage", image="text.pgm"), R.INVALID_MAP_DATA, "not a readable image"),
        "window_outside_cell": (f"{CELL}?bbox=61,-150,61.1,-149.9", R.INVALID_WINDOW,
                                "outside the coverage"),
        "too_many_cells": ("scenario:homer_harbour?resolution=0.1", R.MAP_TOO_LARGE, "300,000,000"),
        "negative_resolution": (f"{CELL}?resolution=-2", R.INVALID_MAP_METADATA,
                                "resolution must be > 0"),
        "unknown_scheme": ("ftp://charts/cell.000", R.INVALID_URL, "unknown map URL scheme"),
    }


BAD_INPUTS = ["missing_file", "missing_yaml", "truncated_cell", "corrupt_cell", "yaml_missing_key",
              "yaml_wrong_type", "image_not_found", "not_an_image", "window_outside_cell",
              "too_many_cells", "negative_resolution", "unknown_scheme"]


@pytest.mark.parametrize("harness", [dict(map_url="benchmark:2", publish_inflated=False)],
                         indirect=True)
@pytest.mark.parametrize("case", BAD_INPUTS)
def test_bad_input_keeps_the_previous_map(harness, tmp_path, case):
    h = harness
    url, code, words = _bad_inputs(tmp_path)[case]
    assert spin_until(h.executor, lambda: len(h.maps) >= 1, 10.0)
    before = grid_array(h.get_map())
    resp = h.load(url)
    assert resp.error_code == code, resp.error_msg
    assert words in resp.error_msg
    assert resp.map.info.width == 0                          # no payload on failure
    assert h.loader.current.url == "benchmark:2"
    assert np.array_equal(grid_array(h.get_map()), before)   # still serving the previous map
    spin_until(h.executor, lambda: len(h.maps) > 1, 0.3)
    assert len(h.maps) == 1                                  # nothing new on /map
    assert h.load("benchmark:7").error_code == R.RESULT_SUCCESS   # and it still takes requests


@pytest.mark.parametrize("harness", [dict(map_url="benchmark:2", publish_inflated=False)],
                         indirect=True)
def test_unexpected_error_is_caught_and_reported(harness, monkeypatch):
    h = harness

    def boom(*_args, **_kwargs):
        raise RuntimeError("disk on fire")
    monkeypatch.setattr(map_loader_node, "load_map_url", boom)
    resp = h.load("benchmark:3")
    assert resp.error_code == R.UNDEFINED_FAILURE and "disk on fire" in resp.error_msg
    assert h.loader.current.url == "benchmark:2"


@pytest.mark.parametrize("harness", [dict(map_url="")], indirect=True)
def test_empty_url_starts_without_a_map(harness):
    h = harness
    assert h.loader.current is None and h.get_map().info.width == 0
    assert h.load("benchmark:1").error_code == R.RESULT_SUCCESS
    assert h.get_map().info.width == 500


@pytest.mark.parametrize("harness", [dict(map_url=f"{CELL}", enc_resolution=25.0,
                                          enc_window=[59.59, -151.43, 59.61, -151.39],
                                          publish_inflated=False)], indirect=True)
def test_enc_parameters_apply_to_plain_cells(harness):
    m = harness.loader.current.map
    assert m.resolution == 25.0 and harness.loader.current.projection.lat0 == 59.59
    assert harness.load(f"{CELL}?resolution=50").map.info.resolution == pytest.approx(50.0)


def test_bad_start_parameters_are_refused(ros_context):
    with pytest.raises(InvalidParameterValueException):
        MapLoaderNode(context=ros_context, parameter_overrides=[Parameter("enc_resolution", value=-1.0)])
    with pytest.raises(MapNotFoundError):
        MapLoaderNode(context=ros_context,
                      parameter_overrides=[Parameter("map_url", value="/no/such/cell.000")])


def test_ros2_run_publishes_the_harbour_by_default_and_exits_cleanly(ros_context, ros_env):
    proc = subprocess.Popen(["ros2", "run", "usv_planner_pkg", "map_loader"], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node = Node("map_loader_run_peer", context=ros_context)
    maps: list[OccupancyGrid] = []
    node.create_subscription(OccupancyGrid, "/map", maps.append, LATCHED)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    try:
        assert spin_until(executor, lambda: bool(maps), 60.0), "no /map from ros2 run"
        assert (maps[0].info.width, maps[0].info.height) == (1000, 750)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
        assert proc.returncode == 0, out
        assert "scenario homer_harbour" in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        executor.shutdown()
        node.destroy_node()


def test_ros2_run_with_a_bad_url_exits_1_naming_the_cause(ros_env):
    out = subprocess.run(["ros2", "run", "usv_planner_pkg", "map_loader", "--ros-args", "-p",
                          "map_url:=/no/such/chart.000"], env=ros_env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 1
    assert "/no/such/chart.000 does not exist" in out.stderr

