"""The fault_estimator node in-process: a fault on the real plant is detected and announced on the
latched /usv/fault_estimate for the transition's end + announce_delay; every bad input (odometry
not finite, implausible or in another frame, a stamp going back, a gap, a command not finite,
stale or missing, no odometry or no commands at all) makes no decision, publishes a status with
the reason, logs it, holds the estimate, and the next good transition is processed; sim time
going back starts the estimator over."""
from __future__ import annotations

import math

import pytest
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg

from reliability_harness import PERIOD_NS, Peer, ids, module_context  # noqa: F401
from usv_common.geometry import ns_to_time, time_to_ns
from usv_common.qos import CLOCK, LATCHED, RELIABLE
from usv_control_pkg.fault_estimator_node import FaultEstimatorNode
from usv_core.faults import FaultKind, FaultState, Thruster, ThrusterFault
from usv_core.plant import PlantSimulator
from usv_core.vessel import load_vessel_config
from usv_interfaces.msg import FaultEstimatorStatus, FaultStatus, ThrusterCommand

VESSEL = load_vessel_config()
WARMUP = 8.0          # s: the node's warm-up here (short, so a case reaches decisions quickly)
INPUT_TIMEOUT = 0.5   # s of wall time


class EstimatorHarness(Peer):
    """The node, a peer publishing the plant's odometry and the commands, and the real plant."""

    def __init__(self, ctx):
        self.estimator = FaultEstimatorNode(context=ctx, parameter_overrides=[
            Parameter("warmup", value=WARMUP), Parameter("input_timeout", value=INPUT_TIMEOUT)])
        super().__init__(self.estimator, "fault_estimator_matrix_peer")
        node = self.node
        self.estimates: list[FaultStatus] = []
        self.status: list[FaultEstimatorStatus] = []
        node.create_subscription(FaultStatus, "/usv/fault_estimate", self.estimates.append, LATCHED)
        node.create_subscription(FaultEstimatorStatus, "/fault_estimator/status", self.status.append, RELIABLE)
        self.odom_pub = node.create_publisher(Odometry, "/usv/odom", RELIABLE)
        self.cmd_pub = node.create_publisher(ThrusterCommand, "/usv/thrust_cmd", RELIABLE)
        self.plant = PlantSimulator(VESSEL, (0.0, 0.0, 0.0, 0.8, 0.0, 0.0))
        assert self.spin_until(lambda: self.estimates and self.odom_pub.get_subscription_count() > 0
                               and self.cmd_pub.get_subscription_count() > 0
                               and node.count_publishers("/rosout") > 0)
        self.odometry(self.plant.time_ns, self.plant.state[3:])

    def odometry(self, stamp_ns: int, nu, frame: str = "map", child: str = "base_link") -> None:
        msg = Odometry()
        msg.header.stamp, msg.header.frame_id, msg.child_frame_id = ns_to_time(stamp_ns), frame, child
        msg.pose.pose.orientation.w = 1.0
        msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.angular.z = (float(v) for v in nu)
        self.odom_pub.publish(msg)

    def command(self, stamp_ns: int, thrust) -> None:
        msg = ThrusterCommand()
        msg.header.stamp = ns_to_time(stamp_ns)
        msg.left, msg.right = (float(v) for v in thrust)
        self.cmd_pub.publish(msg)

    def status_for(self, stamp_ns: int, since: int = 0):
        return next((s for s in self.status[since:] if time_to_ns(s.header.stamp) == stamp_ns), None)

    def good_step(self, thrust=None) -> FaultEstimatorStatus:
        """One lock-step period of the plant: the command of t_k (default: a few newtons around
        38 N, so the calibration sees some excitation), then the odometry of t_k+1; returns the
        status of that transition (asserted processed)."""
        t = self.plant.time
        thrust = thrust or (38.0 + 4.0 * math.sin(0.31 * t), 38.0 + 4.0 * math.sin(0.37 * t + 1.0))
        since = len(self.status)
        self.command(self.plant.time_ns, thrust)
        self.plant.step(thrust, 0.1)
        self.odometry(self.plant.time_ns, self.plant.state[3:])
        t1 = self.plant.time_ns
        assert self.spin_until(lambda: self.status_for(t1, since) is not None)
        s = self.status_for(t1, since)
        assert s.processed, s.reason
        return s

    def restart_chain(self) -> None:
        """A new chain 1 s later, as after a restart of the vessel's sensors: an odometry the
        estimator refuses (a frame of this harness's own, so its warning is of a kind no case
        logs), a good one, then one good step."""
        stamp = self.plant.time_ns + 1_000_000_000
        self.odometry(stamp, self.plant.state[3:], frame="harness_restart")
        self.plant = PlantSimulator(VESSEL, self.plant.state, start_time=stamp * 1e-9)
        self.odometry(self.plant.time_ns, self.plant.state[3:])
        self.good_step()


