"""Bad-input matrix of the planner: every numeric field of a /plan_path request with NaN, inf and
a huge value, frames, planner names, degenerate problems, and bad /map messages.

Each request gets its exact PlanPath error code with a message naming the field; a refused
/map is logged and the previous map is kept. After every case the node answers the next good
request with SUCCESS and a trajectory that starts at the start, ends in the goal region and keeps
the hull clearance (checked with planning_checks.min_clearance, independent of the planner).
"""
from __future__ import annotations

import math
import sys
from functools import partial
from pathlib import Path as FsPath

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from rclpy.executors import MultiThreadedExecutor
from rclpy.parameter import Parameter

from reliability_harness import BAD_NUMBERS, MAP_CASES, Peer, good_grid, ids, module_context, set_field  # noqa: F401
from usv_common.geometry import yaw_to_quaternion
from usv_common.map_msgs import grid_to_map
from usv_common.qos import LATCHED
from usv_core.vessel import load_vessel_config
from usv_interfaces.srv import PlanPath
from usv_planner_pkg.planner_node import PlannerNode

sys.path.insert(0, str(FsPath(__file__).resolve().parents[1] / "planning"))
from planning_checks import min_clearance  # noqa: E402

R = PlanPath.Response
HULL = load_vessel_config().hull
CLEARANCE = HULL.radius + HULL.safety_margin
START, GOAL, RADIUS = (10.0, 30.0), (55.0, 30.0), 5.0   # on good_grid(): free water west of the wall
ITERATIONS_CAP, TIME_CAP = 3000, 3.0


class PlannerHarness(Peer):
    def __init__(self, ctx):
        self.planner = PlannerNode(context=ctx, parameter_overrides=[
            Parameter("default_planner", value="rrt_star"), Parameter("default_max_iterations", value=400),
            Parameter("max_iterations_cap", value=ITERATIONS_CAP), Parameter("max_time_limit", value=TIME_CAP)])
        super().__init__(self.planner, "planner_matrix_peer",
                         executor_factory=partial(MultiThreadedExecutor, num_threads=4))
        node = self.node
        self.map_pub = node.create_publisher(OccupancyGrid, "/map", LATCHED)
        self.client = node.create_client(PlanPath, "/plan_path")
        assert self.spin_until(lambda: node.count_publishers("/rosout") > 0 and self.client.service_is_ready()
                               and self.map_pub.get_subscription_count() > 0)

    def publish_map(self, grid):
        old = self.planner._planning  # noqa: SLF001 - the node's current map
        self.map_pub.publish(grid)
        assert self.spin_until(lambda: self.planner._planning is not old)  # noqa: SLF001

    def plan(self, request) -> PlanPath.Response:
        return self.call(self.client, request, timeout=60.0)

    def assert_good_answer(self, frame="map"):
        resp = self.plan(request(frame=frame))
        assert resp.error_code == R.SUCCESS, resp.error_msg
        xy = np.array([(p.pose.position.x, p.pose.position.y) for p in resp.path.poses])
        assert len(xy) >= 2 and resp.path.header.frame_id == self.planner._planning.map.frame_id  # noqa: SLF001
        assert math.dist(xy[0], START) < 1e-6 and math.dist(xy[-1], GOAL) <= RADIUS + 1e-6
        assert min_clearance(xy, grid_to_map(good_grid())).min() >= CLEARANCE
        assert all(math.isfinite(v) for v in (resp.path_length, resp.path_cost, resp.planning_time))


@pytest.fixture(scope="module")
def planner(module_context):
    h = PlannerHarness(module_context)
    h.publish_map(good_grid())
    h.assert_good_answer()
    yield h
    h.close()


def pose(xy, yaw=0.0, frame="map"):
    p = PoseStamped()
    p.header.frame_id = frame
    p.pose.position.x, p.pose.position.y = float(xy[0]), float(xy[1])
    p.pose.orientation = yaw_to_quaternion(yaw)
    return p


def request(frame="map", **fields) -> PlanPath.Request:
    req = PlanPath.Request()
    req.start, req.goal = pose(START, frame=frame), pose(GOAL, frame=frame)
    req.goal_radius, req.max_iterations, req.planner, req.seed = RADIUS, 400, "rrt_star", 3
    for field, value in fields.items():
        set_field(req, field, value)
    return req


def _codes(nonfinite, huge, nonfinite_text, huge_text):
    return {"nan": (nonfinite, nonfinite_text), "inf": (nonfinite, nonfinite_text),
            "-inf": (nonfinite, nonfinite_text), "huge": (huge, huge_text)}


