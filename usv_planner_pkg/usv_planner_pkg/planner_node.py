"""planner: the /plan_path service (usv_interfaces/srv/PlanPath) on the current /map.

A thin wrapper of usv_core.planning: it converts the request and parameters into a problem, a
planner and a termination condition, and the result into the response, /usv/reference_path
(nav_msgs/Path, latched; pose stamps = planned times from the start) and /planner/tree
(visualization_msgs/MarkerArray: tree, beacons, trajectory). The request's vessel condition (its
`faults`, and the start's speed and yaw rate) sets the kinodynamic limits the planner uses:
usv_core.planning.vessel_limits derives them from the vessel model (healthy: vessel.yaml's).
Where the mission_manager hands plans to the controller, the planner's /usv/reference_path is
remapped to /planner/path so that only one node feeds the controller.

Concurrency: the service runs in a reentrant callback group on a multi-threaded executor, so
while one request plans, a second one is answered at once with BUSY and /map updates are still
taken. A new map is converted (distance transform) in its own callback group; a planning request
keeps the map it started with. On shutdown the cancel flag stops a running plan (CANCELED).

Every outcome is a PlannerStatus - a planner's result, or the status of the PlanningError that
refused the request before a planner ran (malformed numbers, unknown planner, no map) - and
becomes an error code in ONE place (`_ERROR_CODES` / `_plan`), with a final catch-all that logs
and answers UNKNOWN; no exception leaves a callback.
"""
from __future__ import annotations

import dataclasses
import threading

from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import OccupancyGrid, Path
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from usv_common.geometry import MessageError, seconds_to_time, unit_quaternion_yaw, yaw_to_quaternion
from usv_common.map_msgs import grid_to_map
from usv_common.node_main import run_node
from usv_common.params import declare_config, vessel_config_param
from usv_common.planning_msgs import limits_message
from usv_common.qos import LATCHED
from usv_common.sampled_clock import SampledSimClock
from usv_core.errors import UsvError
from usv_core.faults import FaultError, fault_state_of
from usv_core.maps.occupancy import MapError
from usv_core.params import param
from usv_core.planning import (InvalidRequestError, PlannerSettings, PlannerStatus, PlanningContext,
                               PlanningError, PlanResult)
from usv_core.planning.kinodynamic_model import KinodynamicLimits
from usv_core.planning.request import (PlannedRequest, PlanRequest, PlanRequestDefaults, sampled_path,
                                       solve_request)
from usv_core.vessel import load_vessel_config
from usv_interfaces.srv import PlanPath

NAME = "planner"
R = PlanPath.Response

#: The one mapping from planning outcomes to PlanPath error codes (anything else: UNKNOWN).
_ERROR_CODES = {
    PlannerStatus.EXACT_SOLUTION: R.SUCCESS,
    PlannerStatus.NO_MAP: R.NO_MAP,
    PlannerStatus.START_OUTSIDE_MAP: R.START_OUTSIDE_MAP,
    PlannerStatus.START_OCCUPIED: R.START_OCCUPIED,
    PlannerStatus.GOAL_OUTSIDE_MAP: R.GOAL_OUTSIDE_MAP,
    PlannerStatus.GOAL_OCCUPIED: R.GOAL_OCCUPIED,
    PlannerStatus.APPROXIMATE_SOLUTION: R.NO_VALID_PATH,
    PlannerStatus.NO_SOLUTION: R.NO_VALID_PATH,
    PlannerStatus.TIMEOUT: R.TIMEOUT,
    PlannerStatus.ABORT: R.CANCELED,
    PlannerStatus.UNKNOWN_PLANNER: R.UNKNOWN_PLANNER,
    PlannerStatus.INVALID_REQUEST: R.INVALID_REQUEST,
    PlannerStatus.UNCONTROLLABLE: R.UNCONTROLLABLE,
}


@dataclasses.dataclass(frozen=True)
class PlannerNodeSettings:
    """The node's own parameters (the planners' are PlannerSettings', a request's defaults and caps
    PlanRequestDefaults')."""

    tree_marker_max_edges: int = param(20_000, "Tree edges drawn on /planner/tree at most", lo=0,
                                       hi=10_000_000)
    vessel_config: str = vessel_config_param("its planning limits and hull clearance")


#: Everything the node declares: (config class, parameter-name prefix).
PARAMETERS = ((PlannerSettings, ""), (PlanRequestDefaults, ""), (PlannerNodeSettings, ""))


