"""Bad-input matrix of the fault_injector: /inject_fault requests and /usv/odom.

A refused request gets its InjectFault code with a message naming the field; nothing new is
published on the latched /usv/fault and the active faults are unchanged; the next good request
is applied and published. A refused odometry sample (non-finite, implausible, another frame) is
logged and does not advance the travelled distance or fire a trigger; the next good sample does.
"""
from __future__ import annotations

import math

import pytest
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter

from reliability_harness import BAD_NUMBERS, HEALTHY_MAX_THRUST, Peer, fault, ids, module_context  # noqa: F401
from usv_common.qos import LATCHED, RELIABLE
from usv_interfaces.msg import FaultStatus, ThrusterFault
from usv_interfaces.srv import InjectFault
from usv_sim_pkg.fault_injector_node import FaultInjectorNode

R = InjectFault.Response
F = ThrusterFault
SCHEDULE = ["right proportional 0.5 x>=75", "left limiting 40 distance>=500"]


class InjectorHarness(Peer):
    def __init__(self, ctx):
        self.injector = FaultInjectorNode(context=ctx, parameter_overrides=[
            Parameter("schedule", Parameter.Type.STRING_ARRAY, SCHEDULE)])
        super().__init__(self.injector, "fault_injector_matrix_peer")
        node = self.node
        self.status: list[FaultStatus] = []
        node.create_subscription(FaultStatus, "/usv/fault", self.status.append, LATCHED)
        self.odom_pub = node.create_publisher(Odometry, "/usv/odom", RELIABLE)
        self.client = node.create_client(InjectFault, "/inject_fault")
        self.x, self.t = 0.0, 0
        assert self.spin_until(lambda: self.status and self.odom_pub.get_subscription_count() > 0
                               and node.count_publishers("/rosout") > 0 and self.client.service_is_ready())

    def inject(self, f=None, clear_all=False) -> InjectFault.Response:
        return self.call(self.client, InjectFault.Request(fault=f or F(), clear_all=clear_all))

    def odometry(self, x=None, y=0.0, frame="map") -> Odometry:
        self.t += 1
        msg = Odometry()
        msg.header.stamp.sec, msg.header.frame_id = self.t, frame
        msg.pose.pose.position.x = self.x if x is None else x
        msg.pose.pose.position.y = y
        msg.pose.pose.orientation.w = 1.0
        return msg

    def good_sample(self) -> None:
        """One odometry 1 m further along x: the travelled distance grows by exactly 1 m."""
        before = self.injector.injector.distance
        self.x += 1.0
        self.odom_pub.publish(self.odometry())
        assert self.spin_until(lambda: self.injector.injector.distance == before + (1.0 if self.x > 1.0 else 0.0)
                               and self.injector.injector._last_xy == (self.x, 0.0))  # noqa: SLF001


@pytest.fixture(scope="module")
def injector(module_context):
    h = InjectorHarness(module_context)
    h.good_sample()
    yield h
    h.close()


# --- /inject_fault -----------------------------------------------------------------------------------------
REQUEST_CASES = [
    ("thruster=7", fault(thruster=7), R.INVALID_THRUSTER, "unknown thruster"),
    ("thruster=255-clear", fault(thruster=255, kind=F.NONE), R.INVALID_THRUSTER, "unknown thruster"),
    ("kind=9", fault(kind=9), R.INVALID_KIND, "unknown fault kind"),
    *[(f"effectiveness={n}", fault(effectiveness=v), R.INVALID_EFFECTIVENESS, "effectiveness")
      for n, v in BAD_NUMBERS.items()],
    ("effectiveness=-0.1", fault(effectiveness=-0.1), R.INVALID_EFFECTIVENESS, "effectiveness"),
    ("effectiveness=1.01", fault(effectiveness=1.01), R.INVALID_EFFECTIVENESS, "effectiveness"),
    *[(f"max_thrust={n}", fault(kind=F.LIMITING, max_thrust=v), R.INVALID_MAX_THRUST, "max_thrust")
      for n, v in BAD_NUMBERS.items()],
    ("max_thrust=0", fault(kind=F.LIMITING, max_thrust=0.0), R.INVALID_MAX_THRUST, "max_thrust"),
    ("max_thrust=healthy-maximum", fault(kind=F.LIMITING, max_thrust=HEALTHY_MAX_THRUST), R.INVALID_MAX_THRUST,
     "max_thrust"),
]


