"""Shared pieces of the reliability matrix: a module-scoped ROS context on its own
domain, a peer node that watches /rosout (the "logged rejection" of a case), bounded spins, and
the bad numbers every numeric field is fed.

The node under test is built once per module (or class) and shared by its cases, so a case must
leave it able to answer the next good input - which is exactly what every case asserts.
"""
from __future__ import annotations

import array
import math
import os
import warnings
from typing import Callable, Iterable

import numpy as np
import pytest
from nav_msgs.msg import OccupancyGrid
from rcl_interfaces.msg import Log
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from conftest import free_domain, spin_until  # noqa: F401 - spin_until is re-exported to the matrices
from usv_common.map_msgs import map_to_grid
from usv_core.maps.occupancy import OccupancyMap
from usv_core.vessel import load_vessel_config
from usv_interfaces.msg import FaultStatus, ThrusterFault

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

#: The bad values of a numeric field: NaN, both infinities, and a huge finite number.
BAD_NUMBERS = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf, "huge": 1e300}
THRUSTERS = load_vessel_config().thrusters
HEALTHY_MAX_THRUST = THRUSTERS.max_thrust  # N
PERIOD_NS = 100_000_000  # the lock-step period of the plant and the controller


def set_field(obj, dotted: str, value) -> None:
    """Set the (nested) attribute `dotted` ("a.b.c") of `obj` to `value`."""
    *path, last = dotted.split(".")
    for part in path:
        obj = getattr(obj, part)
    setattr(obj, last, value)


# --- /usv/fault cases, shared by every node that subscribes to it (plant, controller) ------------
def fault(thruster=ThrusterFault.RIGHT, kind=ThrusterFault.PROPORTIONAL, effectiveness=0.5, max_thrust=0.0):
    return ThrusterFault(thruster=thruster, kind=kind, effectiveness=effectiveness, max_thrust=max_thrust)


GOOD_FAULT = [fault(ThrusterFault.LEFT, ThrusterFault.LIMITING, max_thrust=60.0)]

FAULT_CASES = [
    ("thruster=7", [fault(thruster=7)], "unknown thruster"),
    ("kind=9", [fault(kind=9)], "unknown fault kind"),
    ("thruster-twice", [fault(effectiveness=0.5), fault(effectiveness=0.8)], "listed twice"),
] + [(f"effectiveness={n}", [fault(effectiveness=v)], "effectiveness") for n, v in BAD_NUMBERS.items()] + [
    ("effectiveness=-0.1", [fault(effectiveness=-0.1)], "effectiveness"),
] + [(f"max_thrust={n}", [fault(kind=ThrusterFault.LIMITING, max_thrust=v)], "max_thrust")
     for n, v in BAD_NUMBERS.items()] + [
    ("max_thrust=healthy-maximum", [fault(kind=ThrusterFault.LIMITING, max_thrust=HEALTHY_MAX_THRUST)], "max_thrust"),
]


def publish_faults(h, faults):
    """Publish a FaultStatus holding `faults` on the harness's /usv/fault publisher."""
    msg = FaultStatus()
    msg.faults = list(faults)
    h.fault_pub.publish(msg)


# --- /map cases, shared by every node that subscribes to it (plant, planner) ---------------------
def good_grid(frame="map") -> OccupancyGrid:
    occ = np.zeros((60, 80), dtype=bool)
    occ[:, 70:] = True                       # a wall at x >= 70 m (1 m cells)
    grid = map_to_grid(OccupancyMap(occ, 1.0, frame_id=frame))
    return grid


def mutated(**changes) -> OccupancyGrid:
    grid = good_grid()
    for field, value in changes.items():
        set_field(grid, field, value)
    return grid


def _zero_size():
    grid = good_grid()
    grid.info.width = grid.info.height = 0
    grid.data = array.array("b")
    return grid


#: (case, grid, text of the refusal) of a /map every subscriber refuses (plant, planner).
MAP_CASES = [
    ("zero-size", _zero_size(), "0 cells"),
    ("data-shorter-than-width-x-height", mutated(**{"info.width": 81}), "width x height"),
    ("resolution=0", mutated(**{"info.resolution": 0.0}), "resolution"),
    ("resolution=-1", mutated(**{"info.resolution": -1.0}), "resolution"),
] + [(f"resolution={n}", mutated(**{"info.resolution": v}), "resolution") for n, v in BAD_NUMBERS.items()] + [
    (f"origin.position.{a}={n}", mutated(**{f"info.origin.position.{a}": v}), "origin")
    for a in ("x", "y") for n, v in BAD_NUMBERS.items()] + [
    (f"origin.orientation.z={n}", mutated(**{"info.origin.orientation.z": v}), "orientation")
    for n, v in BAD_NUMBERS.items()]


WARN = Log.WARN  # 30: rclpy's logger levels as published on /rosout
ROSOUT_QOS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


