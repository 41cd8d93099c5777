#!/usr/bin/env python3
"""Ask the planner for a path: one /plan_path call (usv_interfaces/srv/PlanPath), a thin client.

    python scripts/plan_request.py --params config/s5.yaml [--planner NAME] [--seed N] [--out plan.yaml]

The request comes from the `plan_request` section of a scenario parameter file (ROS 2 format,
`plan_request: ros__parameters: {...}`; no node has that name):

    start: [x, y, yaw]   m, m, rad in `map`       start_speed: m/s (>= 0)
    goal: [x, y]         m                        goal_radius: m (0 = the planner's default)
    planner: name        max_iterations: K (0 = default)    time_limit: s (0 = default)
    seed: N              (0 = the planner's default seed)   timeout: s to wait for the service

The planner publishes the result latched on /usv/reference_path (so the recorder puts it in the
bag); this script prints a one-line summary and, with --out, writes it as YAML (error code and
name, length, cost, planning time, iterations, TPBVP calls, seed, poses, planned duration).
A planner without the map yet (NO_MAP) or busy (BUSY) is asked again until the timeout.
Exit code: 0 on success, 1 when the planner refuses or fails (its error code and message are
printed), 2 for a bad parameter file or argument.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import yaml

from usv_common import transport

# DDS discovery stays on this host whoever starts us, its transports on loopback (unless the
# caller opted into the network profile); the domain is the caller's graph's (run_scenario.sh
# holds one), as for any client joining a running graph.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
transport.select_profile()

SECTION = "plan_request"
RETRY_CODES = ("NO_MAP", "BUSY")


def load_request(params_file: Path, section: str = SECTION) -> dict:
    """The `section` parameters of a ROS 2 parameter file, checked; SystemExit(2) naming the key."""
    try:
        doc = yaml.safe_load(params_file.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise SystemExit(_usage_error(f"cannot read {params_file}: {exc}"))
    p = ((doc.get(section) or {}).get("ros__parameters")) or {}
    if not p:
        raise SystemExit(_usage_error(f"{params_file} has no '{section}: ros__parameters:' section"))

    def numbers(key, n):
        value = p.get(key)
        if not (isinstance(value, list) and len(value) == n
                and all(isinstance(v, (int, float)) and math.isfinite(v) for v in value)):
            raise SystemExit(_usage_error(f"{section}.{key} must be {n} finite numbers, got {value!r}"))
        return [float(v) for v in value]

    def number(key, default, lo=0.0):
        value = p.get(key, default)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= lo):
            raise SystemExit(_usage_error(f"{section}.{key} must be a number >= {lo}, got {value!r}"))
        return value

    return {"start": numbers("start", 3), "goal": numbers("goal", 2),
            "start_speed": float(number("start_speed", 0.0)),
            "goal_radius": float(number("goal_radius", 0.0)),
            "planner": str(p.get("planner", "")), "max_iterations": int(number("max_iterations", 0)),
            "time_limit": float(number("time_limit", 0.0)), "seed": int(number("seed", 0)),
            "timeout": float(number("timeout", 120.0))}


def _usage_error(message: str) -> int:
    print(f"plan_request.py: {message}", file=sys.stderr)
    return 2


def code_names() -> dict[int, str]:
    from usv_interfaces.srv import PlanPath
    return {getattr(PlanPath.Response, n): n for n in dir(PlanPath.Response)
            if n.isupper() and isinstance(getattr(PlanPath.Response, n), int)}


def build_request(req: dict):
    from usv_common.geometry import yaw_to_quaternion
    from usv_interfaces.srv import PlanPath
    r = PlanPath.Request()
    r.start.header.frame_id = r.goal.header.frame_id = "map"
    r.start.pose.position.x, r.start.pose.position.y = req["start"][0], req["start"][1]
    r.start.pose.orientation = yaw_to_quaternion(req["start"][2])
    r.goal.pose.position.x, r.goal.pose.position.y = req["goal"]
    r.goal.pose.orientation.w = 1.0
    r.start_speed, r.goal_radius = req["start_speed"], req["goal_radius"]
    r.planner, r.max_iterations = req["planner"], req["max_iterations"]
    r.time_limit, r.seed = req["time_limit"], req["seed"]
    return r


def call(req: dict) -> tuple[object, float]:
    """Call /plan_path until it answers other than NO_MAP / BUSY or the timeout; (response, wall s)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from usv_interfaces.srv import PlanPath

    names = code_names()
    ctx = Context()
    rclpy.init(context=ctx)
    node = Node("plan_request", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    t0 = time.monotonic()
    deadline = t0 + req["timeout"]
    try:
        client = node.create_client(PlanPath, "/plan_path")
        while not client.wait_for_service(timeout_sec=0.5):
            if time.monotonic() > deadline:
                raise TimeoutError(f"/plan_path not available after {req['timeout']:g} s")
        request = build_request(req)
        while True:
            future = client.call_async(request)
            executor.spin_until_future_complete(future, timeout_sec=max(0.1, deadline - time.monotonic()))
            if not future.done():
                raise TimeoutError(f"/plan_path did not answer within {req['timeout']:g} s")
            response = future.result()
            if names.get(response.error_code) not in RETRY_CODES or time.monotonic() > deadline:
                return response, time.monotonic() - t0
            executor.spin_once(timeout_sec=0.5)  # the planner has no /map yet, or is busy
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def summary(req: dict, response, wall: float) -> dict:
    from usv_common.geometry import time_to_seconds
    poses = response.path.poses
    return {
        "error_code": int(response.error_code), "error_name": code_names().get(response.error_code, "?"),
        "error_msg": response.error_msg, "planner": req["planner"] or "(default)",
        "seed": int(response.seed), "start": req["start"], "start_speed": req["start_speed"],
        "goal": req["goal"], "goal_radius": req["goal_radius"],
        "path_length_m": float(response.path_length), "path_cost": float(response.path_cost),
        "planning_time_s": float(response.planning_time), "iterations": int(response.iterations),
        "tpbvp_calls": int(response.tpbvp_calls), "poses": len(poses),
        "planned_duration_s": float(time_to_seconds(poses[-1].header.stamp)) if poses else 0.0,
        "call_wall_s": round(wall, 3),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="One /plan_path request from a scenario parameter file")
    ap.add_argument("--params", type=Path, required=True, help="scenario parameter file (config/s5.yaml)")
    ap.add_argument("--section", default=SECTION, help="section holding the request (default plan_request)")
    ap.add_argument("--planner", help="override the file's planner")
    ap.add_argument("--seed", type=int, help="override the file's seed")
    ap.add_argument("--out", type=Path, help="write the result summary here (YAML)")
    args = ap.parse_args(argv)
    req = load_request(args.params, args.section)
    if args.planner is not None:
        req["planner"] = args.planner
    if args.seed is not None:
        if args.seed < 0:
            return _usage_error(f"--seed must be >= 0, got {args.seed}")
        req["seed"] = args.seed
    try:
        response, wall = call(req)
    except TimeoutError as exc:
        print(f"plan_request.py: {exc}", file=sys.stderr)
        return 1
    result = summary(req, response, wall)
    if args.out:
        args.out.write_text(yaml.safe_dump(result, sort_keys=False))
    if response.error_code != 0:
        print(f"plan_request.py: /plan_path failed: {result['error_name']} ({result['error_code']}): "
              f"{result['error_msg']}", file=sys.stderr)
        return 1
    print(f"plan_request.py: {result['planner']} seed {result['seed']}: {result['path_length_m']:.1f} m, "
          f"cost {result['path_cost']:.1f}, {result['planning_time_s']:.2f} s planning, "
          f"{result['iterations']} iterations, {result['poses']} poses over {result['planned_duration_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