@pytest.fixture(scope="module")
def harness(module_context):  # noqa: F811
    h = EstimatorHarness(module_context)
    yield h
    h.close()


def test_a_fault_is_detected_and_announced_latched(harness):
    h = harness
    while h.plant.time < WARMUP + 2.0:
        h.good_step()
    assert len(h.estimates) == 1 and not h.estimates[0].faults and time_to_ns(h.estimates[0].header.stamp) == 0
    h.plant.set_faults(FaultState().with_fault(ThrusterFault(Thruster.LEFT, FaultKind.PROPORTIONAL, effectiveness=0.4)))
    onset = h.plant.time_ns
    for _ in range(20):
        s = h.good_step()
    assert h.spin_until(lambda: len(h.estimates) >= 2)
    first, last = h.estimates[1], h.estimates[-1]
    # decided on the first faulty transition (ending at onset + 0.1 s), announced for its end
    assert time_to_ns(first.header.stamp) == onset + PERIOD_NS
    for msg in (first, last):
        assert [(f.thruster, f.kind) for f in msg.faults] == [(0, FaultKind.PROPORTIONAL)]
        assert msg.faults[0].effectiveness == pytest.approx(0.4, abs=0.03)
    assert s.left.kind == FaultKind.PROPORTIONAL and s.left.segment_samples >= 19 and s.detecting
    assert s.estimate.faults[0].thruster == 0 and not s.calibrating
    # a subscriber that joins late is handed the latest estimate (transient local)
    late = []
    h.node.create_subscription(FaultStatus, "/usv/fault_estimate", late.append, LATCHED)
    assert h.spin_until(lambda: late) and late[-1] == h.estimates[-1] and len(late) == 1
    h.plant.set_faults(FaultState())   # cleared: the remaining cases start from a recovered vessel
    for _ in range(40):
        h.good_step()
    assert h.spin_until(lambda: not h.estimates[-1].faults)


def _odom(h, nu=None, frame="map", child="base_link", dt_ns=PERIOD_NS):
    """The command of t_k (waited for: it must not arrive after the odometry), then an odometry
    dt_ns later carrying `nu` in the frames given; its stamp."""
    h.command(h.plant.time_ns, (38.0, 38.0))
    assert h.spin_until(lambda: h.plant.time_ns in h.estimator.core._commands)  # noqa: SLF001
    stamp = h.plant.time_ns + dt_ns
    h.odometry(stamp, h.plant.state[3:] if nu is None else nu, frame, child)
    return stamp


BAD_INPUTS = [
    ("odometry-u-nan", lambda h: _odom(h, nu=(math.nan, 0.0, 0.0)), "not three finite"),
    ("odometry-r-inf", lambda h: _odom(h, nu=(0.8, 0.0, math.inf)), "not three finite"),
    ("odometry-u-huge", lambda h: _odom(h, nu=(1e6, 0.0, 0.0)), "implausible |u|"),
    ("odometry-frame", lambda h: _odom(h, frame="odom"), "frames 'odom'"),
    ("odometry-child-frame", lambda h: _odom(h, child="imu"), "frames 'map' / 'imu'"),
    ("odometry-stamp-back", lambda h: _odom(h, dt_ns=-5 * PERIOD_NS), "goes back"),
    ("odometry-gap", lambda h: _odom(h, dt_ns=20 * PERIOD_NS), "gap of 2.000 s"),
    ("command-nan", lambda h: (h.command(h.plant.time_ns + PERIOD_NS, (math.nan, 1.0)), h.plant.time_ns + PERIOD_NS)[1],
     "not two finite"),
    ("command-stale", lambda h: (h.command(h.plant.time_ns - 7 * PERIOD_NS - 1, (30.0, 30.0)),
                                 h.plant.time_ns - 7 * PERIOD_NS - 1)[1], "stale"),
]


