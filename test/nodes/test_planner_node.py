"""planner node: /plan_path on the current /map - every error code, feasible results (checked
independently), /usv/reference_path and /planner/tree, BUSY while planning, CANCELED on
shutdown, the catch-all, the round trip with the real map_loader in one executor, and
`ros2 run usv_planner_pkg planner` on the harbour chart."""
from __future__ import annotations

import math
import signal
import subprocess
import sys
import time
from pathlib import Path as FsPath

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from visualization_msgs.msg import MarkerArray

from conftest import spin_until
from usv_common.geometry import time_to_seconds, yaw_to_quaternion
from usv_common.map_msgs import map_to_grid
from usv_common.qos import LATCHED
from usv_core.errors import ConfigError
from usv_core.planning import PlannerStatus
from usv_core.vessel import load_vessel_config
from usv_interfaces.srv import PlanPath
from usv_planner_pkg import planner_node
from usv_planner_pkg.map_loader_node import MapLoaderNode
from usv_planner_pkg.planner_node import PlannerNode

sys.path.insert(0, str(FsPath(__file__).resolve().parents[1] / "planning"))
from planning_checks import min_clearance, synthetic_map  # noqa: E402

R = PlanPath.Response
LIMITS = load_vessel_config().planning
HULL = load_vessel_config().hull
CLEARANCE = HULL.radius + HULL.safety_margin


def pose(x, y, yaw=0.0, frame="map"):
    p = PoseStamped()
    p.header.frame_id = frame
    p.pose.position.x, p.pose.position.y = float(x), float(y)
    p.pose.orientation = yaw_to_quaternion(yaw)
    return p


def plan_request(start=(10.0, 10.0), goal=(150.0, 110.0), **kw) -> PlanPath.Request:
    req = PlanPath.Request()
    req.start = kw.pop("start_pose", None) or pose(*start, kw.pop("yaw", 0.0))
    req.goal = kw.pop("goal_pose", None) or pose(*goal)
    req.goal_radius = kw.pop("goal_radius", 10.0)
    req.max_iterations = kw.pop("max_iterations", 800)
    for key, value in kw.items():
        setattr(req, key, value)
    return req


class Harness:
    """The planner (optionally with the real map_loader) and a peer that publishes /map, calls
    /plan_path and listens to /usv/reference_path and /planner/tree - one executor."""

    def __init__(self, ctx, params=None, loader_params=None):
        overrides = [Parameter(k, value=v) for k, v in (params or {}).items()]
        self.planner = PlannerNode(context=ctx, parameter_overrides=overrides)
        self.nodes = [self.planner]
        if loader_params is not None:
            self.loader = MapLoaderNode(context=ctx, parameter_overrides=[
                Parameter(k, value=v) for k, v in loader_params.items()])
            self.nodes.append(self.loader)
        self.peer = Node("planner_test_peer", context=ctx)
        self.nodes.append(self.peer)
        self.map_pub = self.peer.create_publisher(type(map_to_grid(synthetic_map())), "/map", LATCHED)
        self.paths: list[Path] = []
        self.trees: list[MarkerArray] = []
        self.peer.create_subscription(Path, "/usv/reference_path", self.paths.append, LATCHED)
        self.peer.create_subscription(MarkerArray, "/planner/tree", self.trees.append, LATCHED)
        self.client = self.peer.create_client(PlanPath, "/plan_path")
        self.executor = MultiThreadedExecutor(num_threads=4, context=ctx)
        for n in self.nodes:
            self.executor.add_node(n)

    def publish_map(self, occ_map):
        old = self.planner._planning
        self.map_pub.publish(map_to_grid(occ_map))
        assert spin_until(self.executor, lambda: self.planner._planning is not old, 10.0)
        np.testing.assert_array_equal(self.planner._planning.map.occupied, occ_map.occupied)

    def call_async(self, request):
        assert self.client.wait_for_service(timeout_sec=10.0)
        return self.client.call_async(request)

    def call(self, request, timeout=60.0) -> PlanPath.Response:
        future = self.call_async(request)
        assert spin_until(self.executor, future.done, timeout)
        return future.result()

    def close(self):
        self.executor.shutdown()
        for n in self.nodes:
            n.destroy_node()


@pytest.fixture
def harness(ros_context):
    h = Harness(ros_context)
    yield h
    h.close()


