"""Bad-input matrix of the plant_simulator: /usv/thrust_cmd, /usv/fault and /map.

Lock-step: a command with a non-finite thrust is rejected with a warning and the period is
integrated with zero thrust (the plant never stalls); a huge finite thrust is saturated like any
other; a command with another stamp than t_k is ignored (stale, no step). A refused /usv/fault
keeps the previous faults; a refused /map keeps the previous map (or none). After each case
the next good command advances the plant by exactly one period with the thrust it asked for.
"""
from __future__ import annotations

import math

import pytest
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.parameter import Parameter

from reliability_harness import (BAD_NUMBERS, FAULT_CASES, GOOD_FAULT, MAP_CASES, PERIOD_NS,  # noqa: F401
                                 THRUSTERS, Peer, fault, good_grid, ids, module_context, publish_faults)
from usv_common.geometry import time_to_ns
from usv_common.qos import LATCHED, RELIABLE
from usv_interfaces.msg import FaultStatus, ThrusterCommand, ThrusterFault
from usv_sim_pkg.plant_simulator_node import PlantSimulatorNode


class PlantHarness(Peer):
    def __init__(self, ctx):
        self.plant = PlantSimulatorNode(context=ctx, on_finished=lambda: None, parameter_overrides=[
            Parameter("command_timeout", value=60.0), Parameter("disturbance_enabled", value=False),
            Parameter("initial_state", value=[20.0, 20.0, 0.0, 0.5, 0.0, 0.0])])
        super().__init__(self.plant, "plant_matrix_peer")
        node = self.node
        self.odom: list[Odometry] = []
        self.actual: list[ThrusterCommand] = []
        node.create_subscription(Odometry, "/usv/odom", self.odom.append, RELIABLE)
        node.create_subscription(ThrusterCommand, "/usv/thrust_actual", self.actual.append, RELIABLE)
        self.cmd_pub = node.create_publisher(ThrusterCommand, "/usv/thrust_cmd", RELIABLE)
        self.fault_pub = node.create_publisher(FaultStatus, "/usv/fault", LATCHED)
        self.map_pub = node.create_publisher(OccupancyGrid, "/map", LATCHED)
        assert self.spin_until(lambda: self.cmd_pub.get_subscription_count() > 0 and self.odom
                               and self.fault_pub.get_subscription_count() > 0
                               and self.map_pub.get_subscription_count() > 0
                               and node.count_publishers("/rosout") > 0)

    def command(self, left, right, stamp_ns=None):
        msg = ThrusterCommand()
        stamp = self.plant.plant.time_ns if stamp_ns is None else stamp_ns
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.left, msg.right = float(left), float(right)
        self.cmd_pub.publish(msg)

    def step(self, left, right) -> ThrusterCommand:
        """Send the command for t_k; the delivered thrust of that period (exactly one step)."""
        steps, t0, n = self.plant.steps, self.plant.plant.time_ns, len(self.actual)
        self.command(left, right)
        assert self.spin_until(lambda: len(self.actual) > n and self.odom
                               and time_to_ns(self.odom[-1].header.stamp) == t0 + PERIOD_NS)
        assert self.plant.steps == steps + 1 and self.plant.plant.time_ns == t0 + PERIOD_NS
        assert time_to_ns(self.actual[-1].header.stamp) == t0
        return self.actual[-1]

    def assert_good_step(self):
        actual = self.step(30.0, 20.0)
        assert (actual.left, actual.right) == (30.0, 20.0) or self.plant.plant.faults.faults
        assert all(math.isfinite(v) for v in self.plant.plant.state)


@pytest.fixture(scope="module")
def plant(module_context):
    h = PlantHarness(module_context)
    h.assert_good_step()
    yield h
    h.close()


# --- /usv/thrust_cmd ------------------------------------------------------------------------------------
CMD_CASES = [(f"{side}={name}", side, value) for side in ("left", "right") for name, value in BAD_NUMBERS.items()]


