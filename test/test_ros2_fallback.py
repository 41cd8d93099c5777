"""The `ros2` fallback: `run` resolves executables through the ament index; other verbs are refused."""
import subprocess

import pytest

from conftest import REPO

ROS2 = str(REPO / "scripts" / "bin" / "ros2")


def _ros2(*args, env):
    return subprocess.run([ROS2, *args], env=env, capture_output=True, text=True, timeout=60)


def test_help(ros_env):
    out = _ros2("--help", env=ros_env)
    assert out.returncode == 0 and "ros2 run" in out.stdout


def test_lists_a_packages_executables(ros_env):
    out = _ros2("run", "usv_sim_pkg", "--list", env=ros_env)
    assert out.returncode == 0
    for exe in ("plant_simulator", "fault_injector", "recorder", "bag_player"):
        assert exe in out.stdout


@pytest.mark.parametrize("args,fragment", [
    (("run", "no_such_pkg", "x"), "Package 'no_such_pkg' not found"),
    (("run", "usv_sim_pkg", "no_such_exe"), "No executable 'no_such_exe'"),
    (("topic", "list"), "not available in this fallback"),
])
def test_errors_are_clear(ros_env, args, fragment):
    out = _ros2(*args, env=ros_env)
    assert out.returncode != 0 and fragment in out.stderr


def test_run_passes_arguments_through(ros_env, tmp_path):
    """`ros2 run` execs the resolved file with every argument, --ros-args included."""
    # A throw-away ament prefix with one executable that echoes its argv.
    prefix = tmp_path / "prefix"
    (prefix / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (prefix / "share" / "ament_index" / "resource_index" / "packages" / "echo_pkg").touch()
    exe = prefix / "lib" / "echo_pkg" / "echo"
    exe.parent.mkdir(parents=True)
    exe.write_text("#!/bin/sh\necho \"$@\"\n")
    exe.chmod(0o755)
    env = dict(ros_env, AMENT_PREFIX_PATH=f"{prefix}:{ros_env.get('AMENT_PREFIX_PATH', '')}")
    out = _ros2("run", "echo_pkg", "echo", "a", "--ros-args", "-p", "x:=1", env=env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "a --ros-args -p x:=1"