#: request field -> {bad value name: (error code, text of the message)}.
FIELD_OUTCOMES = {
    "start.pose.position.x": _codes(R.INVALID_REQUEST, R.START_OUTSIDE_MAP, "finite", "outside the map"),
    "start.pose.position.y": _codes(R.INVALID_REQUEST, R.START_OUTSIDE_MAP, "finite", "outside the map"),
    "start.pose.orientation.x": _codes(R.INVALID_REQUEST, R.INVALID_REQUEST, "unit quaternion", "unit quaternion"),
    "start.pose.orientation.y": _codes(R.INVALID_REQUEST, R.INVALID_REQUEST, "unit quaternion", "unit quaternion"),
    "start.pose.orientation.z": _codes(R.INVALID_REQUEST, R.INVALID_REQUEST, "unit quaternion", "unit quaternion"),
    "start.pose.orientation.w": _codes(R.INVALID_REQUEST, R.INVALID_REQUEST, "unit quaternion", "unit quaternion"),
    "start_speed": _codes(R.INVALID_REQUEST, R.INVALID_REQUEST, "start speed", "v_max"),
    "goal.pose.position.x": _codes(R.INVALID_REQUEST, R.GOAL_OUTSIDE_MAP, "finite", "outside the map"),
    "goal.pose.position.y": _codes(R.INVALID_REQUEST, R.GOAL_OUTSIDE_MAP, "finite", "outside the map"),
    "goal_radius": _codes(R.INVALID_REQUEST, R.INVALID_REQUEST, "goal radius", "goal radius"),
    "time_limit": _codes(R.INVALID_REQUEST, R.SUCCESS, "time_limit", f"capped to {TIME_CAP:g} s"),
}
# A goal region of radius 1e300 m holds the start: solved by staying there (a valid answer).
FIELD_OUTCOMES["goal_radius"]["huge"] = (R.SUCCESS, "")
REQUEST_CASES = [(f"{field}={name}", field, value, *FIELD_OUTCOMES[field][name])
                 for field in FIELD_OUTCOMES for name, value in BAD_NUMBERS.items()] + [
    # fields the planner does not read: ignored
    *[(f"{field}={name}", field, value, R.SUCCESS, "")
      for field in ("start.pose.position.z", "goal.pose.position.z", "goal.pose.orientation.z")
      for name, value in BAD_NUMBERS.items()],
    # integer fields at their extremes
    ("max_iterations=uint32-max", "max_iterations", 2 ** 32 - 1, R.SUCCESS, f"capped to {ITERATIONS_CAP}"),
    ("seed=uint32-max", "seed", 2 ** 32 - 1, R.SUCCESS, ""),
    ("goal_radius=-1", "goal_radius", -1.0, R.INVALID_REQUEST, "goal radius"),
    ("start_speed=-0.5", "start_speed", -0.5, R.INVALID_REQUEST, "start speed"),
    ("time_limit=-1", "time_limit", -1.0, R.INVALID_REQUEST, "time_limit"),
    ("start.pose.orientation=zero", "start.pose.orientation.w", 0.0, R.INVALID_REQUEST, "unit quaternion"),
    ("start.pose.orientation=non-unit", "start.pose.orientation.w", 0.5, R.INVALID_REQUEST, "unit quaternion"),
    ("planner=unknown", "planner", "a_star", R.UNKNOWN_PLANNER, "unknown planner"),
    ("planner=empty(default)", "planner", "", R.SUCCESS, ""),
    ("start.frame=odom", "start.header.frame_id", "odom", R.INVALID_REQUEST, "frame 'odom'"),
    ("goal.frame=odom", "goal.header.frame_id", "odom", R.INVALID_REQUEST, "frame 'odom'"),
    ("start-in-obstacle", "start.pose.position.x", 75.0, R.START_OCCUPIED, "obstacle"),
    ("goal-in-obstacle", "goal.pose.position.x", 75.0, R.GOAL_OCCUPIED, "obstacle"),
    ("start-outside-map", "start.pose.position.x", -5.0, R.START_OUTSIDE_MAP, "outside the map"),
]


@pytest.mark.parametrize("case, field, value, code, text", REQUEST_CASES, ids=ids(REQUEST_CASES))
def test_service_plan_path_field(planner, case, field, value, code, text):
    since = planner.mark()
    resp = planner.plan(request(**{field: value}))
    assert resp.error_code == code and text in resp.error_msg, (resp.error_code, resp.error_msg)
    if code != R.SUCCESS:
        assert resp.path.poses == []          # the payload is valid only on success (Nav2's rule)
        planner.wait_rejection(since, "/plan_path failed", f"code {code}")
    planner.assert_good_answer()


def test_service_plan_path_start_is_the_goal(planner):
    """A degenerate problem: the start lies in the goal region - a valid trajectory that stays."""
    resp = planner.plan(request(**{"goal.pose.position.x": START[0], "goal.pose.position.y": START[1]}))
    assert resp.error_code == R.SUCCESS, resp.error_msg
    xy = np.array([(p.pose.position.x, p.pose.position.y) for p in resp.path.poses])
    assert len(xy) >= 1 and np.all(np.hypot(*(xy - START).T) <= RADIUS + 1e-9)
    assert resp.path_length == pytest.approx(0.0, abs=1e-9)
    planner.assert_good_answer()


def test_service_plan_path_goal_unreachable_then_served(planner):
    walled = good_grid()
    occ = np.asarray(walled.data, dtype=np.int8).reshape(60, 80).copy()
    occ[:, 40:42] = 100                      # a wall between start and goal, border to border
    walled.data = occ.ravel().tolist()
    planner.publish_map(walled)
    resp = planner.plan(request())
    assert resp.error_code == R.NO_VALID_PATH and "goal region" in resp.error_msg
    planner.publish_map(good_grid())
    planner.assert_good_answer()


# --- /map -----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("case, grid, text", MAP_CASES, ids=ids(MAP_CASES))
def test_message_map_refused_keeps_the_previous_map(planner, case, grid, text):
    before = planner.planner._planning  # noqa: SLF001
    planner.publish_until_rejection(lambda: planner.map_pub.publish(grid), "/map refused, keeping the previous map", text)
    assert planner.planner._planning is before  # noqa: SLF001
    planner.assert_good_answer()


def test_message_map_in_another_frame_is_planned_in_that_frame(planner):
    """The planner plans in the map's frame: requests must then be in it (or unset)."""
    planner.publish_map(good_grid("odom"))
    resp = planner.plan(request())
    assert resp.error_code == R.INVALID_REQUEST and "not the map frame 'odom'" in resp.error_msg
    planner.assert_good_answer(frame="odom")
    planner.assert_good_answer(frame="")
    planner.publish_map(good_grid())
    planner.assert_good_answer()