@pytest.fixture(scope="module")
def module_context():
    """An rclpy Context on a ROS_DOMAIN_ID no other test process holds, for one module - and on
    which nothing else talks: domain_coordinator hands out the lowest free id, so an id comes back
    as soon as a test releases it, and a process that outlived its test (or a participant still
    being torn down) would be heard; such a domain is kept held and the next one taken."""
    import contextlib

    import rclpy
    from rclpy.context import Context
    with contextlib.ExitStack() as held:
        for _ in range(10):
            did = held.enter_context(free_domain())
            ctx = Context()
            rclpy.init(context=ctx, domain_id=did)
            others = _other_nodes(ctx)
            if not others:
                break
            print(f"ROS_DOMAIN_ID {did} is not quiet ({others[:5]}); taking another")
            rclpy.try_shutdown(context=ctx)
        else:
            raise RuntimeError("no quiet ROS_DOMAIN_ID found")
        yield ctx
        rclpy.try_shutdown(context=ctx)


def _other_nodes(ctx, listen: float = 0.5) -> list[str]:
    """Nodes of other participants seen on ctx's domain within `listen` s."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    probe = Node("quiet_domain_probe", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(probe)
    try:
        spin_until(executor, lambda: False, listen)
        return [n for n in probe.get_node_names() if n != "quiet_domain_probe"]
    finally:
        executor.shutdown()
        probe.destroy_node()


class Peer:
    """A test node `name` beside the node under test (built first, in its context): both spin in
    one `executor_factory(context=...)` executor; the peer records /rosout; `close()` tears both
    down."""

    def __init__(self, under_test, name: str, executor_factory: Callable = SingleThreadedExecutor):
        self.under_test = under_test
        self.node = Node(name, context=under_test.context)
        self.executor = executor_factory(context=under_test.context)
        self.executor.add_node(under_test)
        self.executor.add_node(self.node)
        self.watched = under_test.get_name()  # the node under test's name on /rosout
        self.logs: list[Log] = []
        self.node.create_subscription(Log, "/rosout", self.logs.append, ROSOUT_QOS)

    def close(self) -> None:
        """Shut the executor down, then destroy the node under test and the peer."""
        self.executor.shutdown()
        self.under_test.destroy_node()
        self.node.destroy_node()

    def spin_until(self, predicate, timeout: float = 10.0) -> bool:
        return spin_until(self.executor, predicate, timeout)

    def settle(self, seconds: float) -> None:
        """Spin for `seconds` (bounded), to show that nothing (more) arrives."""
        spin_until(self.executor, lambda: False, seconds)

    def mark(self) -> int:
        """Index of the next log line: pass it to `rejections` to see only what comes after."""
        return len(self.logs)

    def rejections(self, since: int, level: int = WARN) -> list[str]:
        """Messages at `level` or above that the node under test logged since `since`."""
        return [m.msg for m in self.logs[since:] if m.name == self.watched and m.level >= level]

    def wait_rejection(self, since: int, *texts: str, timeout: float = 10.0, level: int = WARN) -> str:
        """The first warning/error of the watched node since `since` containing every text."""
        def found():
            return next((m for m in self.rejections(since, level) if all(t in m for t in texts)), None)
        assert self.spin_until(lambda: found() is not None, timeout), (
            f"{self.watched} logged no rejection containing {texts}; it logged: {self.rejections(since, 0)}")
        return found()

    def publish_until_rejection(self, publish: Callable[[], None], *texts: str, timeout: float = 10.0) -> str:
        """`publish()` a bad message and return the watched node's rejection containing every text.

        Once in a few thousand cases a message published in this process (or the node's /rosout
        line about it) does not arrive within `timeout` although the node took the next one at
        once. If the node logged no warning or error at all in that time, the message is published
        once more, with a warning in the test report; a node that warned of something else fails."""
        since = self.mark()
        publish()
        def found():
            return next((m for m in self.rejections(since) if all(t in m for t in texts)), None)
        if not self.spin_until(lambda: found() is not None, timeout) and not self.rejections(since):
            warnings.warn(f"{self.watched} logged no warning within {timeout:g} s of a bad message; published again")
            publish()
            self.spin_until(lambda: found() is not None, timeout)
        assert found() is not None, (
            f"{self.watched} logged no rejection containing {texts}; it logged: {self.rejections(since, 0)}")
        return found()

    def call(self, client, request, timeout: float = 30.0):
        assert client.wait_for_service(timeout_sec=10.0), f"{client.srv_name} not available"
        future = client.call_async(request)
        assert self.spin_until(future.done, timeout), f"{client.srv_name}: no answer within {timeout} s"
        return future.result()


def ids(cases: Iterable) -> list[str]:
    """pytest ids of (name, ...) case tuples."""
    return [c[0] for c in cases]