@pytest.fixture
def blocks(harness):
    harness.publish_map(synthetic_map("blocks"))
    return harness


def check_response(resp: PlanPath.Response, occ_map, goal=(150.0, 110.0), radius=10.0, kinodynamic=True):
    assert resp.error_code == R.SUCCESS, resp.error_msg
    poses = resp.path.poses
    n = len(poses)
    assert n > 2 and len(resp.speeds) == n and len(resp.yaw_rates) == n
    t = np.array([time_to_seconds(p.header.stamp) for p in poses])
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    xy = np.array([(p.pose.position.x, p.pose.position.y) for p in poses])
    v, w = np.array(resp.speeds), np.array(resp.yaw_rates)
    assert min_clearance(xy, occ_map).min() >= CLEARANCE
    assert math.dist(xy[-1], goal) <= radius + 1e-9
    assert resp.path_length >= float(np.hypot(*np.diff(xy, axis=0).T).sum()) - 1e-6
    assert math.isfinite(resp.path_cost) and resp.planning_time > 0 and resp.iterations > 0
    if kinodynamic:
        assert v.min() >= 0.0 and v.max() <= LIMITS.v_max + 1e-9
        assert np.abs(w).max() <= LIMITS.w_max + 1e-9
        assert v[-1] == pytest.approx(0.0, abs=1e-9)
        assert np.abs(np.diff(v) / np.diff(t)).max() <= max(LIMITS.a_max, -LIMITS.a_min) + 1e-6
        # consecutive poses are consistent with the speeds (chord <= the distance at max speed)
        step = np.hypot(*np.diff(xy, axis=0).T)
        assert np.all(step <= np.maximum(v[:-1], v[1:]) * np.diff(t) + 0.5 * LIMITS.a_max * np.diff(t) ** 2 + 1e-6)
        assert resp.tpbvp_calls > 0
    return xy


# --- error codes ---------------------------------------------------------------------------------------
def test_every_planner_status_has_its_error_code():
    assert set(planner_node._ERROR_CODES) == set(PlannerStatus)   # none falls to UNKNOWN


def test_no_map_yet(harness):
    resp = harness.call(plan_request())
    assert resp.error_code == R.NO_MAP and "no /map" in resp.error_msg


@pytest.mark.parametrize("kw, code, text", [
    (dict(start=(-5.0, 10.0)), R.START_OUTSIDE_MAP, "outside the map"),
    (dict(start=(47.0, 40.0)), R.START_OCCUPIED, "in an obstacle"),
    (dict(goal=(150.0, 500.0)), R.GOAL_OUTSIDE_MAP, "outside the map"),
    (dict(goal=(90.0, 90.0)), R.GOAL_OCCUPIED, "in an obstacle"),
    (dict(start=(math.nan, 10.0)), R.INVALID_REQUEST, "finite"),
    (dict(goal=(150.0, math.inf)), R.INVALID_REQUEST, "finite"),
    (dict(goal_radius=-3.0), R.INVALID_REQUEST, "goal radius"),
    (dict(start_speed=-0.5), R.INVALID_REQUEST, "start speed"),
    (dict(start_speed=math.nan), R.INVALID_REQUEST, "start speed"),
    (dict(start_speed=3.0), R.INVALID_REQUEST, "v_max"),
    (dict(time_limit=-1.0), R.INVALID_REQUEST, "time_limit"),
    (dict(time_limit=math.inf), R.INVALID_REQUEST, "time_limit"),
    (dict(start_pose=pose(10.0, 10.0, frame="odom")), R.INVALID_REQUEST, "frame"),
    (dict(planner="a_star"), R.UNKNOWN_PLANNER, "unknown planner"),
])
def test_bad_requests_get_their_code(blocks, kw, code, text):
    resp = blocks.call(plan_request(**kw))
    assert resp.error_code == code and text in resp.error_msg, resp.error_msg
    # and the node keeps serving
    assert blocks.call(plan_request(max_iterations=300, planner="rrt_star")).error_code == R.SUCCESS


def test_zero_quaternion_is_invalid(blocks):
    req = plan_request()
    req.start.pose.orientation.w = 0.0
    resp = blocks.call(req)
    assert resp.error_code == R.INVALID_REQUEST and "quaternion" in resp.error_msg


