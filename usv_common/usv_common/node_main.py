"""The Jazzy `main()` every node shares: transport profile, init, spin, clean exit on Ctrl-C /
SIGTERM."""
from __future__ import annotations

import sys
from typing import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from usv_common import transport
from usv_core.errors import ConfigError, UsvError

SPIN_WAKEUP_S = 0.25  # s, longest wait of the executor before it re-checks for shutdown

#: rclpy's EventsExecutor (C++, an event queue) for the nodes of the lock-step loop: per callback
#: it costs a fraction of what SingleThreadedExecutor spends rebuilding its wait set in Python on
#: every spin (docs/performance.md). It hands subscription callbacks no MessageInfo, so a node
#: that needs one (the recorder: publish times) keeps SingleThreadedExecutor.
EVENTS_EXECUTOR = EventsExecutor


def refuse_undeclared_overrides(node: Node) -> None:
    """ConfigError naming every parameter given to `node` (-p, --params-file) that it does not declare."""
    given = set(getattr(node, "_parameter_overrides", {}))  # rclpy keeps them; no public accessor
    unknown = sorted(given - set(node._parameters))  # noqa: SLF001
    if unknown:
        raise ConfigError(f"unknown parameter(s) {unknown}: {node.get_name()} declares no such parameter "
                          "(a typo, or a renamed one?)")


def run_node(make_node: Callable[[], Node], name: str, args: list[str] | None = None, *,
             executor_factory=SingleThreadedExecutor) -> int:
    """Create the node `name` with `make_node()`, spin it, and return the process exit code.

    Exit 0 on Ctrl-C (SIGINT) or SIGTERM; 1 when the node refuses its parameters or
    configuration at start (the message names the parameter), an override of a parameter the node
    does not declare included (a typo or a renamed parameter would otherwise be ignored silently).
    Without a Fast DDS profile in the environment the node takes the loopback-only one
    (usv_common.transport); with any profile that lets other hosts reach it, it logs a warning
    naming the interfaces.
    """
    return run_nodes([make_node], name, args, executor_factory=executor_factory)


def run_nodes(makers: list[Callable[[], Node]], name: str, args: list[str] | None = None, *,
              executor_factory=SingleThreadedExecutor) -> int:
    """run_node for several nodes in one process (`name`: the process, in its messages): built in
    the order given, spun by one executor, each one's `on_shutdown()` called and each destroyed on
    the way out (last built first). A node that refuses to start stops the process (exit 1)."""
    try:
        transport.select_profile()
    except ValueError as exc:
        print(f"[FATAL] [{name}]: refusing to start: {exc}", file=sys.stderr, flush=True)
        return 1
    rclpy.init(args=args)
    nodes: list[Node] = []
    building = ""  # which of several nodes is being built, for a refusal's message
    code = 0
    try:
        for make_node in makers:
            if len(makers) > 1:
                building = f" {getattr(make_node, '__name__', make_node)}"
            node = make_node()
            nodes.append(node)
            refuse_undeclared_overrides(node)
        building = ""
        exposed = transport.exposure()
        for node in nodes if exposed else ():
            node.get_logger().warning(f"reachable from other hosts - {exposed}; anyone there can read and "
                                      "command this graph (docs/security.md)")
        executor = executor_factory()
        for node in nodes:
            executor.add_node(node)
        # Not executor.spin(): with the wheels' rclpy 7.1, a SIGINT that arrives while the executor
        # waits with no timeout sometimes shuts the context down without waking the wait, and the
        # process hangs (seen with `kill -INT` from scripts). A bounded wait re-checks the context.
        while rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_WAKEUP_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterException, UsvError, ValueError) as exc:
        if rclpy.ok():
            print(f"[FATAL] [{name}]: refusing to start{building}: {exc}", file=sys.stderr, flush=True)
            code = 1
        # else: SIGINT / SIGTERM shut the context down while the node was being built (clean stop)
    except Exception:
        if rclpy.ok():
            raise
        # a signal shut the context down while the node was being built: rcl calls then fail
        # with "context is invalid"; that is a clean stop, exit 0
    finally:
        for node in reversed(nodes):   # each one, whatever another's teardown raised
            try:
                shutdown_hook = getattr(node, "on_shutdown", None)
                if callable(shutdown_hook):
                    shutdown_hook()
                node.destroy_node()
            except Exception as exc:  # noqa: BLE001 - the other nodes and rclpy still shut down
                print(f"[ERROR] [{name}]: {node.get_name()} did not shut down cleanly: "
                      f"{type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
                code = code or 1
        rclpy.try_shutdown()
    return code
