#!/usr/bin/env python3
"""Benchmark: simulated seconds per wall second of a lock-step plant_simulator run with a minimal
responder (a node that answers every /usv/odom with a constant /usv/thrust_cmd of the same stamp).

Two set-ups, both through ROS 2 (DDS, own ROS_DOMAIN_ID, discovery on localhost):
  inprocess  plant_simulator and the responder in one process, one SingleThreadedExecutor;
  processes  plant_simulator started with `ros2 run usv_sim_pkg plant_simulator` (its own process),
             the responder in this process — the deployment the scenario scripts use.
Plus `core`: the PlantSimulator library alone (no ROS), for the integration cost.

    source scripts/env.sh && python scripts/benchmark_plant.py [--sim-time 300] [--mode all]

Prints one line per set-up; the target is >= 50x real time.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time

from usv_common import transport

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
transport.select_profile()  # loopback transports (unless the caller opted into the network)


def bench_core(sim_time: float, period: float) -> float:
    from usv_core.plant import PlantSimulator
    from usv_core.vessel import load_vessel_config
    plant = PlantSimulator(load_vessel_config())
    steps = round(sim_time / period)
    t0 = time.perf_counter()
    for _ in range(steps):
        plant.step((50.0, 50.0), period)
    return time.perf_counter() - t0


def _responder(context):
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from usv_common.qos import RELIABLE
    from usv_interfaces.msg import ThrusterCommand

    node = Node("responder", context=context)
    pub = node.create_publisher(ThrusterCommand, "/usv/thrust_cmd", RELIABLE)
    state = {"first": None, "last_stamp": -1, "answers": 0}

    def on_odom(msg: Odometry):
        cmd = ThrusterCommand()
        cmd.header.stamp = msg.header.stamp
        cmd.left = cmd.right = 50.0
        pub.publish(cmd)
        if state["first"] is None:
            state["first"] = time.perf_counter()
        state["answers"] += 1
        state["last_stamp"] = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        state["last"] = time.perf_counter()

    node.create_subscription(Odometry, "/usv/odom", on_odom, RELIABLE)
    return node, state


def bench_ros(sim_time: float, period: float, mode: str, domain: int) -> tuple[float, int]:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    executor = SingleThreadedExecutor(context=ctx)
    responder, state = _responder(ctx)
    executor.add_node(responder)
    proc = None
    plant = None
    end_ns = int(round(sim_time * 1e9))
    try:
        if mode == "inprocess":
            from usv_sim_pkg.plant_simulator_node import PlantSimulatorNode
            plant = PlantSimulatorNode(context=ctx, on_finished=lambda: None, parameter_overrides=[
                Parameter("max_sim_time", value=sim_time), Parameter("control_period", value=period),
                Parameter("odom_republish_period", value=0.05)])
            executor.add_node(plant)
        else:
            env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
            proc = subprocess.Popen(["ros2", "run", "usv_sim_pkg", "plant_simulator", "--ros-args",
                                     "-p", f"max_sim_time:={sim_time}", "-p", f"control_period:={period}",
                                     "-p", "odom_republish_period:=0.05", "--log-level", "warn"], env=env)
        deadline = time.monotonic() + 120 + sim_time
        while state["last_stamp"] < end_ns and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        if state["last_stamp"] < end_ns:
            raise SystemExit(f"benchmark ({mode}) did not reach t = {sim_time} s")
        return state["last"] - state["first"], state["answers"]
    finally:
        if proc is not None:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
            proc.wait(timeout=30)
        executor.shutdown()
        responder.destroy_node()
        if plant is not None:
            plant.destroy_node()
        rclpy.try_shutdown(context=ctx)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sim-time", type=float, default=300.0, help="simulated seconds (default 300)")
    parser.add_argument("--period", type=float, default=0.1, help="control period, s (default 0.1)")
    parser.add_argument("--mode", choices=("all", "core", "inprocess", "processes"), default="all")
    args = parser.parse_args()
    import domain_coordinator
    print(f"lock-step plant benchmark: {args.sim_time:g} s simulated, control period {args.period} s, "
          f"RK4 at 100 Hz, disturbance on; machine load now {os.getloadavg()[0]:.2f}")
    modes = ("core", "inprocess", "processes") if args.mode == "all" else (args.mode,)
    for mode in modes:
        if mode == "core":
            wall = bench_core(args.sim_time, args.period)
            print(f"  core (PlantSimulator, no ROS): {wall:7.2f} s wall  -> {args.sim_time / wall:7.1f}x real time")
            continue
        with domain_coordinator.domain_id() as domain:
            wall, answers = bench_ros(args.sim_time, args.period, mode, domain)
        print(f"  {mode:9s} (plant + responder via ROS): {wall:7.2f} s wall for {answers} steps "
              f"-> {args.sim_time / wall:7.1f}x real time ({1e3 * wall / answers:.2f} ms per step)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