def test_unreachable_goal_and_timeout(harness):
    harness.publish_map(synthetic_map("walled"))
    resp = harness.call(plan_request(max_iterations=300))
    assert resp.error_code == R.NO_VALID_PATH and "closest approach" in resp.error_msg
    assert resp.iterations == 300
    t0 = time.monotonic()
    resp = harness.call(plan_request(max_iterations=4_000_000_000, time_limit=0.5))
    assert resp.error_code == R.TIMEOUT and time.monotonic() - t0 < 10.0


def test_catch_all_answers_unknown_and_keeps_serving(blocks, monkeypatch):
    def broken(*_a, **_k):
        raise RuntimeError("boom")
    monkeypatch.setattr(planner_node, "solve_request", broken)
    resp = blocks.call(plan_request())
    assert resp.error_code == R.UNKNOWN and "boom" in resp.error_msg
    monkeypatch.undo()
    assert blocks.call(plan_request(max_iterations=300)).error_code == R.SUCCESS


# --- success -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["kino_rrt_star_smart", "kino_rrt_star", "rrt_star_smart", "rrt_star"])
def test_feasible_trajectory_published(blocks, name):
    resp = blocks.call(plan_request(planner=name, start_speed=0.5, yaw=0.5))
    kino = name.startswith("kino")
    xy = check_response(resp, synthetic_map("blocks"), kinodynamic=kino)
    assert resp.seed == 1    # the node's default seed, recorded
    assert ("geometric" in resp.error_msg) is (not kino)
    assert spin_until(blocks.executor, lambda: blocks.paths and blocks.trees, 10.0)
    published = blocks.paths[-1]
    assert len(published.poses) == len(resp.path.poses)
    np.testing.assert_allclose([(p.pose.position.x, p.pose.position.y) for p in published.poses], xy)
    assert [time_to_seconds(p.header.stamp) for p in published.poses] == \
        [time_to_seconds(p.header.stamp) for p in resp.path.poses]
    namespaces = {m.ns for m in blocks.trees[-1].markers}
    assert {"tree", "trajectory"} <= namespaces


def test_same_seed_same_trajectory(blocks):
    a = blocks.call(plan_request(seed=42))
    b = blocks.call(plan_request(seed=42))
    c = blocks.call(plan_request(seed=43))
    assert a.error_code == b.error_code == c.error_code == R.SUCCESS
    assert a.seed == 42 and c.seed == 43
    xy = lambda r: [(p.pose.position.x, p.pose.position.y) for p in r.path.poses]  # noqa: E731
    assert xy(a) == xy(b) and a.path_cost == b.path_cost
    assert xy(a) != xy(c)


def test_absurd_iterations_are_capped_and_bounded_by_the_time_limit(blocks):
    resp = blocks.call(plan_request(max_iterations=4_000_000_000, time_limit=1.0, planner="rrt_star"))
    assert resp.error_code == R.SUCCESS
    assert "capped to 200000" in resp.error_msg
    assert resp.planning_time < 3.0


# --- concurrency ------------------------------------------------------------------------------------------
def test_second_request_while_planning_is_busy(harness):
    harness.publish_map(synthetic_map("walled"))
    slow = harness.call_async(plan_request(max_iterations=4_000_000_000, time_limit=3.0))
    assert spin_until(harness.executor, harness.planner._busy.locked, 10.0)
    t0 = time.monotonic()
    busy = harness.call(plan_request())
    assert busy.error_code == R.BUSY and time.monotonic() - t0 < 2.5
    assert spin_until(harness.executor, slow.done, 30.0)
    assert slow.result().error_code == R.TIMEOUT
    harness.publish_map(synthetic_map("blocks"))
    assert harness.call(plan_request(max_iterations=300)).error_code == R.SUCCESS


def test_shutdown_cancels_a_running_plan(harness):
    harness.publish_map(synthetic_map("walled"))
    slow = harness.call_async(plan_request(max_iterations=4_000_000_000, time_limit=30.0))
    assert spin_until(harness.executor, harness.planner._busy.locked, 10.0)
    harness.planner.on_shutdown()
    assert spin_until(harness.executor, slow.done, 10.0)
    assert slow.result().error_code == R.CANCELED