class PlannerNode(Node):
    def __init__(self, **kwargs):
        super().__init__(NAME, **kwargs)
        self._sim_clock = SampledSimClock(self)  # stamps: the latest /clock, read on demand
        self.planner_settings = declare_config(self, PlannerSettings).validate()
        self.defaults = d = declare_config(self, PlanRequestDefaults)
        self.settings = s = declare_config(self, PlannerNodeSettings)
        self.vessel = load_vessel_config(s.vessel_config or None)
        # refuse a cruise_speed above the vessel's v_max now, not at the first request
        KinodynamicLimits.from_planning(self.vessel.planning, self.planner_settings.cruise_speed)

        self._planning: PlanningContext | None = None  # of the current /map (not rclpy's Node._context)
        self._busy = threading.Lock()
        self._cancel = threading.Event()
        self._path_pub = self.create_publisher(Path, "/usv/reference_path", LATCHED)
        self._tree_pub = self.create_publisher(MarkerArray, "/planner/tree", LATCHED)
        # /planner/tree is built after the response has gone (its thousands of Point messages take
        # ~0.1 s per 2000 tree edges; a replanning client should not wait for them)
        self._tree_pending: PlanResult | None = None   # the latest result, guarded by _tree_lock
        self._tree_lock = threading.Lock()
        self.create_timer(0.05, self._on_tree_timer, callback_group=MutuallyExclusiveCallbackGroup(),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_subscription(OccupancyGrid, "/map", self._on_map, LATCHED,
                                 callback_group=MutuallyExclusiveCallbackGroup())
        self.create_service(PlanPath, "/plan_path", self._on_plan_path,
                            callback_group=ReentrantCallbackGroup())
        self.get_logger().info(f"waiting for /map; default planner {d.default_planner}")

    # --- callbacks ------------------------------------------------------------------------------------
    def _on_map(self, msg: OccupancyGrid) -> None:
        try:
            context = PlanningContext(grid_to_map(msg), self.vessel, self.defaults.check_step or None)
        except (MapError, UsvError) as exc:
            self.get_logger().error(f"/map refused, keeping the previous map: {exc}")
            return
        except Exception as exc:  # noqa: BLE001 - a bad map must not kill the node
            self.get_logger().error(f"/map: unexpected error, keeping the previous map: {exc!r}")
            return
        self._planning = context
        m = context.map
        self.get_logger().info(f"/map: {m.width} x {m.height} cells of {m.resolution:g} m, "
                               f"|X_free| = {context.space.free_area:.0f} m^2 for a "
                               f"{context.validity.required_clearance:g} m hull clearance")

    def _on_plan_path(self, request: PlanPath.Request, response: PlanPath.Response) -> PlanPath.Response:
        if not self._busy.acquire(blocking=False):
            response.error_code = R.BUSY
            response.error_msg = "another /plan_path request is being planned; try again"
            return response
        try:
            self._plan(request, response)
        finally:
            self._busy.release()
        return response

    def on_shutdown(self) -> None:
        """Stop a running plan (it answers CANCELED)."""
        self._cancel.set()

    # --- the one place where errors become codes -----------------------------------------------------------
    def _plan(self, request: PlanPath.Request, response: PlanPath.Response) -> None:
        try:
            status, message = self._answer(request, response)
        except PlanningError as exc:          # refused before a planner ran
            status, message = exc.status, str(exc)
        except Exception as exc:  # noqa: BLE001 - the node keeps serving after any bad request
            response.error_code, response.error_msg = R.UNKNOWN, f"unexpected error: {exc!r}"
            self.get_logger().error(f"/plan_path: unexpected error: {exc!r}")
            return
        response.error_code, response.error_msg = _ERROR_CODES.get(status, R.UNKNOWN), message
        if response.error_code != R.SUCCESS:
            self.get_logger().warn(f"/plan_path failed (code {response.error_code}): {message}")

    # --- request -> problem -> result ----------------------------------------------------------------------
    def _answer(self, request: PlanPath.Request, response: PlanPath.Response) -> tuple[PlannerStatus, str]:
        """Plan `request`; fill `response` (its path only on success); (status, message)."""
        planned = self._solve(request)
        result, notes = planned.result, planned.notes
        response.limits = limits_message(planned.limits)
        response.seed = result.seed
        response.planning_time = result.planning_time
        response.iterations = result.iterations
        response.tpbvp_calls = result.tpbvp_calls
        with self._tree_lock:
            self._tree_pending = result
        if not result.solved:
            return result.status, result.message
        self._fill(response, result)
        self._path_pub.publish(response.path)
        message = "; ".join(notes)
        self.get_logger().info(
            f"/plan_path: {result.planner} seed {result.seed}: {result.path_length:.1f} m, cost "
            f"{result.path_cost:.1f}, {result.planning_time:.3f} s, {result.iterations} iterations, "
            f"{result.tpbvp_calls} TPBVPs" + (f" ({message})" if message else ""))
        return result.status, message

    def _solve(self, request: PlanPath.Request) -> PlannedRequest:
        context = self._planning
        if context is None:
            raise PlanningError(PlannerStatus.NO_MAP, "no /map received yet")
        frame = context.map.frame_id
        for what, pose in (("start", request.start), ("goal", request.goal)):
            if pose.header.frame_id not in ("", frame):
                raise InvalidRequestError(f"{what} frame {pose.header.frame_id!r} is not the map "
                                                 f"frame {frame!r}")
        try:
            start_yaw = unit_quaternion_yaw(request.start.pose.orientation, "start orientation")
        except MessageError as exc:
            raise InvalidRequestError(str(exc)) from None
        try:
            faults = fault_state_of([(f.thruster, f.kind, f.effectiveness, f.max_thrust) for f in request.faults],
                                    self.vessel.thrusters)
        except FaultError as exc:
            raise InvalidRequestError(f"faults ({exc.field}): {exc}") from None
        start, goal = request.start.pose.position, request.goal.pose.position
        req = PlanRequest(start=(start.x, start.y, start_yaw), goal=(goal.x, goal.y),
                          start_speed=request.start_speed, start_yaw_rate=request.start_yaw_rate,
                          goal_radius=request.goal_radius, planner=request.planner,
                          max_iterations=request.max_iterations, time_limit=request.time_limit,
                          seed=request.seed, faults=faults)
        return solve_request(context, req, self.planner_settings, self.defaults, self.vessel, self._cancel)

    def _fill(self, response: PlanPath.Response, result: PlanResult) -> None:
        times, states = sampled_path(result, self.defaults)
        frame = self._planning.map.frame_id
        path = Path()
        path.header.frame_id = frame
        path.header.stamp = self._sim_clock.now().to_msg()
        for t, s in zip(times, states):
            pose = PoseStamped()
            pose.header.frame_id = frame
            pose.header.stamp = seconds_to_time(float(t))
            pose.pose.position.x, pose.pose.position.y = float(s[0]), float(s[1])
            pose.pose.orientation = yaw_to_quaternion(float(s[2]))
            path.poses.append(pose)
        response.path = path
        response.speeds = [float(v) for v in states[:, 3]]
        response.yaw_rates = [float(w) for w in states[:, 4]]
        response.path_length = float(result.path_length)
        response.path_cost = float(result.path_cost)

    def _on_tree_timer(self) -> None:
        with self._tree_lock:
            result, self._tree_pending = self._tree_pending, None
        if result is not None:
            self._publish_tree(result)

    def _publish_tree(self, result: PlanResult) -> None:
        frame = self._planning.map.frame_id if self._planning else "map"
        stamp = self._sim_clock.now().to_msg()
        markers = MarkerArray()
        clear = Marker(action=Marker.DELETEALL)
        clear.header.frame_id = frame
        markers.markers.append(clear)

        def marker(ns, kind, scale, rgba):
            m = Marker(ns=ns, id=0, type=kind, action=Marker.ADD)
            m.header.frame_id, m.header.stamp = frame, stamp
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = m.scale.z = scale
            m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
            return m

        edges = result.tree_edges[:self.settings.tree_marker_max_edges]
        if len(edges):
            tree = marker("tree", Marker.LINE_LIST, 0.3, (0.3, 0.5, 0.9, 0.6))
            for x0, y0, x1, y1 in edges:
                tree.points += [Point(x=float(x0), y=float(y0)), Point(x=float(x1), y=float(y1))]
            markers.markers.append(tree)
        if len(result.beacons):
            beacons = marker("beacons", Marker.SPHERE_LIST, 4.0, (1.0, 0.6, 0.0, 0.9))
            beacons.points = [Point(x=float(x), y=float(y)) for x, y in result.beacons]
            markers.markers.append(beacons)
        if result.trajectory is not None:
            _, states = result.trajectory.sample(max(self.defaults.path_sample_period, 1.0))
            line = marker("trajectory", Marker.LINE_STRIP, 0.8, (0.9, 0.1, 0.1, 1.0))
            line.points = [Point(x=float(s[0]), y=float(s[1])) for s in states]
            markers.markers.append(line)
        self._tree_pub.publish(markers)

    def destroy_node(self) -> None:
        self._sim_clock.destroy()
        super().destroy_node()


def main(args=None):
    return run_node(PlannerNode, NAME, args, executor_factory=lambda: MultiThreadedExecutor(num_threads=4))


if __name__ == "__main__":
    raise SystemExit(main())
