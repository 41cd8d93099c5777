"""Core-level closed loop: TrackingController + PlantSimulator, no ROS (for tests and benchmarks).

The loop is the lock-step protocol without the messages: at t_k the controller sees the plant
state, its command is held for one control period, and a fault event switches the plant's (and,
as /usv/fault would, the controller's) FaultState when its trigger first holds.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from usv_core.control.controller import ControlOutput, TrackingController
from usv_core.faults import FaultState, ThrusterFault
from usv_core.plant import PlantSimulator


@dataclasses.dataclass(frozen=True)
class FaultEvent:
    """`fault` begins at the first step where `trigger(t, state)` is true."""

    fault: ThrusterFault
    trigger: Callable[[float, np.ndarray], bool]


def at_x(x_threshold: float) -> Callable[[float, np.ndarray], bool]:
    """Trigger when the vessel's x (m) reaches x_threshold (SPEC §7: S3 at 75 m, S4 at 100 m)."""
    return lambda t, state: state[0] >= x_threshold


@dataclasses.dataclass
class ClosedLoopLog:
    t: np.ndarray                  # (K,) s
    state: np.ndarray              # (K, 6) at t
    command: np.ndarray            # (K, 2) N, commanded at t
    delivered: np.ndarray          # (K, 2) N, delivered over [t, t + period]
    outputs: list[ControlOutput]
    fault_time: float | None       # s, when the fault event fired (None: never)


def run_closed_loop(controller: TrackingController, plant: PlantSimulator, duration: float,
                    control_period: float = 0.1, fault_event: FaultEvent | None = None,
                    stop: Callable[[float, np.ndarray], bool] | None = None) -> ClosedLoopLog:
    """Run `duration` s of sim time; `stop(t, state)` may end it early."""
    steps = int(round(duration / control_period))
    ts, xs, us, ds, outs = [], [], [], [], []
    fault_time = None
    for _ in range(steps):
        t, x = plant.time, plant.state
        if fault_event is not None and fault_time is None and fault_event.trigger(t, x):
            faults = FaultState().with_fault(fault_event.fault)
            plant.set_faults(faults)
            controller.set_faults(faults)
            fault_time = t
        out = controller.compute(t, x)
        res = plant.step(out.thrust, control_period)
        ts.append(t)
        xs.append(x)
        us.append(out.thrust)
        ds.append(res.delivered)
        outs.append(out)
        if stop is not None and stop(t, x):
            break
    return ClosedLoopLog(np.array(ts), np.array(xs), np.array(us), np.array(ds), outs, fault_time)
