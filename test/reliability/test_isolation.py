"""Isolation: nothing leaves the host, no run hears another.

* every script that starts ROS sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST itself, selects the
  loopback transport profile (sources scripts/env.sh, or calls usv_common.transport.select_profile),
  and either holds a ROS_DOMAIN_ID of its own (domain_coordinator, when the caller gives none) or is
  a client that joins its caller's graph (listed below with the caller that starts it);
* every test builds its rclpy contexts on a domain of its own (`rclpy.init(context=...,
  domain_id=...)`), passes `context=` to every node, and `env=` (a fixture's domain) to every
  subprocess that starts ROS;
* two scenario runs at the same time, each on the domain its script takes, both complete and
  neither sees the other's topics (each bag holds one plant's odometry and one controller's
  status), and this test's own domain sees neither.
"""
from __future__ import annotations

import ast
import os
import re
import subprocess

import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from conftest import LOOPBACK_PROFILE, REPO, spin_until
from usv_common import transport
from usv_common.geometry import time_to_ns
from usv_core.recording.reader import BagReader

SCRIPTS = REPO / "scripts"
TESTS = REPO / "test"
#: Clients that join the graph of the script that starts them (they take its ROS_DOMAIN_ID).
CLIENTS = {"plan_request.py": "run_scenario.sh", "progress.py": "run_scenario.sh"}
#: Scripts that start a graph: they hold a domain of their own when the caller gives none.
GRAPH_OWNERS = ("run_scenario.sh", "graph.sh", "benchmark_plant.py", "benchmark_recorder.py")
#: What starts ROS: Python importing rclpy; a shell script running `ros2 run`, the graph library
#: or run_scenario.sh.
PY_STARTS_ROS = re.compile(r"^\s*(import rclpy|from rclpy)", re.M)
SH_STARTS_ROS = re.compile(r"\bros2 run\b|\bgraph_start\b|run_scenario\.sh\" ", re.M)


def _script_files():
    return sorted(p for p in SCRIPTS.rglob("*") if p.is_file() and p.suffix in (".py", ".sh", "")
                  and p.name != "ros2")


def _starts_ros(path) -> bool:
    lines = path.read_text(errors="replace").splitlines()
    code = "\n".join(ln for ln in lines if not ln.lstrip().startswith("#"))  # not what comments say
    return bool((PY_STARTS_ROS if path.suffix == ".py" else SH_STARTS_ROS).search(code))


def test_isolation_every_ros_script_restricts_discovery_and_owns_or_joins_a_domain():
    """One test over every script (a parametrisation would change the README's counts whenever
    someone adds a script); the failures name the scripts."""
    starting = [p for p in _script_files() if _starts_ros(p)]
    assert {p.name for p in starting} >= {"run_scenario.sh", "graph.sh", "plan_request.py"}
    problems = []
    for path in starting:
        text = path.read_text()
        if not re.search(r"ROS_AUTOMATIC_DISCOVERY_RANGE\"?\]?\s*=\s*\"?LOCALHOST", text):
            problems.append(f"{path.name} starts ROS without setting ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST")
        code = "\n".join(ln for ln in text.splitlines() if not ln.lstrip().startswith("#"))
        selects = (re.search(r"^\s*transport\.select_profile\(\)", code, re.M) if path.suffix == ".py" else
                   re.search(r"source \S*(env|graph)\.sh|graph_setup|run_scenario\.sh\" ", code))
        if not selects:
            problems.append(f"{path.name} starts ROS without selecting the transport profile "
                            "(source scripts/env.sh or call usv_common.transport.select_profile())")
        if path.name in CLIENTS:
            caller = CLIENTS[path.name]
            if caller is not None and (path.name not in (SCRIPTS / caller).read_text() or caller not in GRAPH_OWNERS):
                problems.append(f"{path.name}: its caller {caller} no longer starts it with a domain of its own")
            continue
        if not ("domain_coordinator" in text or "graph_setup" in text or "run_scenario.sh" in text):
            problems.append(f"{path.name} starts ROS without taking a ROS_DOMAIN_ID of its own")
        if path.name in GRAPH_OWNERS and "domain_coordinator" not in text:
            problems.append(f"{path.name} starts a graph without holding a domain from domain_coordinator")
    print(f"audited {len(starting)} ROS-starting scripts: {sorted(p.name for p in starting)}")
    assert not problems, "\n".join(problems)


