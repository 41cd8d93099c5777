"""Every executable of SPEC §8 starts through `ros2 run` and exits 0 on SIGINT; bad parameters are
refused at start with exit code 1 and a message naming the parameter (subprocess drills)."""
from __future__ import annotations

import signal
import subprocess

import pytest
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from conftest import spin_until
from usv_core.recording.metadata import qos_dict
from usv_core.recording.writer import BagWriter
from usv_core.vessel import DEFAULT_VESSEL_CONFIG

EXECUTABLES = [
    ("usv_planner_pkg", "map_loader"),
    ("usv_planner_pkg", "planner"),
    ("usv_control_pkg", "controller"),
    ("usv_control_pkg", "fault_estimator"),
    ("usv_sim_pkg", "plant_simulator"),
    ("usv_sim_pkg", "fault_injector"),
    ("usv_sim_pkg", "recorder"),
    ("usv_sim_pkg", "bag_player"),
    ("usv_sim_pkg", "foxglove_bridge"),
]


def _extra_args(exe: str, tmp_path) -> list[str]:
    if exe == "recorder":
        return ["-p", f"output:={tmp_path / 'bag'}"]
    if exe == "bag_player":
        src = tmp_path / "src_bag"
        with BagWriter(src) as w:
            w.add_topic("/x", "std_msgs/msg/String", [qos_dict()])
            w.write("/x", 1, b"\x00\x01\x00\x00\x02\x00\x00\x00a\x00")
        return ["-p", f"bag:={src}", "-p", "loop:=true", "-p", "rate:=0.01"]
    if exe == "foxglove_bridge":
        return ["-p", "port:=0"]  # any free port: tests run side by side
    return []


def _namespace(tmp_path) -> str:
    """A namespace no other node can have: a node of an earlier test (same domain id, a context not
    yet torn down) must not be mistaken for the one just started."""
    return f"/t{abs(hash(str(tmp_path))) % 10**9}"


def _wait_for_node(ctx, name: str, proc, timeout: float, ready=lambda: True, namespace: str = "/") -> bool:
    probe = Node("probe", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(probe)
    try:
        return spin_until(executor, lambda: proc.poll() is not None or (
            (name, namespace) in probe.get_node_names_and_namespaces() and ready()), timeout)
    finally:
        executor.shutdown()
        probe.destroy_node()


@pytest.mark.parametrize("pkg, exe", EXECUTABLES, ids=[e for _, e in EXECUTABLES])
def test_executable_starts_with_ros2_run_and_exits_0_on_sigint(ros_context, ros_env, tmp_path, pkg, exe):
    log_path = tmp_path / f"{exe}.log"
    with open(log_path, "w") as log:
        ns = _namespace(tmp_path)
        proc = subprocess.Popen(["ros2", "run", pkg, exe, "--ros-args", "-r", f"__ns:={ns}",
                                 *_extra_args(exe, tmp_path)], env=ros_env, stdout=log, stderr=subprocess.STDOUT)
        try:
            ready = (lambda: (tmp_path / "bag" / "bag_0.mcap").exists()) if exe == "recorder" else (lambda: True)
            up = _wait_for_node(ros_context, exe, proc, timeout=60.0, ready=ready, namespace=ns)
            output = log_path.read_text()
            assert proc.poll() is None, f"{exe} exited early with {proc.returncode}:\n{output}"
            assert up, f"{exe} never appeared on the graph:\n{output}"
            proc.send_signal(signal.SIGINT)
            code = proc.wait(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert code == 0, f"{exe} exited {code} on SIGINT:\n{log_path.read_text()}"
    if exe == "recorder":
        assert (tmp_path / "bag" / "metadata.yaml").is_file()


def test_recorder_closes_the_bag_on_sigterm(ros_context, ros_env, tmp_path):
    ns = _namespace(tmp_path)
    proc = subprocess.Popen(["ros2", "run", "usv_sim_pkg", "recorder", "--ros-args", "-r", f"__ns:={ns}", "-p",
                             f"output:={tmp_path / 'bag'}"], env=ros_env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert _wait_for_node(ros_context, "recorder", proc, timeout=60.0, namespace=ns,
                              ready=lambda: (tmp_path / "bag" / "bag_0.mcap").exists()) and proc.poll() is None
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(timeout=30)
        assert code == 0, proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert (tmp_path / "bag" / "metadata.yaml").is_file()


def _bad_vessel(tmp_path) -> str:
    raw = yaml.safe_load(DEFAULT_VESSEL_CONFIG.read_text())
    raw["real_plant"]["m11"] = -153.65
    path = tmp_path / "vessel.yaml"
    path.write_text(yaml.safe_dump(raw))
    return str(path)


@pytest.mark.parametrize("args, name", [
    (["-p", "control_period:=0.0"], "control_period"),
    (["-p", "control_period:=-0.1"], "control_period"),
    (["-p", "initial_state:=[0.0, 0.0, .nan, 0.0, 0.0, 0.0]"], "initial_state"),
    (["-p", "integration_rate:=50.0"], "integration_rate"),
    ("BAD_VESSEL", "real_plant.m11"),
])
def test_plant_refuses_bad_parameters_at_start(ros_env, tmp_path, args, name):
    if args == "BAD_VESSEL":
        args = ["-p", f"vessel_config:={_bad_vessel(tmp_path)}"]
    out = subprocess.run(["ros2", "run", "usv_sim_pkg", "plant_simulator", "--ros-args", *args], env=ros_env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 1, out.stderr
    assert name in out.stderr and "refusing to start" in out.stderr


@pytest.mark.parametrize("pkg, exe, args", [
    ("usv_sim_pkg", "plant_simulator", ["-p", "mode:=realtime"]),
    ("usv_control_pkg", "controller", ["-p", "reference.look_ahead:=5.0"]),
])
def test_an_undeclared_parameter_is_refused_at_start_naming_it(ros_env, pkg, exe, args):
    """A renamed or misspelt parameter (here two old names) must not be ignored silently."""
    out = subprocess.run(["ros2", "run", pkg, exe, "--ros-args", *args], env=ros_env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 1, out.stderr
    name = args[1].split(":=")[0]
    assert "refusing to start" in out.stderr and f"unknown parameter(s) ['{name}']" in out.stderr


def test_recorder_refuses_to_overwrite_a_bag(ros_env, tmp_path):
    BagWriter(tmp_path / "bag").close()
    out = subprocess.run(["ros2", "run", "usv_sim_pkg", "recorder", "--ros-args", "-p",
                          f"output:={tmp_path / 'bag'}"], env=ros_env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 1 and "refusing to overwrite" in out.stderr