@pytest.mark.parametrize("case, side, value", CMD_CASES, ids=ids(CMD_CASES))
def test_message_thrust_cmd_bad_number(plant, case, side, value):
    rejected = plant.plant.rejected_commands
    since = plant.mark()
    cmd = {"left": 30.0, "right": 20.0, side: value}
    actual = plant.step(cmd["left"], cmd["right"])
    if math.isfinite(value):  # huge: saturated to the healthy maximum like any large command
        expected = {"left": 30.0, "right": 20.0, side: THRUSTERS.max_thrust}
        assert (actual.left, actual.right) == (expected["left"], expected["right"])
        assert plant.plant.rejected_commands == rejected
    else:
        assert (actual.left, actual.right) == (0.0, 0.0)
        assert plant.plant.rejected_commands == rejected + 1
        plant.wait_rejection(since, "rejected", "must be finite", "zero thrust")
    plant.assert_good_step()


@pytest.mark.parametrize("case, offset", [("stamp=previous", -1), ("stamp=future", 3), ("stamp=now+1ns", None)],
                         ids=["stamp=previous", "stamp=future", "stamp=now+1ns"])
def test_message_thrust_cmd_other_stamp_is_ignored(plant, case, offset):
    t0, steps = plant.plant.plant.time_ns, plant.plant.steps
    plant.command(90.0, 90.0, stamp_ns=t0 + 1 if offset is None else t0 + offset * PERIOD_NS)
    plant.settle(0.3)
    assert plant.plant.steps == steps and plant.plant.plant.time_ns == t0
    plant.assert_good_step()


def test_message_thrust_cmd_huge_negative_is_saturated(plant):
    actual = plant.step(-1e300, -1e300)
    assert (actual.left, actual.right) == (THRUSTERS.min_thrust, THRUSTERS.min_thrust)
    plant.assert_good_step()


# --- /usv/fault -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("case, faults, text", FAULT_CASES, ids=ids(FAULT_CASES))
def test_message_fault_refused_keeps_the_previous_faults(plant, case, faults, text):
    current = lambda: plant.plant.fault_input.timeline.state_at(plant.plant.plant.time_ns)  # noqa: E731 - the next period's
    publish_faults(plant, GOOD_FAULT)
    assert plant.spin_until(lambda: current().left is not None and current().left.max_thrust == 60.0)
    before = current()
    plant.publish_until_rejection(lambda: publish_faults(plant, faults), "/usv/fault rejected", text)
    assert current() == before
    actual = plant.step(90.0, 90.0)      # the previous faults are still applied
    assert (actual.left, actual.right) == (60.0, 90.0)
    publish_faults(plant, [])            # the next good message is applied
    assert plant.spin_until(lambda: not current().faults)
    plant.assert_good_step()


def test_message_fault_unused_field_is_ignored(plant):
    current = lambda: plant.plant.fault_input.timeline.state_at(plant.plant.plant.time_ns)  # noqa: E731 - the next period's
    publish_faults(plant, [fault(kind=ThrusterFault.LIMITING, max_thrust=40.0, effectiveness=math.nan),
                           fault(ThrusterFault.LEFT, effectiveness=0.5, max_thrust=math.inf)])
    assert plant.spin_until(lambda: current().right is not None and current().left is not None)
    actual = plant.step(80.0, 80.0)
    assert (actual.left, actual.right) == (40.0, 40.0)
    publish_faults(plant, [])
    assert plant.spin_until(lambda: not current().faults)


# --- /map -----------------------------------------------------------------------------------------------------
def publish_map(h, grid):
    h.map_pub.publish(grid)


def set_good_map(h):
    h.plant.plant.set_map(None)
    publish_map(h, good_grid())
    assert h.spin_until(lambda: h.plant.plant.occupancy is not None)


@pytest.mark.parametrize("case, grid, text", MAP_CASES + [("frame=odom", good_grid("odom"), "frame 'odom'")],
                         ids=ids(MAP_CASES) + ["frame=odom"])
def test_message_map_refused_keeps_the_previous_map(plant, case, grid, text):
    set_good_map(plant)
    before = plant.plant.plant.occupancy
    plant.publish_until_rejection(lambda: publish_map(plant, grid), text)
    assert plant.plant.plant.occupancy is before
    plant.assert_good_step()               # the plant keeps stepping, collision-checked on the old map
    publish_map(plant, good_grid())        # and takes the next good map
    assert plant.spin_until(lambda: plant.plant.plant.occupancy is not before)