# --- with the real map_loader -------------------------------------------------------------------------------
def test_round_trip_with_map_loader_in_one_executor(ros_context):
    from usv_core.maps.url import load_map_url
    h = Harness(ros_context, loader_params={"map_url": "benchmark:0", "publish_inflated": False})
    try:
        assert spin_until(h.executor, lambda: h.planner._planning is not None, 20.0)
        resp = h.call(plan_request(start=(20.0, 20.0), goal=(480.0, 480.0), yaw=math.pi / 4,
                                   max_iterations=3000, seed=5))
        occ = load_map_url("benchmark:0").map
        check_response(resp, occ, goal=(480.0, 480.0))
        assert resp.seed == 5
    finally:
        h.close()


def test_with_sim_time_the_stamps_follow_clock_without_a_clock_callback(ros_context):
    """use_sim_time: the planner and the map loader have no /clock subscription of their own (no
    Python per /clock message), yet /usv/reference_path and /map carry the latest sim time."""
    from builtin_interfaces.msg import Time as TimeMsg
    from nav_msgs.msg import OccupancyGrid
    from rosgraph_msgs.msg import Clock
    h = Harness(ros_context, params={"use_sim_time": True},
                loader_params={"map_url": "benchmark:1", "use_sim_time": True})
    try:
        for node in (h.planner, h.loader):
            assert not [sub for sub in node.subscriptions if sub.topic_name == "/clock"], node.get_name()
        clock = h.peer.create_publisher(Clock, "/clock", 10)
        maps = []
        h.peer.create_subscription(OccupancyGrid, "/map", maps.append, LATCHED)
        assert spin_until(h.executor, lambda: h.planner._planning is not None and maps, 20.0)
        assert maps[0].header.stamp == TimeMsg()  # loaded before any /clock: time 0
        for sec in (40, 41, 42):
            clock.publish(Clock(clock=TimeMsg(sec=sec, nanosec=500_000_000)))
        spin_until(h.executor, lambda: False, 0.5)
        m = h.planner._planning.map
        resp = h.call(plan_request(start=(m.origin[0] + 20.0, m.origin[1] + 20.0),
                                   goal=(m.origin[0] + 60.0, m.origin[1] + 20.0), time_limit=5.0))
        assert resp.error_code == R.SUCCESS, resp.error_msg
        assert resp.path.header.stamp == TimeMsg(sec=42, nanosec=500_000_000)
        assert h.loader._sim_clock.now().nanoseconds == 42_500_000_000
    finally:
        h.close()


def test_bad_parameters_refuse_to_start(ros_context):
    with pytest.raises(InvalidParameterValueException):
        PlannerNode(context=ros_context, parameter_overrides=[Parameter("default_planner", value="a_star")])
    with pytest.raises(ParameterException):
        PlannerNode(context=ros_context, parameter_overrides=[Parameter("max_step", value=-1.0)])
    with pytest.raises(ConfigError, match="cruise_speed"):
        PlannerNode(context=ros_context, parameter_overrides=[Parameter("cruise_speed", value=5.0)])


def test_ros2_run_planner_answers_on_the_harbour_chart(ros_context, ros_env):
    """`ros2 run usv_planner_pkg planner` answers /plan_path on the harbour chart (served by
    `ros2 run usv_planner_pkg map_loader`, its default) with a feasible trajectory."""
    from usv_core.maps.url import load_map_url
    loaded = load_map_url("scenario:homer_harbour")
    procs = [subprocess.Popen(["ros2", "run", "usv_planner_pkg", exe], env=ros_env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for exe in ("map_loader", "planner")]
    peer = Node("planner_harbour_client", context=ros_context)
    executor = MultiThreadedExecutor(num_threads=2, context=ros_context)
    executor.add_node(peer)
    try:
        client = peer.create_client(PlanPath, "/plan_path")
        assert spin_until(executor, client.service_is_ready, 30.0)
        req = plan_request(start=loaded.start[:2], goal=loaded.goal, yaw=loaded.start[2],
                           goal_radius=loaded.goal_radius, max_iterations=4000, time_limit=30.0)
        resp = None
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:     # the planner may not have the /map yet
            future = client.call_async(req)
            assert spin_until(executor, future.done, 60.0)
            resp = future.result()
            if resp.error_code != R.NO_MAP:
                break
            spin_until(executor, lambda: False, 0.5)
        check_response(resp, loaded.map, goal=loaded.goal, radius=loaded.goal_radius)
    finally:
        executor.shutdown()
        peer.destroy_node()
        for p in procs:
            p.send_signal(signal.SIGINT)
        codes = [p.wait(timeout=20) for p in procs]
        logs = [p.stdout.read() for p in procs]
    assert codes == [0, 0], logs
