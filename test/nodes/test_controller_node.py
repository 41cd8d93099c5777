"""controller in-process: lock-step answers, bad/stale/missing odometry, references, faults,
realtime mode, refused parameters, and the closed loop with the plant node through a fault."""
from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from conftest import spin_until
from usv_common.geometry import time_to_ns, yaw_to_quaternion
from usv_common.qos import CLOCK, LATCHED, RELIABLE
from usv_control_pkg.controller_node import ControllerNode
from usv_core.control.controller import TrackingController
from usv_interfaces.msg import ControllerStatus, FaultStatus, ThrusterCommand, ThrusterFault
from usv_sim_pkg.plant_simulator_node import PlantSimulatorNode

LINE = {"reference.source": "line", "use_sim_time": True}
ODOM_STATE = (0.0, 0.0, 0.0, 0.8, 0.0, 0.0)   # Harness.odom's default state


class Harness:
    """The controller plus a peer node that plays the plant: odometry in, commands out."""

    def __init__(self, ctx, **params):
        self.ctrl = ControllerNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        self.peer = Node("controller_test_peer", context=ctx)
        self.cmds: list[ThrusterCommand] = []
        self.status: list[ControllerStatus] = []
        self.pred: list[Path] = []
        self.peer.create_subscription(ThrusterCommand, "/usv/thrust_cmd", self.cmds.append, RELIABLE)
        self.peer.create_subscription(ControllerStatus, "/controller/status", self.status.append, RELIABLE)
        self.peer.create_subscription(Path, "/controller/prediction", self.pred.append, RELIABLE)
        self.odom_pub = self.peer.create_publisher(Odometry, "/usv/odom", RELIABLE)
        self.fault_pub = self.peer.create_publisher(FaultStatus, "/usv/fault", LATCHED)
        self.path_pub = self.peer.create_publisher(Path, "/usv/reference_path", LATCHED)
        self.clock_pub = self.peer.create_publisher(Clock, "/clock", CLOCK)
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.ctrl)
        self.executor.add_node(self.peer)
        # the controller's subscriptions must be matched before the first message
        assert self.spin_until(lambda: self.odom_pub.get_subscription_count() > 0
                               and self.peer.count_publishers("/usv/thrust_cmd") > 0)

    def spin_until(self, predicate, timeout=10.0):
        return spin_until(self.executor, predicate, timeout)

    def odom(self, stamp_ns: int, state=ODOM_STATE):
        msg = Odometry()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        msg.header.frame_id, msg.child_frame_id = "map", "base_link"
        x, y, psi, u, v, r = state
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
        msg.pose.pose.orientation = yaw_to_quaternion(psi) if math.isfinite(psi) else msg.pose.pose.orientation
        if not math.isfinite(psi):
            msg.pose.pose.orientation.z = math.nan
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = float(u), float(v)
        msg.twist.twist.angular.z = float(r)
        self.odom_pub.publish(msg)

    def answered(self, n: int) -> bool:
        return self.spin_until(lambda: len(self.cmds) >= n and len(self.status) >= n)

    def close(self):
        self.executor.shutdown()
        self.ctrl.destroy_node()
        self.peer.destroy_node()


@pytest.fixture
def harness(ros_context, request):
    h = Harness(ros_context, **getattr(request, "param", LINE))
    yield h
    h.close()


def stamps(msgs):
    return [time_to_ns(m.header.stamp) for m in msgs]