ROS_SCRIPT_NAMES = ("run_scenario.sh", "run_mission.sh", "plan_request.py", "benchmark_plant.py",
                    "benchmark_recorder.py")


def _calls(tree):
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)]


def _first_arg(call) -> str:
    if not call.args:
        return ""
    a = call.args[0]
    if isinstance(a, (ast.List, ast.Tuple)):
        return " ".join(ast.unparse(e) for e in a.elts[:3])
    return ast.unparse(a)


def test_isolation_every_test_uses_its_own_context_and_domain():
    problems, files = [], sorted(TESTS.rglob("*.py"))
    for path in files:
        for call in _calls(ast.parse(path.read_text())):
            name, kws = ast.unparse(call.func), {k.arg for k in call.keywords}
            where = f"{path.relative_to(REPO)}:{call.lineno}"
            if name == "rclpy.init" and not {"context", "domain_id"} <= kws:
                problems.append(f"{where}: rclpy.init without context= and domain_id=")
            if name.endswith("Node") and name[:1].isupper() and "context" not in kws:
                problems.append(f"{where}: {name}(...) without context=")
            if name.startswith("subprocess.") and "env" not in kws:
                head = _first_arg(call)
                if "'ros2'" in head or any(s in head for s in ROS_SCRIPT_NAMES) or "SCRIPT" in head:
                    problems.append(f"{where}: {name}({head[:60]}...) starts ROS without env=")
            if name in ("rclpy.spin", "rclpy.spin_once", "rclpy.spin_until_future_complete"):
                problems.append(f"{where}: {name} spins the global context")
    print(f"audited {len(files)} test files")
    assert len(files) > 40 and not problems, "\n".join(problems)


def test_isolation_the_fixture_environment_is_local_and_on_its_domain(ros_env, domain_id):
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert ros_env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" and ros_env["ROS_DOMAIN_ID"] == str(domain_id)
    for env in (os.environ, ros_env):        # what every test process and subprocess inherits
        assert env[transport.PROFILE_ENV] == LOOPBACK_PROFILE and transport.exposure(env) is None


# --- two scenario runs at once --------------------------------------------------------------------------------
DURATION = 8.0


def test_isolation_two_scenario_runs_at_once_do_not_hear_each_other(ros_context, tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}   # each script takes its own
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    runs = {mode: tmp_path / mode for mode in ("traditional", "rbf_ftc")}
    procs = {mode: subprocess.Popen([str(SCRIPTS / "run_scenario.sh"), "s3", mode, "--duration", str(DURATION),
                                     "--out", str(run), "--no-metrics"], env=env, stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True)
             for mode, run in runs.items()}
    probe = Node("isolation_probe", context=ros_context)      # on this test's own domain
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(probe)
    heard = set()
    try:
        def done():
            for topic in ("/usv/odom", "/clock", "/controller/status"):
                if probe.count_publishers(topic):
                    heard.add(topic)
            return all(p.poll() is not None for p in procs.values())
        assert spin_until(executor, done, timeout=280.0, step=0.2), "the runs did not finish"
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.terminate()
                p.wait(timeout=30)
        executor.shutdown()
        probe.destroy_node()
    outputs = {mode: p.stdout.read() for mode, p in procs.items()}
    for mode, p in procs.items():
        assert p.returncode == 0, outputs[mode][-3000:]
    assert not heard, f"this test's domain heard {heard}"
    domains = {mode: yaml.safe_load((run / "run.yaml").read_text())["ros_domain_id"] for mode, run in runs.items()}
    assert domains["traditional"] != domains["rbf_ftc"], domains
    for mode, run in runs.items():
        with BagReader(run / "bag") as bag:
            modes = {m.mode for _, _, m in bag.decoded(["/controller/status"])}
            odom = [time_to_ns(m.header.stamp) for _, _, m in bag.decoded(["/usv/odom"])]
            actual = [time_to_ns(m.header.stamp) for _, _, m in bag.decoded(["/usv/thrust_actual"])]
        assert modes == {mode}, f"{mode}'s bag holds the status of {modes}"
        later = [s for s in odom if s > 0]      # t = 0 is republished until the first command
        assert len(later) == len(set(later)) == int(DURATION * 10), f"{mode}: one plant's odometry, once per step"
        assert actual == sorted(actual) and len(actual) == len(set(actual)) == int(DURATION * 10)
    print(f"two S3 runs at once on domains {domains}: each bag holds only its own plant and controller")
