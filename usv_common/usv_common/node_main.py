"""The Jazzy `main()` every node shares: init, spin, clean exit on Ctrl-C / SIGTERM."""
from __future__ import annotations

import sys
from typing import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from usv_core.errors import UsvError

SPIN_WAKEUP_S = 0.25  # s, longest wait of the executor before it re-checks for shutdown

#: rclpy's EventsExecutor (C++, an event queue) for the nodes of the lock-step loop: per callback
#: it costs a fraction of what SingleThreadedExecutor spends rebuilding its wait set in Python on
#: every spin (docs/performance.md). It hands subscription callbacks no MessageInfo, so a node
#: that needs one (the recorder: publish times) keeps SingleThreadedExecutor.
EVENTS_EXECUTOR = EventsExecutor


def run_node(make_node: Callable[[], Node], name: str, args: list[str] | None = None, *,
             executor_factory=SingleThreadedExecutor) -> int:
    """Create the node `name` with `make_node()`, spin it, and return the process exit code.

    Exit 0 on Ctrl-C (SIGINT) or SIGTERM; 1 when the node refuses its parameters or
    configuration at start (the message names the parameter).
    """
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = make_node()
        executor = executor_factory()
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
            print(f"[FATAL] [{name}]: refusing to start: {exc}", file=sys.stderr, flush=True)
            code = 1
        # else: SIGINT / SIGTERM shut the context down while the node was being built (clean stop)
    except Exception:
        if rclpy.ok():
            raise
        # a signal shut the context down while the node was being built: rcl calls then fail
        # with "context is invalid"; that is a clean stop, exit 0
    finally:
        if node is not None:
            shutdown_hook = getattr(node, "on_shutdown", None)
            if callable(shutdown_hook):
                shutdown_hook()
            node.destroy_node()
        rclpy.try_shutdown()
    return code