def test_each_odometry_gets_exactly_one_command_with_its_stamp(harness):
    h = harness
    sent = [k * 100_000_000 for k in range(1, 6)]
    for k, stamp in enumerate(sent):
        h.odom(stamp, (0.08 * k, 0.0, 0.0, 0.8, 0.0, 0.0))
        assert h.answered(k + 1)
    h.spin_until(lambda: False, timeout=0.3)  # nothing more arrives
    assert stamps(h.cmds) == sent and stamps(h.status) == sent
    assert all(s.ok and s.fallback == ControllerStatus.FALLBACK_NONE for s in h.status)
    s = h.status[-1]
    assert s.mode == "rbf_ftc" and s.solver_status == "success" and s.solve_time > 0
    assert (s.commanded_left, s.commanded_right) == (h.cmds[-1].left, h.cmds[-1].right)
    assert s.nn_residual > 0.0  # trained on the transitions
    assert h.spin_until(lambda: len(h.pred) >= 5)
    assert len(h.pred[-1].poses) == 21 and h.pred[-1].header.frame_id == "map"
    assert time_to_ns(h.pred[-1].poses[1].header.stamp) - time_to_ns(h.pred[-1].header.stamp) == 100_000_000


def test_republished_odometry_gets_the_same_answer_and_older_stamps_are_stale(harness):
    h = harness
    h.odom(1_000_000_000)
    assert h.answered(1)
    h.odom(1_000_000_000)  # the plant's republication before the first command
    assert h.answered(2)
    assert stamps(h.cmds) == [1_000_000_000] * 2
    assert (h.cmds[0].left, h.cmds[0].right) == (h.cmds[1].left, h.cmds[1].right)
    h.odom(500_000_000)
    assert h.answered(3)
    assert not h.status[2].ok and "stale odometry" in h.status[2].message
    assert (h.cmds[2].left, h.cmds[2].right) == (0.0, 0.0)
    h.odom(1_100_000_000)  # the loop goes on normally
    assert h.answered(4) and h.status[3].ok


def test_sim_time_going_back_starts_a_new_run_answered_like_a_fresh_controller(harness):
    """A bag replayed in a loop: /clock jumps back; the new run's odometry (older than the last
    answered) is answered by the MPC, not refused as stale, and exactly as the first run's was.
    In lock-step the controller has no /clock callback: it reads sim time at such an odometry."""
    h = harness
    assert not [sub for sub in h.ctrl.subscriptions if sub.topic_name == "/clock"]

    def clock(t_ns):
        h.clock_pub.publish(Clock(clock=Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)))
        h.spin_until(lambda: False, timeout=0.2)  # delivered to the controller's clock reader

    start = (0.0, 0.5, 0.0, 0.8, 0.0, 0.0)
    clock(100_000_000_000)
    for k in range(3):
        h.odom(100_000_000_000 + k * 100_000_000, (0.08 * k, 0.5, 0.0, 0.8, 0.0, 0.0) if k else start)
        assert h.answered(k + 1)
    first_run = h.cmds[0]
    h.odom(100_050_000_000)  # older than the last answered, sim time not gone back: stale
    assert h.answered(4)
    assert not h.status[3].ok and "stale odometry" in h.status[3].message
    clock(5_000_000_000)  # the loop restarts the bag
    h.odom(5_000_000_000, start)
    assert h.answered(5)
    assert h.status[4].ok and h.status[4].fallback == ControllerStatus.FALLBACK_NONE, h.status[4].message
    assert (h.cmds[4].left, h.cmds[4].right) == (first_run.left, first_run.right)
    assert h.ctrl.get_clock().now().nanoseconds == 5_000_000_000


def test_non_finite_odometry_gets_zero_thrust_and_the_node_keeps_running(harness):
    h = harness
    h.odom(100_000_000, (0.0, 0.0, 0.0, math.nan, 0.0, 0.0))
    assert h.answered(1)
    h.odom(200_000_000, (0.0, 0.0, math.nan, 0.8, 0.0, 0.0))
    assert h.answered(2)
    for s, c, reason in zip(h.status, h.cmds, ("invalid state", "unit quaternion")):
        assert not s.ok and s.fallback == ControllerStatus.FALLBACK_ZERO and reason in s.message
        assert (c.left, c.right) == (0.0, 0.0)
    h.odom(300_000_000)
    assert h.answered(3) and h.status[2].ok


