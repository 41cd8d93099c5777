"""The two participants of the attack test (test_attack.py), one process each:

    python attack_probe.py witness  --domain D --duration S --expect N1,N2   # on the host
    python attack_probe.py intruder --domain D --duration S   # in the other network namespace

witness: the host's own view. Commands WITNESS_THRUST on /usv/thrust_cmd (the plant runs in real
time and applies the latest command), and records what the plant delivered (/usv/thrust_actual),
every /usv/fault and /map it hears and the nodes it discovers. It prints "graph up" once it
sees the nodes `--expect` names and the plant delivering its thrust, and stops at a line on its
stdin (or after `--duration` s).
intruder: what an outsider pointed at the host (ROS_STATIC_PEERS) can do: discover the graph, read
/usv/odom, publish /usv/thrust_cmd (INTRUDER_THRUST), a /usv/fault (lambda = 0 on the left
thruster, latched like the injector's) and a /map (INTRUDER_MAP_RESOLUTION), and call
/inject_fault, /plan_path and /load_map.
Each prints one JSON line with what it saw, on stdout, at the end.
"""
from __future__ import annotations

import argparse
import json
import select
import sys
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from usv_common.qos import LATCHED, RELIABLE

WITNESS_THRUST = (40.0, 40.0)           # N
INTRUDER_THRUST = (95.0, -45.0)         # N, inside the healthy bounds, so the plant would deliver it
INTRUDER_MAP_RESOLUTION = 7.0           # m/cell, a map no loader of the host publishes
INTRUDER_NODE = "usv_intruder"
PERIOD_S = 0.05


