"""container: several nodes in one process, spun by one EventsExecutor.

    ros2 run usv_common container MODULE:CLASS [MODULE:CLASS ...] --ros-args [ROS arguments]

Each MODULE:CLASS is a node class built with no arguments, e.g.
usv_sim_pkg.plant_simulator_node:PlantSimulatorNode; the nodes are built in the order given and
keep their names, parameters and topics. Give a parameter or a remapping to one node with its
name as prefix (`-p controller:mode:=rbf_ftc`, `-r controller:/usv/fault:=/usv/fault_estimate`);
a bare `-p` or `-r` reaches every node: one that does not declare the parameter refuses to start,
but one every node declares (`use_sim_time`) is taken by all. The process ends when any node
shuts the context down (the lock-step plant at max_sim_time) or on SIGINT / SIGTERM.

Why: in lock-step the plant, the fault injector and the controller answer one another at every
control period. As processes, each answer crosses shared memory and wakes two threads of the
receiver; in one process Fast DDS hands a message to the readers of the same participant within
the publishing call, and the executor runs the answer next, with no wake-up (docs/performance.md).
The recorder keeps its own process: it needs each message's MessageInfo, which the EventsExecutor
does not give, and it must outlive a failing loop.
"""
from __future__ import annotations

import importlib
import sys

from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from usv_common.node_main import EVENTS_EXECUTOR, run_nodes

NAME = "container"
USAGE = "usage: container MODULE:CLASS [MODULE:CLASS ...] --ros-args [ROS arguments]"


class SpecError(ValueError):
    """A node class that cannot be named or loaded."""


def node_class(spec: str) -> type[Node]:
    """The class MODULE:CLASS names; SpecError naming the problem."""
    module_name, sep, class_name = spec.partition(":")
    if not sep or not module_name or not class_name:
        raise SpecError(f"'{spec}' is not MODULE:CLASS (e.g. usv_sim_pkg.plant_simulator_node:PlantSimulatorNode)")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise SpecError(f"'{spec}': cannot import {module_name}: {exc}") from None
    cls = getattr(module, class_name, None)
    if not (isinstance(cls, type) and issubclass(cls, Node)):
        raise SpecError(f"'{spec}': {module_name} has no node class {class_name}")
    return cls


def main(args=None) -> int:
    argv = sys.argv if args is None else args   # the program name first, as sys.argv
    try:
        specs = remove_ros_args(argv)[1:]
    except Exception as exc:  # noqa: BLE001 - rcl's parse error names the argument
        print(f"[FATAL] [{NAME}]: refusing to start: bad ROS arguments: {exc}\n{USAGE}", file=sys.stderr, flush=True)
        return 2
    try:
        if not specs:
            raise SpecError("no node class given")
        classes = [node_class(spec) for spec in specs]
    except SpecError as exc:
        print(f"[FATAL] [{NAME}]: refusing to start: {exc}\n{USAGE}", file=sys.stderr, flush=True)
        return 2
    return run_nodes(classes, NAME, argv, executor_factory=EVENTS_EXECUTOR)


if __name__ == "__main__":
    sys.exit(main())