def straight_path(length: float, poses: int) -> Path:
    """A Path along the map's x axis from 0 to `length` m, without stamps."""
    path = Path()
    path.header.frame_id = "map"
    for x in np.linspace(0.0, length, poses):
        ps = PoseStamped()
        ps.pose.position.x = float(x)
        path.poses.append(ps)
    return path


@pytest.mark.parametrize("harness", [{"reference.source": "path"}], indirect=True)
def test_path_reference_no_path_bad_path_and_goal(harness):
    h = harness
    h.odom(100_000_000)
    assert h.answered(1)
    assert not h.status[0].ok and "no reference" in h.status[0].message
    assert (h.cmds[0].left, h.cmds[0].right) == (0.0, 0.0)

    path = straight_path(20.0, 11)
    h.path_pub.publish(path)
    assert h.spin_until(lambda: h.ctrl.core.has_path)
    h.odom(200_000_000, (5.0, 1.0, 0.0, 0.8, 0.0, 0.0))
    assert h.answered(2)
    s = h.status[1]
    assert s.ok and s.cross_track_error == pytest.approx(1.0) and s.progress == pytest.approx(5.0)
    assert not s.goal_reached and s.lag == 0.0       # path following: no clock to lag behind
    h.odom(300_000_000, (19.5, 0.2, 0.0, 0.1, 0.0, 0.0))
    assert h.answered(3) and h.status[2].goal_reached

    bad = Path()
    bad.header.frame_id = "odom"
    bad.poses = path.poses
    h.path_pub.publish(bad)
    assert h.spin_until(lambda: not h.ctrl.core.has_path)
    h.odom(400_000_000)
    assert h.answered(4) and "no reference" in h.status[3].message


@pytest.mark.parametrize("harness", [{"reference.source": "path", "reference.tracking": "time"}], indirect=True)
def test_time_tracking_reports_its_lag_behind_the_plans_clock(harness):
    """A path without stamps is timed at the cruise speed (0.8 m/s) from the first step: a vessel
    that stays put is 8 m behind the clock 10 s later, and the status says so."""
    h = harness
    h.path_pub.publish(straight_path(40.0, 21))
    assert h.spin_until(lambda: h.ctrl.core.has_path)
    h.odom(200_000_000, (5.0, 0.0, 0.0, 0.8, 0.0, 0.0))
    h.odom(10_200_000_000, (5.0, 0.0, 0.0, 0.8, 0.0, 0.0))
    assert h.answered(2)
    assert h.status[0].lag == pytest.approx(0.0) and h.status[1].lag == pytest.approx(8.0)


def test_fault_messages_set_the_strategy_and_invalid_ones_are_rejected(harness):
    h = harness
    msg = FaultStatus()
    msg.faults = [ThrusterFault(thruster=ThrusterFault.RIGHT, kind=ThrusterFault.PROPORTIONAL,
                                effectiveness=0.5)]
    msg.header.stamp.nanosec = 200_000_000  # announced for the step at t = 0.2 s
    h.fault_pub.publish(msg)
    assert h.spin_until(lambda: h.ctrl.fault_input.timeline.pending)
    h.odom(100_000_000)
    assert h.answered(1)
    assert h.ctrl.core.faults.right is None      # not yet due
    h.odom(200_000_000)
    assert h.answered(2)
    assert h.ctrl.core.faults.right is not None  # from its announced step on
    assert h.ctrl.core.strategy().effectiveness.tolist() == [1.0, 0.5]
    msg.faults = [ThrusterFault(thruster=ThrusterFault.LEFT, kind=ThrusterFault.PROPORTIONAL,
                                effectiveness=1.5)]
    h.fault_pub.publish(msg)
    h.spin_until(lambda: False, timeout=0.5)
    h.odom(300_000_000)
    assert h.answered(3)
    assert h.ctrl.core.faults.right is not None and h.ctrl.core.faults.left is None  # kept
    h.fault_pub.publish(FaultStatus())  # healthy again, from now on
    assert h.spin_until(lambda: len(h.ctrl.fault_input.timeline.pending) == 1
                        and h.ctrl.fault_input.timeline.pending[0][0] == 0)
    h.odom(400_000_000)
    assert h.answered(4)
    assert h.ctrl.core.faults.right is None