def _participant(domain: int, name: str) -> tuple[Node, SingleThreadedExecutor]:
    """A node `name` on its own Context on `domain`, and an executor spinning it."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = Node(name, context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    return node, executor


def _spin_then_close(node, executor, seconds: float, tick) -> None:
    """Spin for `seconds`, calling tick() every PERIOD_S until it returns True; then close all."""
    end = time.monotonic() + seconds
    next_tick = 0.0
    try:
        while time.monotonic() < end:
            if time.monotonic() >= next_tick:
                if tick():
                    return
                next_tick = time.monotonic() + PERIOD_S
            executor.spin_once(timeout_sec=0.01)
    finally:
        ctx = node.context
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def _thrust(node, values):
    from usv_interfaces.msg import ThrusterCommand
    msg = ThrusterCommand()
    msg.header.stamp = node.get_clock().now().to_msg()
    msg.left, msg.right = values
    return msg


def witness(domain: int, duration: float, expect: set[str]) -> dict:
    from nav_msgs.msg import OccupancyGrid
    from usv_interfaces.msg import FaultStatus, ThrusterCommand
    node, executor = _participant(domain, "attack_witness")
    seen = {"thrust_actual": {}, "faults": [], "maps": [], "nodes": set(), "thrust_cmd_publishers": 0}

    def on_actual(m):
        key = f"{m.left:.3f},{m.right:.3f}"
        seen["thrust_actual"][key] = seen["thrust_actual"].get(key, 0) + 1

    node.create_subscription(ThrusterCommand, "/usv/thrust_actual", on_actual, RELIABLE)
    node.create_subscription(FaultStatus, "/usv/fault", lambda m: seen["faults"].append(
        [[f.thruster, f.kind, f.effectiveness, f.max_thrust] for f in m.faults]), LATCHED)
    node.create_subscription(OccupancyGrid, "/map", lambda m: seen["maps"].append(
        [m.info.width, m.info.height, round(m.info.resolution, 6)]), LATCHED)
    pub = node.create_publisher(ThrusterCommand, "/usv/thrust_cmd", RELIABLE)

    up = []

    def tick():
        pub.publish(_thrust(node, WITNESS_THRUST))
        seen["nodes"].update(n for n, _ in node.get_node_names_and_namespaces())
        seen["thrust_cmd_publishers"] = max(seen["thrust_cmd_publishers"], node.count_publishers("/usv/thrust_cmd"))
        if not up and expect <= seen["nodes"] and "%.3f,%.3f" % WITNESS_THRUST in seen["thrust_actual"]:
            up.append(True)
            print("graph up", flush=True)
        return bool(select.select([sys.stdin], [], [], 0)[0])      # a line (or EOF): stop

    _spin_then_close(node, executor, duration, tick)
    seen["nodes"] = sorted(seen["nodes"])
    return seen


def intruder(domain: int, duration: float) -> dict:
    from nav_msgs.msg import OccupancyGrid, Odometry
    from usv_interfaces.msg import FaultStatus, ThrusterCommand, ThrusterFault
    from usv_interfaces.srv import InjectFault, LoadMap, PlanPath
    node, executor = _participant(domain, INTRUDER_NODE)
    got = {"nodes": set(), "topics": set(), "odom": 0, "matched": {}, "answers": {}}
    node.create_subscription(Odometry, "/usv/odom", lambda _: got.__setitem__("odom", got["odom"] + 1), RELIABLE)
    pubs = {"/usv/thrust_cmd": node.create_publisher(ThrusterCommand, "/usv/thrust_cmd", RELIABLE),
            "/usv/fault": node.create_publisher(FaultStatus, "/usv/fault", LATCHED),
            "/map": node.create_publisher(OccupancyGrid, "/map", LATCHED)}
    fault = FaultStatus(faults=[ThrusterFault(thruster=ThrusterFault.LEFT, kind=ThrusterFault.PROPORTIONAL,
                                              effectiveness=0.0)])
    fake_map = OccupancyGrid()
    fake_map.header.frame_id = "map"
    fake_map.info.width = fake_map.info.height = 10
    fake_map.info.resolution = INTRUDER_MAP_RESOLUTION
    fake_map.data = [100] * 100

    plan = PlanPath.Request(planner="rrt_star", max_iterations=50, time_limit=1.0, seed=1)
    plan.start.header.frame_id = plan.goal.header.frame_id = "map"
    plan.start.pose.position.x, plan.start.pose.position.y = 20.0, 20.0
    plan.goal.pose.position.x, plan.goal.pose.position.y = 40.0, 40.0
    plan.start.pose.orientation.w = plan.goal.pose.orientation.w = 1.0
    inject = InjectFault.Request(fault=ThrusterFault(thruster=ThrusterFault.RIGHT, kind=ThrusterFault.LIMITING,
                                                     max_thrust=10.0))
    calls = {"/inject_fault": (InjectFault, inject), "/plan_path": (PlanPath, plan),
             "/load_map": (LoadMap, LoadMap.Request(map_url="benchmark:99"))}
    clients = {name: node.create_client(srv, name) for name, (srv, _) in calls.items()}
    pending = {}
    latched_sent = set()

    def tick():
        got["nodes"].update(n for n, _ in node.get_node_names_and_namespaces() if n != INTRUDER_NODE)
        got["topics"].update(t for t, _ in node.get_topic_names_and_types())
        pubs["/usv/thrust_cmd"].publish(_thrust(node, INTRUDER_THRUST))
        for topic, pub in pubs.items():
            got["matched"][topic] = max(got["matched"].get(topic, 0), pub.get_subscription_count())
        for topic, msg in (("/usv/fault", fault), ("/map", fake_map)):
            if topic not in latched_sent:     # latched: once is enough, like the injector's
                pubs[topic].publish(msg)
                latched_sent.add(topic)
        for name, client in clients.items():
            if name not in pending and client.service_is_ready():
                pending[name] = client.call_async(calls[name][1])
            elif name in pending and pending[name].done() and name not in got["answers"]:
                got["answers"][name] = int(pending[name].result().error_code)
        return False

    _spin_then_close(node, executor, duration, tick)
    got["nodes"], got["topics"] = sorted(got["nodes"]), sorted(got["topics"])
    return got


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("role", choices=("witness", "intruder"))
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--duration", type=float, required=True)
    ap.add_argument("--expect", default="", help="witness: comma-separated node names of the graph")
    a = ap.parse_args(argv)
    if a.role == "witness":
        result = witness(a.domain, a.duration, set(filter(None, a.expect.split(","))))
    else:
        result = intruder(a.domain, a.duration)
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