@pytest.mark.parametrize("case, f, code, text", REQUEST_CASES, ids=ids(REQUEST_CASES))
def test_service_inject_fault_refused(injector, case, f, code, text):
    assert injector.inject(fault(ThrusterFault.LEFT, F.LIMITING, max_thrust=60.0)).error_code == R.SUCCESS
    assert injector.spin_until(lambda: injector.status[-1].faults and injector.status[-1].faults[0].max_thrust == 60.0)
    state, published = injector.injector.injector.state, len(injector.status)
    since = injector.mark()
    resp = injector.inject(f)
    assert resp.error_code == code and text in resp.error_msg, (resp.error_code, resp.error_msg)
    injector.wait_rejection(since, "/inject_fault refused", text)
    injector.settle(0.1)
    assert injector.injector.injector.state == state and len(injector.status) == published
    assert injector.inject(clear_all=True).error_code == R.SUCCESS          # the next good request
    assert injector.spin_until(lambda: len(injector.status) == published + 1 and not injector.status[-1].faults)


@pytest.mark.parametrize("case, f", [
    ("limiting-with-effectiveness=nan", fault(kind=F.LIMITING, max_thrust=45.0, effectiveness=math.nan)),
    ("proportional-with-max_thrust=inf", fault(effectiveness=0.25, max_thrust=math.inf)),
    ("clear_all-with-a-bad-fault", None),
], ids=lambda c: c if isinstance(c, str) else "")
def test_service_inject_fault_unused_fields_are_ignored(injector, case, f):
    published = len(injector.status)
    if f is None:
        assert injector.inject(fault(effectiveness=0.5)).error_code == R.SUCCESS
        resp = injector.inject(fault(thruster=9, kind=7, effectiveness=math.nan), clear_all=True)
        assert resp.error_code == R.SUCCESS and not injector.injector.injector.state.faults
    else:
        resp = injector.inject(f)
        assert resp.error_code == R.SUCCESS, resp.error_msg
        active = injector.injector.injector.state.right
        assert active is not None and active.kind == f.kind
    assert injector.spin_until(lambda: len(injector.status) > published)
    assert injector.inject(clear_all=True).error_code == R.SUCCESS


# --- /usv/odom ------------------------------------------------------------------------------------------------
ODOM_CASES = [
    *[(f"pose.position.{axis}={n}", {axis: v}, "finite" if not math.isfinite(v) else "implausible")
      for axis in ("x", "y") for n, v in BAD_NUMBERS.items()],
    ("frame=odom", {"frame": "odom"}, "frame 'odom'"),
]


@pytest.mark.parametrize("case, change, text", ODOM_CASES, ids=ids(ODOM_CASES))
def test_message_odometry_refused(injector, case, change, text):
    distance, fired = injector.injector.injector.distance, list(injector.injector.injector.fired)
    since = injector.mark()
    injector.odom_pub.publish(injector.odometry(x=change.get("x"), y=change.get("y", 0.0),
                                                frame=change.get("frame", "map")))
    injector.wait_rejection(since, "_on_odom", text)
    assert injector.injector.injector.distance == distance and injector.injector.injector.fired == fired
    injector.good_sample()


@pytest.mark.parametrize("case, mutate", [
    ("orientation=nan", lambda m: setattr(m.pose.pose.orientation, "z", math.nan)),
    ("twist=nan", lambda m: setattr(m.twist.twist.linear, "x", math.nan)),
    ("stamp-older", lambda m: setattr(m.header.stamp, "sec", 0)),
], ids=lambda c: c if isinstance(c, str) else "")
def test_message_odometry_unused_fields_are_ignored(injector, case, mutate):
    before = injector.injector.injector.distance
    injector.x += 1.0
    msg = injector.odometry()
    mutate(msg)
    injector.odom_pub.publish(msg)
    assert injector.spin_until(lambda: injector.injector.injector.distance == before + 1.0)


def test_message_odometry_position_trigger_fires_once_after_the_bad_samples(injector):
    """The last case: the schedule's x >= 75 m entry fires at the first good sample there."""
    published = len(injector.status)
    injector.x = 74.0
    injector.odom_pub.publish(injector.odometry())
    assert injector.spin_until(lambda: injector.injector.injector._last_xy == (74.0, 0.0))  # noqa: SLF001
    assert len(injector.status) == published
    injector.good_sample()      # x = 75
    assert injector.spin_until(lambda: len(injector.status) == published + 1)
    right = injector.status[-1].faults
    assert [(f.thruster, f.kind, f.effectiveness) for f in right] == [(F.RIGHT, F.PROPORTIONAL, 0.5)]
    assert injector.injector.injector.fired == [True, False]