@pytest.mark.parametrize("harness", [dict(LINE, odom_timeout=0.3)], indirect=True)
def test_missing_odometry_in_lockstep_gives_an_error_status(harness):
    h = harness
    h.odom(100_000_000)
    assert h.answered(1)
    assert h.spin_until(lambda: len(h.status) >= 2, timeout=3.0)
    s = h.status[1]
    assert not s.ok and "no odometry" in s.message and s.fallback == ControllerStatus.FALLBACK_ZERO
    assert (s.commanded_left, s.commanded_right) == (0.0, 0.0)
    # no command: a lock-step command answers an odometry stamp (the plant times out by itself)
    assert len(h.cmds) == 1
    h.odom(200_000_000)  # odometry again: normal answers
    assert h.spin_until(lambda: len(h.cmds) >= 2)
    assert stamps(h.cmds) == [100_000_000, 200_000_000]
    # ... the very answers of a controller that never paused: the watchdog changed no state (the
    # previous command of the MPC's rate term, the network's transition, the warm start)
    core = TrackingController(h.ctrl.core.vessel, h.ctrl.core.config)
    core.set_path(h.ctrl.core.config.reference.fixed_path())
    expected = [core.compute(t, ODOM_STATE).thrust for t in (0.1, 0.2)]
    assert [(c.left, c.right) for c in h.cmds] == [tuple(e) for e in expected]


@pytest.mark.parametrize("harness", [dict(LINE, timing="realtime", control_rate=10.0, odom_timeout=0.5)],
                         indirect=True)
def test_realtime_mode_runs_on_sim_time_and_refuses_stale_odometry(harness):
    h = harness

    def clock(t_ns):
        h.clock_pub.publish(Clock(clock=Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)))

    clock(1_000_000_000)
    h.odom(1_000_000_000)
    assert h.spin_until(lambda: any(s.ok for s in h.status), timeout=5.0)
    # advance sim time by 0.1 s steps: roughly one command per 0.1 s of SIM time
    n0 = len(h.cmds)
    for k in range(1, 11):
        clock(1_000_000_000 + k * 100_000_000)
        h.spin_until(lambda: False, timeout=0.05)
    assert 5 <= len(h.cmds) - n0 <= 12
    # the odometry is now 1 s old in sim time (> odom_timeout): zero thrust and an error status
    assert not h.status[-1].ok and "stale odometry" in h.status[-1].message
    assert (h.cmds[-1].left, h.cmds[-1].right) == (0.0, 0.0)


@pytest.mark.parametrize("param, value", [
    ("mode", "pid"),
    ("mpc.horizon", 0),
    ("mpc.solver", "acados"),
    ("rbf.width", -1.0),
    ("rbf.feature_low", [0.0, 0.0]),
    ("reference.cruise_speed", 0.0),
    ("timing", "sometimes"),
])
def test_invalid_parameters_are_refused_at_start(ros_context, param, value):
    with pytest.raises((ParameterException, InvalidParameterValueException, ValueError)) as info:
        ControllerNode(context=ros_context, parameter_overrides=[Parameter(param, value=value)])
    assert param in str(info.value) or param.split(".")[-1] in str(info.value)


