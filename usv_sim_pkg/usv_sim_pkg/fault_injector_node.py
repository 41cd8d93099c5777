"""fault_injector: thruster faults from a schedule (by sim time, position or distance travelled) and
on request (/inject_fault), published on the latched /usv/fault on every change and once at start.

The schedule is the `schedule` string-array parameter, one fault per string (format in
usv_core.fault_schedule), e.g. ['right proportional 0.5 x>=75']. Triggers are evaluated on each
/usv/odom sample against its header stamp (sim time) and pose, so in lock-step the onset is
deterministic to one control period.

After each odometry sample it accepts (and any status it fired) the injector reports the sample's
stamp on /fault_injector/heard (std_msgs/Header): a lock-step plant with `wait_for_injector` steps
on only once the injector has heard its time, so a loaded machine does not make an onset late
(unless the plant logs a peer timeout, or an `activation_delay` of 0 leaves no period of slack).

The FaultStatus stamp is when the announced faults take effect (usv_core.faults.FaultTimeline):
the sim time of the deciding odometry (for manual injections: the latest odometry seen) plus
`activation_delay`, so the plant and the controller, which hear of it a few milliseconds of wall
time later, both apply it from the same control period in every lock-step run. The start-up
status (healthy) and a manual injection before any odometry are stamped 0: "from now on".
"""
from __future__ import annotations

import dataclasses

from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Header

from usv_common.callbacks import guarded
from usv_common.fault_msgs import fault_status_message
from usv_common.geometry import MessageError, ns_to_time, time_to_seconds
from usv_common.node_main import EVENTS_EXECUTOR, run_node
from usv_common.odometry_cdr import read_odometry
from usv_common.params import declare_config, vessel_config_param
from usv_common.qos import LATCHED, RELIABLE
from usv_core.fault_schedule import FaultInjectorConfig
from usv_core.faults import FaultError, ThrusterFault as CoreFault
from usv_core.vessel import load_vessel_config
from usv_interfaces.msg import FaultStatus
from usv_interfaces.srv import InjectFault

NAME = "fault_injector"
MAP_FRAME = "map"

#: FaultError.field -> InjectFault error code: the one place requests' errors become codes.
ERROR_CODES = {
    "thruster": InjectFault.Response.INVALID_THRUSTER,
    "kind": InjectFault.Response.INVALID_KIND,
    "effectiveness": InjectFault.Response.INVALID_EFFECTIVENESS,
    "max_thrust": InjectFault.Response.INVALID_MAX_THRUST,
}


@dataclasses.dataclass(frozen=True)
class FaultInjectorNodeSettings:
    vessel_config: str = vessel_config_param("its healthy thrust maximum bounds T_fault_max")


#: Everything the node declares: (config class, parameter-name prefix).
PARAMETERS = ((FaultInjectorConfig, ""), (FaultInjectorNodeSettings, ""))


class FaultInjectorNode(Node):
    def __init__(self, **kwargs):
        super().__init__(NAME, **kwargs)
        config = declare_config(self, FaultInjectorConfig).validate()
        settings = declare_config(self, FaultInjectorNodeSettings)
        self.thrusters = load_vessel_config(settings.vessel_config or None).thrusters
        self._last_odom_ns: int | None = None  # sim time of the latest odometry
        self.injector = config.injector(self.thrusters)
        self.published: list[FaultStatus] = []  # every status sent (for tests and the log)
        self._pub = self.create_publisher(FaultStatus, "/usv/fault", LATCHED)
        self._heard_pub = self.create_publisher(Header, "/fault_injector/heard", RELIABLE)
        self._heard = Header()  # reused: only the stamp changes
        self.create_subscription(Odometry, "/usv/odom", self._guarded(self._on_odom), RELIABLE, raw=True)
        self.create_service(InjectFault, "/inject_fault", self._on_inject)
        self._publish(None)
        entries = list(config.schedule)
        self.get_logger().info(f"{len(entries)} scheduled fault(s): {entries or 'none'}; /usv/fault: healthy")

    def _guarded(self, callback):
        return guarded(self.get_logger(), callback)

    # --- schedule --------------------------------------------------------------------------------------
    def _on_odom(self, raw: bytes) -> None:
        odom = read_odometry(raw)  # raw: the fields read from the bytes (usv_common.odometry_cdr)
        if odom.frame_id not in ("", MAP_FRAME):  # the triggers' x, y are in map
            raise MessageError(f"odometry in frame '{odom.frame_id}' is not '{MAP_FRAME}'; ignored")
        self._last_odom_ns = t_ns = odom.stamp_ns
        before = self.injector.state
        fired = self.injector.on_odometry(t_ns * 1e-9, odom.x, odom.y)
        for entry in fired:
            self.get_logger().warning(f"scheduled fault '{entry.text}' fired at t = "
                                      f"{t_ns * 1e-9:.2f} s, x = {odom.x:.2f} m, y = {odom.y:.2f} m, "
                                      f"travelled {self.injector.distance:.1f} m: {entry.fault.describe()}")
        if self.injector.state != before:
            self._publish(t_ns)
        self._heard.stamp = ns_to_time(t_ns)
        self._heard_pub.publish(self._heard)

    # --- /inject_fault -------------------------------------------------------------------------------
    def _on_inject(self, request: InjectFault.Request, response: InjectFault.Response) -> InjectFault.Response:
        """Validate and apply; every failure becomes an error code here, nothing escapes."""
        try:
            if request.clear_all:
                changed = self.injector.clear_all()
                what = "all faults cleared"
            else:
                f = request.fault
                fault = CoreFault.validated(f.thruster, f.kind, f.effectiveness, f.max_thrust, self.thrusters)
                changed = self.injector.set_fault(fault)
                what = fault.describe()
            if changed:
                self._publish(self._last_odom_ns)
            self.get_logger().info(f"/inject_fault: {what}{'' if changed else ' (no change)'}")
            response.error_code, response.error_msg = InjectFault.Response.SUCCESS, ""
        except FaultError as exc:
            response.error_code = ERROR_CODES.get(exc.field, InjectFault.Response.UNKNOWN)
            response.error_msg = str(exc)
            self.get_logger().warning(f"/inject_fault refused: {exc}")
        except Exception as exc:  # noqa: BLE001 - the catch-all: log, answer UNKNOWN
            response.error_code = InjectFault.Response.UNKNOWN
            response.error_msg = f"unexpected {type(exc).__name__}: {exc}"
            self.get_logger().error(f"/inject_fault: {response.error_msg}")
        return response

    # --- output ------------------------------------------------------------------------------------------
    def _publish(self, decided_ns: int | None) -> None:
        """Announce the injector's faults for decided_ns + activation_delay (None: stamp 0, now)."""
        status = fault_status_message(*self.injector.announcement(decided_ns))
        self._pub.publish(status)
        self.published.append(status)
        if status.faults:
            when = (f"from t = {time_to_seconds(status.header.stamp):.2f} s" if decided_ns is not None
                    else "from now on")
            self.get_logger().info(f"/usv/fault: {self.injector.state.describe()} {when}")


def main(args=None):
    return run_node(lambda: FaultInjectorNode(), NAME, args, executor_factory=EVENTS_EXECUTOR)


if __name__ == "__main__":
    import sys
    sys.exit(main())
