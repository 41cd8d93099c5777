"""usv_common.container: several nodes in one process (the lock-step loop's layout), refused
specs and parameters named, a clean exit on SIGINT. The loop it runs is compared with separate
processes in test_controller_scenario."""
from __future__ import annotations

import signal
import subprocess
import time

import pytest

from usv_common.container import SpecError, node_class
from usv_sim_pkg.plant_simulator_node import PlantSimulatorNode

PLANT = "usv_sim_pkg.plant_simulator_node:PlantSimulatorNode"
INJECTOR = "usv_sim_pkg.fault_injector_node:FaultInjectorNode"


def test_a_spec_names_a_node_class():
    assert node_class(PLANT) is PlantSimulatorNode


@pytest.mark.parametrize("spec, why", [
    ("usv_sim_pkg.plant_simulator_node", "is not MODULE:CLASS"),
    (":PlantSimulatorNode", "is not MODULE:CLASS"),
    ("usv_sim_pkg.no_such_module:Node", "cannot import usv_sim_pkg.no_such_module"),
    ("usv_sim_pkg.plant_simulator_node:NoSuchNode", "has no node class NoSuchNode"),
    ("usv_sim_pkg.plant_simulator_node:PlantNodeSettings", "has no node class PlantNodeSettings"),
])
def test_a_bad_spec_is_refused_by_name(spec, why):
    with pytest.raises(SpecError, match=why) as info:
        node_class(spec)
    assert spec in str(info.value)


def _container(ros_env, *args, timeout=60):
    return subprocess.run(["ros2", "run", "usv_common", "container", *args], env=ros_env,
                          capture_output=True, text=True, timeout=timeout)


def test_without_a_node_or_with_a_bad_one_it_refuses_to_start_with_the_usage(ros_env):
    for args, why in (([], "no node class given"), ([PLANT, "nonsense"], "'nonsense' is not MODULE:CLASS"),
                      ([PLANT, "--ros-args", "-p", "max_sim_time"], "bad ROS arguments")):
        proc = _container(ros_env, *args)
        assert proc.returncode == 2 and why in proc.stderr and "usage: container" in proc.stderr


def test_a_bare_parameter_reaches_every_node_and_one_that_does_not_declare_it_refuses(ros_env):
    # max_sim_time is the plant's: the injector refuses it, named; with the plant's prefix it is taken
    proc = _container(ros_env, INJECTOR, PLANT, "--ros-args", "-p", "max_sim_time:=1.0")
    assert proc.returncode == 1, proc.stderr
    assert "refusing to start FaultInjectorNode: unknown parameter(s) ['max_sim_time']: fault_injector" in proc.stderr
    # a value a node refuses: the node and the parameter named
    proc = _container(ros_env, INJECTOR, PLANT, "--ros-args", "-p", "plant_simulator:control_period:=-1.0")
    assert proc.returncode == 1 and "refusing to start PlantSimulatorNode:" in proc.stderr, proc.stderr
    assert "control_period" in proc.stderr


def test_the_nodes_run_side_by_side_and_stop_cleanly_on_sigint(ros_env, tmp_path):
    log = tmp_path / "container.log"
    with open(log, "w") as out:
        proc = subprocess.Popen(["ros2", "run", "usv_common", "container", INJECTOR, PLANT, "--ros-args",
                                 "-p", "plant_simulator:first_command_timeout:=0.2",
                                 "-p", "plant_simulator:max_sim_time:=2.0",
                                 "-p", "plant_simulator:command_timeout:=0.05"],
                                env=ros_env, stdout=out, stderr=subprocess.STDOUT)
    try:
        # no controller: the plant starts on its own and steps on zero thrust to max_sim_time, then
        # shuts the process down (the injector with it)
        assert proc.wait(timeout=60) == 0, log.read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
    text = log.read_text()
    assert "[fault_injector]: 0 scheduled fault(s): none" in text
    assert "[plant_simulator]: max_sim_time 2.0 s reached after 20 steps" in text
    # and a SIGINT while it runs: exit 0
    proc = subprocess.Popen(["ros2", "run", "usv_common", "container", INJECTOR, PLANT], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    time.sleep(3.0)  # up and waiting for a first command (no controller)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=30) == 0, proc.communicate()[0][-2000:]