def test_closed_loop_with_the_plant_node_converges_and_holds_the_line_through_a_fault(ros_context):
    """plant_simulator + controller in one executor (lock-step), S3 shortened: start 5 m off the
    line, lambda = 0.5 on the right thruster published on /usv/fault once x >= 30 m."""
    plant = PlantSimulatorNode(context=ros_context, on_finished=lambda: None, parameter_overrides=[
        Parameter("initial_state", value=[0.0, 5.0, 0.0, 0.5, 0.0, 0.0]),
        Parameter("max_sim_time", value=70.0), Parameter("command_timeout", value=5.0)])
    ctrl = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter(k, value=v) for k, v in LINE.items()])
    peer = Node("closed_loop_peer", context=ros_context)
    odoms: list[Odometry] = []
    status: list[ControllerStatus] = []
    peer.create_subscription(Odometry, "/usv/odom", odoms.append, RELIABLE)
    peer.create_subscription(ControllerStatus, "/controller/status", status.append, RELIABLE)
    fault_pub = peer.create_publisher(FaultStatus, "/usv/fault", LATCHED)
    executor = SingleThreadedExecutor(context=ros_context)
    for n in (plant, ctrl, peer):
        executor.add_node(n)
    fault_at = None
    try:
        def step():
            nonlocal fault_at
            if fault_at is None and odoms and odoms[-1].pose.pose.position.x >= 30.0:
                msg = FaultStatus()
                msg.faults = [ThrusterFault(thruster=ThrusterFault.RIGHT, kind=ThrusterFault.PROPORTIONAL,
                                            effectiveness=0.5)]
                fault_pub.publish(msg)
                fault_at = time_to_ns(odoms[-1].header.stamp) * 1e-9
            return plant.finished
        assert spin_until(executor, step, timeout=120.0), f"plant at t = {plant.plant.time:.1f} s after 120 s wall"
    finally:
        executor.shutdown()
        for n in (plant, ctrl, peer):
            n.destroy_node()
    assert plant.timeouts == 0 and plant.rejected_commands == 0, (plant.timeouts, plant.rejected_commands)
    assert fault_at is not None and plant.plant.faults.right is not None
    assert ctrl.core.faults.right is not None  # the controller learnt it from /usv/fault
    # every odometry answered by the MPC (a "no odometry" watchdog status can appear when this
    # loaded test machine stalls the executor for > odom_timeout; it commands nothing)
    answers = [s for s in status if "no odometry" not in s.message]
    assert all(s.ok for s in answers), [s.message for s in answers if not s.ok][:3]
    t = np.array([time_to_ns(s.header.stamp) * 1e-9 for s in answers])
    ct = np.array([s.cross_track_error for s in answers])
    assert np.max(np.abs(ct[(t > 25.0) & (t < fault_at)])) < 0.3      # converged to the line
    assert np.max(np.abs(ct[t >= fault_at])) < 0.3                      # held it through the fault
    assert abs(plant.plant.state[1]) < 0.3


OUTPUTS = (("/usv/thrust_cmd", ThrusterCommand), ("/controller/status", ControllerStatus),
           ("/controller/prediction", Path))


@pytest.mark.parametrize("harness", [dict(LINE, wait_for_subscriber="second_listener")], indirect=True)
@pytest.mark.parametrize("last", range(len(OUTPUTS)), ids=[topic for topic, _ in OUTPUTS])
def test_wait_for_subscriber_holds_the_answers_until_that_node_hears_every_output(harness, last):
    """The scenario runner's guard: no command before the recorder hears the outputs (the plant
    keeps republishing the odometry meanwhile, so nothing is lost). Other subscribers (the
    harness's own, as the plant on /usv/thrust_cmd) do not stand in for it, nor does the node
    subscribing to all outputs but one (`last`)."""
    h = harness
    h.odom(100_000_000)
    h.spin_until(lambda: False, timeout=0.5)
    assert h.cmds == [] and h.status == []
    listener = Node("second_listener", context=h.peer.context)
    pubs = (h.ctrl._cmd_pub, h.ctrl._status_pub, h.ctrl._pred_pub)  # noqa: SLF001
    h.executor.add_node(listener)
    try:
        first = [k for k in range(len(OUTPUTS)) if k != last]
        for k in first:
            listener.create_subscription(OUTPUTS[k][1], OUTPUTS[k][0], lambda m: None, RELIABLE)
        assert h.spin_until(lambda: all(pubs[k].get_subscription_count() >= 2 for k in first))
        h.odom(100_000_000)  # a republication: still not answered
        h.spin_until(lambda: False, timeout=0.5)
        assert h.cmds == [] and h.status == []
        listener.create_subscription(OUTPUTS[last][1], OUTPUTS[last][0], lambda m: None, RELIABLE)
        assert h.spin_until(lambda: pubs[last].get_subscription_count() >= 2)
        h.odom(100_000_000)  # the next republication
        assert h.answered(1)
        assert stamps(h.cmds) == [100_000_000] and h.status[0].ok
    finally:
        h.executor.remove_node(listener)
        listener.destroy_node()