@pytest.mark.parametrize("case, bad, text", BAD_INPUTS, ids=ids(BAD_INPUTS))
def test_a_bad_input_is_refused_with_a_reason_and_the_estimate_is_held(harness, case, bad, text):
    h = harness
    h.restart_chain()
    since, mark, published = len(h.status), h.mark(), len(h.estimates)
    transitions = h.estimator.core.transitions
    stamp = bad(h)
    assert h.spin_until(lambda: any(not s.processed and text in s.reason for s in h.status[since:])), \
        [s.reason for s in h.status[since:]]
    refused = next(s for s in h.status[since:] if not s.processed and text in s.reason)
    assert time_to_ns(refused.header.stamp) == stamp
    h.wait_rejection(mark, text)
    h.settle(0.2)
    assert h.estimator.core.transitions == transitions and len(h.estimates) == published
    h.restart_chain()                         # alive: the next good transition is processed


def test_a_period_whose_command_never_came_is_reported(harness):
    h = harness
    h.restart_chain()
    since, mark = len(h.status), h.mark()
    t0 = h.plant.time_ns
    h.plant.step((38.0, 38.0), 0.1)           # the plant applied a command the estimator never heard
    h.odometry(h.plant.time_ns, h.plant.state[3:])
    h.good_step()                             # the next command arrives: the one of t0 never will
    assert any(not s.processed and f"no /usv/thrust_cmd for t = {t0 * 1e-9:.3f} s" in s.reason
               for s in h.status[since:])
    h.wait_rejection(mark, "no /usv/thrust_cmd")


def test_a_missing_command_stream_and_missing_odometry_are_reported_by_the_watchdog(harness):
    h = harness
    h.restart_chain()
    since, mark = len(h.status), h.mark()
    for _ in range(8):                        # odometry alone, 0.1 s of wall time apart
        h.plant.step((38.0, 38.0), 0.1)
        h.odometry(h.plant.time_ns, h.plant.state[3:])
        h.settle(0.1)
    h.wait_rejection(mark, "no /usv/thrust_cmd for", "while odometry comes", timeout=5.0)
    # the status is published before the log, but the two topics arrive in either order
    assert h.spin_until(lambda: any(not s.processed and "no decisions, estimate held" in s.reason
                                    for s in h.status[since:]))
    mark = h.mark()
    h.wait_rejection(mark, "no /usv/odom for", timeout=5.0)   # nothing at all now
    h.restart_chain()


def test_sim_time_going_back_starts_the_estimator_over(module_context):  # noqa: F811
    node = FaultEstimatorNode(context=module_context, parameter_overrides=[
        Parameter("use_sim_time", value=True), Parameter("warmup", value=WARMUP)])
    h = Peer(node, "fault_estimator_clock_peer")
    try:
        clock = h.node.create_publisher(ClockMsg, "/clock", CLOCK)
        assert h.spin_until(lambda: clock.get_subscription_count() > 0)
        clock.publish(ClockMsg(clock=ns_to_time(50 * 10 ** 9)))
        assert h.spin_until(lambda: node.get_clock().now().nanoseconds == 50 * 10 ** 9)
        node.core.transitions = 7             # as if it had run
        mark = h.mark()
        clock.publish(ClockMsg(clock=ns_to_time(10 ** 9)))
        h.wait_rejection(mark, "sim time jumped back", "starts over")
        assert node.core.transitions == 0 and len(node.published) == 2
        assert not node.published[-1].faults and time_to_ns(node.published[-1].header.stamp) == 0
    finally:
        h.close()
