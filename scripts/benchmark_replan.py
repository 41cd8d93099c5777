#!/usr/bin/env python3
"""Replanning latency: a fault known -> the new reference published, through the real nodes.

    python scripts/benchmark_replan.py [--scenario config/s6.yaml] [--runs 10] [--iterations 5000]

One process, one executor: the planner node (on the scenario's chart, published on /map), the
mission_manager node (the scenario's mission section, K = --iterations), and a peer that plays
the plant and the fault injector. After the first plan, each run announces a fault on
/usv/fault (activation = the odometry stamp just published, at a point of the first plan 50-110 m
along, at 0.8 m/s) and times from that publication to the arrival of the /usv/reference_path
stamped with the switch time (the manager's replan). The faults alternate, A B A B (A: left
proportional 0.25, B: right limiting 30 N), each run healthy again before the next (a clear is
itself a replan, not timed). Prints min / median / max per fault and overall, and the manager's
own latency (its status) and the planner's time. The machine's load is printed at the start.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

from usv_common import transport

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
transport.select_profile()  # loopback transports (unless the caller opted into the network)

ROOT = Path(__file__).resolve().parents[1]
FAULTS = {"A: left proportional 0.25": (0, 1, 0.25), "B: right limiting 30 N": (1, 2, 30.0)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "config" / "s6.yaml")
    ap.add_argument("--runs", type=int, default=10, help="runs per fault (default 10)")
    ap.add_argument("--iterations", type=int, default=5000, help="samples K of every plan")
    args = ap.parse_args(argv)

    import domain_coordinator
    import numpy as np
    import rclpy
    from nav_msgs.msg import Odometry, Path as PathMsg
    from rclpy.context import Context
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from usv_common.geometry import time_to_ns, yaw_to_quaternion
    from usv_common.map_msgs import map_to_grid
    from usv_common.qos import LATCHED, RELIABLE
    from usv_core.scenario_file import ScenarioFile
    from usv_core.scenario_plan import ScenarioPlanner
    from usv_interfaces.msg import FaultStatus, MissionStatus, ThrusterFault
    from usv_planner_pkg.mission_manager_node import MissionManagerNode
    from usv_planner_pkg.planner_node import PlannerNode

    spec = ScenarioFile.load(args.scenario)
    chart = ScenarioPlanner(spec).chart
    mission = {k: v for k, v in spec.section("mission_manager").items() if k != "use_sim_time"}
    mission.update(max_iterations=args.iterations, replan=True)
    x0 = [float(v) for v in spec.section("plant_simulator")["initial_state"]]
    print(f"benchmark_replan.py: {args.scenario.name}, K = {args.iterations}, {args.runs} runs per fault, "
          f"load average {os.getloadavg()[0]:.2f} (1 min) on {os.cpu_count()} CPUs", flush=True)

    with domain_coordinator.domain_id() as domain:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain)
        planner = PlannerNode(context=ctx, cli_args=["--ros-args", "-r", "/usv/reference_path:=/planner/path"],
                              parameter_overrides=[Parameter(k, value=v) for k, v in spec.section("planner").items()])
        manager = MissionManagerNode(context=ctx, parameter_overrides=[
            Parameter(k, value=list(v) if isinstance(v, (list, tuple)) else v) for k, v in mission.items()])
        peer = Node("benchmark_replan_peer", context=ctx)
        executor = MultiThreadedExecutor(num_threads=4, context=ctx)
        for n in (planner, manager, peer):
            executor.add_node(n)
        map_pub = peer.create_publisher(type(map_to_grid(chart)), "/map", LATCHED)
        odom_pub = peer.create_publisher(Odometry, "/usv/odom", RELIABLE)
        fault_pub = peer.create_publisher(FaultStatus, "/usv/fault", LATCHED)
        arrivals, statuses = [], []
        peer.create_subscription(PathMsg, "/usv/reference_path",
                                 lambda m: arrivals.append((time.perf_counter(), m)), LATCHED)
        peer.create_subscription(MissionStatus, "/mission_manager/status", statuses.append, RELIABLE)

        def spin_until(predicate, timeout):
            end = time.monotonic() + timeout
            while not predicate() and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)
            return predicate()

        def odom(t_ns, x, y, yaw, u):
            msg = Odometry()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), 1_000_000_000)
            msg.header.frame_id, msg.child_frame_id = "map", "base_link"
            msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
            msg.pose.pose.orientation = yaw_to_quaternion(float(yaw))
            msg.twist.twist.linear.x = float(u)
            odom_pub.publish(msg)

        def fault(t_ns, entry):
            msg = FaultStatus()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), 1_000_000_000)
            if entry is not None:
                thruster, kind, value = entry
                msg.faults = [ThrusterFault(thruster=thruster, kind=kind, effectiveness=value if kind == 1 else 0.0,
                                            max_thrust=value if kind == 2 else 0.0)]
            fault_pub.publish(msg)

        try:
            map_pub.publish(map_to_grid(chart))
            assert spin_until(lambda: planner._planning is not None, 120), "the planner got no /map"
            assert spin_until(lambda: odom_pub.get_subscription_count() > 0 and fault_pub.get_subscription_count() > 0, 30)
            fault(0, None)
            odom(0, x0[0], x0[1], x0[2], 0.0)
            assert spin_until(lambda: arrivals, 120), "no first plan"
            first = arrivals[-1][1]
            pts = np.array([(p.pose.position.x, p.pose.position.y) for p in first.poses])
            along = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))
            rng = np.random.default_rng(20261216)
            t_ns = 10_000_000_000
            times = {name: [] for name in FAULTS}
            own, planning = [], []
            for k in range(2 * args.runs):
                name = list(FAULTS)[k % 2]
                i = int(np.searchsorted(along, rng.uniform(50.0, 110.0)))
                yaw = float(np.arctan2(*(pts[i + 1] - pts[i])[::-1]))
                odom(t_ns, pts[i, 0], pts[i, 1], yaw, 0.8)                   # the odometry at the activation
                spin_until(lambda: False, 0.05)
                n = len(arrivals)
                t0 = time.perf_counter()
                fault(t_ns, FAULTS[name])                                   # the fault is known
                switch = t_ns + int(round(float(mission.get("replan_delay", 1.0)) * 1e9))
                assert spin_until(lambda: len(arrivals) > n and time_to_ns(arrivals[-1][1].header.stamp) == switch, 120), \
                    f"run {k}: no replanned reference ({statuses[-1].message if statuses else 'no status'})"
                times[name].append(arrivals[-1][0] - t0)
                spin_until(lambda: statuses and statuses[-1].switch_time == switch * 1e-9, 5)
                own.append(statuses[-1].latency)
                planning.append(statuses[-1].planning_time)
                print(f"  run {k + 1:2d} {name}: {times[name][-1]:.3f} s (planner {planning[-1]:.3f} s)", flush=True)
                t_ns += 20_000_000_000                                      # healthy again (a replan, not timed)
                odom(t_ns, pts[i, 0], pts[i, 1], yaw, 0.8)
                n = len(arrivals)
                fault(t_ns, None)
                spin_until(lambda: len(arrivals) > n, 120)
                t_ns += 20_000_000_000
        finally:
            executor.shutdown()
            for n in (planner, manager, peer):
                n.destroy_node()
            rclpy.try_shutdown(context=ctx)

    def line(label, values):
        return (f"{label:28s} n = {len(values):2d}  min {min(values):.3f}  median {statistics.median(values):.3f}  "
                f"max {max(values):.3f} s")
    print("fault announced -> new /usv/reference_path received (wall):")
    for name, values in times.items():
        print("  " + line(name, values))
    print("  " + line("all", [v for vs in times.values() for v in vs]))
    print("  " + line("manager's own latency", own))
    print("  " + line("planner's planning time", planning))
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