# --- reference switches announced ahead (/usv/reference_switch) ------------------------------------------
def _path(xs, y=0.0, stamp_ns=0, speed=None):
    """A path along y = const through xs; pose stamps at `speed` m/s (None: all zero = no timing)."""
    path = Path()
    path.header.frame_id = "map"
    path.header.stamp.sec, path.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
    for x in xs:
        ps = PoseStamped()
        ps.pose.position.x, ps.pose.position.y = float(x), float(y)
        if speed is not None:
            t_ns = int(round((x - xs[0]) / speed * 1e9))
            ps.header.stamp.sec, ps.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        path.poses.append(ps)
    return path


def _announce(h, switch_ns, reason="fault change"):
    from usv_interfaces.msg import ReferenceSwitch
    if not hasattr(h, "switch_pub"):
        h.switch_pub = h.peer.create_publisher(ReferenceSwitch, "/usv/reference_switch", RELIABLE)
        assert h.spin_until(lambda: h.switch_pub.get_subscription_count() > 0)
    msg = ReferenceSwitch(reason=reason)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(switch_ns), 1_000_000_000)
    h.switch_pub.publish(msg)
    assert h.spin_until(lambda: h.ctrl.switches.expects(switch_ns))


SWITCHING = {"reference.source": "path", "use_sim_time": True, "odom_timeout": 0.2, "switch_timeout": 0.6}


@pytest.mark.parametrize("harness", [SWITCHING], indirect=True)
def test_an_announced_switch_waits_for_its_path_and_takes_it_at_its_step(harness):
    h = harness
    h.path_pub.publish(_path(np.linspace(0.0, 40.0, 41)))
    assert h.spin_until(lambda: h.ctrl.core.has_path)
    for k in range(1, 4):
        h.odom(k * 100_000_000, (0.08 * k, 0.0, 0.0, 0.8, 0.0, 0.0))
        assert h.answered(k)
    _announce(h, 500_000_000)
    h.odom(400_000_000, (0.32, 0.0, 0.0, 0.8, 0.0, 0.0))      # before the switch: the old path
    assert h.answered(4) and h.ctrl.core.path_length() == pytest.approx(40.0)
    h.odom(500_000_000, (0.4, 0.0, 0.0, 0.8, 0.0, 0.0))       # at the switch: held, no answer
    assert not h.spin_until(lambda: len(h.cmds) > 4, timeout=0.4)
    h.path_pub.publish(_path(np.linspace(0.4, 20.4, 21), y=0.5, stamp_ns=500_000_000, speed=0.5))
    assert h.answered(5)                                      # answered once the path came
    assert stamps(h.cmds)[-1] == 500_000_000 and h.status[-1].ok
    assert h.ctrl.core.path_length() == pytest.approx(20.0)
    assert h.status[-1].cross_track_error == pytest.approx(-0.5)
    assert h.ctrl.core._reference.path.max_speed == pytest.approx(0.5)   # tracked no faster than planned


@pytest.mark.parametrize("harness", [SWITCHING], indirect=True)
def test_a_switch_whose_path_does_not_come_is_given_up_after_switch_timeout(harness):
    h = harness
    h.path_pub.publish(_path(np.linspace(0.0, 40.0, 41)))
    assert h.spin_until(lambda: h.ctrl.core.has_path)
    _announce(h, 200_000_000, "corridor exit")
    h.odom(100_000_000)
    assert h.answered(1)
    h.odom(200_000_000, (0.08, 0.0, 0.0, 0.8, 0.0, 0.0))
    assert not h.spin_until(lambda: len(h.cmds) > 1, timeout=0.3)
    assert h.answered(2)                                       # given up: the current path goes on
    assert stamps(h.cmds)[-1] == 200_000_000 and h.status[-1].ok
    assert h.ctrl.core.path_length() == pytest.approx(40.0) and h.ctrl.switches.waiting(10**12) is None


@pytest.mark.parametrize("harness", [SWITCHING], indirect=True)
def test_a_path_announced_for_a_later_step_waits_until_then(harness):
    h = harness
    h.path_pub.publish(_path(np.linspace(0.0, 40.0, 41)))
    assert h.spin_until(lambda: h.ctrl.core.has_path)
    _announce(h, 300_000_000)
    h.path_pub.publish(_path(np.linspace(0.0, 10.0, 11), stamp_ns=300_000_000))
    assert h.spin_until(lambda: not h.ctrl.switches.expects(300_000_000))
    h.odom(200_000_000)
    assert h.answered(1) and h.ctrl.core.path_length() == pytest.approx(40.0)
    h.odom(300_000_000, (0.08, 0.0, 0.0, 0.8, 0.0, 0.0))
    assert h.answered(2) and h.ctrl.core.path_length() == pytest.approx(10.0)


@pytest.mark.parametrize("harness", [{**LINE, "mode": "rbf_ftc", "wait_for_estimator": True,
                                      "estimator_timeout": 0.5, "odom_timeout": 0.2}], indirect=True)
def test_with_wait_for_estimator_an_odometry_waits_for_the_estimators_decision_on_it(harness):
    """The first odometry is answered at once; each later one only once /fault_estimator/status
    of its time has arrived, and a fault announced for that time (announce_delay 0) is applied at
    that step; a silent estimator delays an answer by about estimator_timeout."""
    from usv_interfaces.msg import FaultEstimatorStatus
    h = harness
    status_pub = h.peer.create_publisher(FaultEstimatorStatus, "/fault_estimator/status", RELIABLE)
    assert h.spin_until(lambda: status_pub.get_subscription_count() > 0)

    def decided(stamp_ns, faults=None):
        if faults is not None:
            fault = FaultStatus(faults=faults)
            fault.header.stamp.sec, fault.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
            h.fault_pub.publish(fault)
        status = FaultEstimatorStatus()
        status.header.stamp.sec, status.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        status_pub.publish(status)

    period = 100_000_000
    h.odom(period)
    assert h.answered(1)                                   # the first: nothing decided on it yet
    h.odom(2 * period)
    h.spin_until(lambda: False, timeout=0.2)
    assert len(h.cmds) == 1                                # held for the estimator
    decided(period)                                        # an older status does not release it
    h.spin_until(lambda: False, timeout=0.1)
    assert len(h.cmds) == 1
    left_half = [ThrusterFault(thruster=ThrusterFault.LEFT, kind=ThrusterFault.PROPORTIONAL, effectiveness=0.5)]
    decided(2 * period, left_half)                         # decided on this odometry: acts at this step
    assert h.answered(2) and stamps(h.cmds) == [period, 2 * period]
    assert h.ctrl.core.faults.left is not None and h.ctrl.core.faults.left.effectiveness == 0.5
    h.odom(3 * period)                                     # the estimator falls silent
    assert h.spin_until(lambda: len(h.cmds) == 3, timeout=5.0)
    assert stamps(h.cmds)[-1] == 3 * period
