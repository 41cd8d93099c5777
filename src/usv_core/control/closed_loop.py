"""Core-level closed loop: TrackingController + PlantSimulator + FaultInjector, no ROS (tests,
benchmarks, campaigns).

The loop is the lock-step protocol without the messages, with the graph's fault path: at t_k the
plant and the controller apply the faults the FaultTimeline has due for the period starting at
t_k (as the plant_simulator and controller nodes do on /usv/fault), the controller answers the
state x_k, the plant holds the command for one control period, and the injector, which the graph
runs on the odometry of t_k, decides on x_k and announces a change for t_k + activation delay.
So a core run and a graph run of the same spec put a fault at the same control period.

With a mission (usv_core.mission_manager.LoopMission) the loop also runs the mission manager as
the graph does: it hears the odometry of t_k before the controller answers it (the first plan and
a reference due at t_k are applied to that step), the controller's status of t_k after, and the
fault announcements as they are made; its plans take no sim time (the graph's controller waits at
an announced switch for its path).

With a fault estimator (the graph's controller remapped to /usv/fault_estimate), the controller
takes its faults from the estimator's announcements instead, with the same step semantics: the
estimator hears the odometry of t_k and the command of t_k, as the fault_estimator node does, and
a decision on the transition ending at t_k+1 is announced for t_k+1 + its announce delay; the
plant still takes the injector's.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from usv_core.control.controller import ControlOutput, TrackingController
from usv_core.control.reference import PolylinePath
from usv_core.fault_estimation import FaultEstimator
from usv_core.fault_schedule import FaultInjector
from usv_core.dynamics import odometry_view
from usv_core.faults import FaultState, FaultTimeline
from usv_core.plant import CollisionReport, PlantSimulator


@dataclasses.dataclass
class ClosedLoopLog:
    t: np.ndarray                  # (K,) s
    state: np.ndarray              # (K, 6) at t
    command: np.ndarray            # (K, 2) N, commanded at t
    delivered: np.ndarray          # (K, 2) N, delivered over [t, t + period]
    outputs: list[ControlOutput]
    fault_time: float | None       # s, start of the first period with a fault (None: never)
    collisions: list[CollisionReport | None]   # per period (None: no map)
    announcements: list[tuple[int, FaultState]]  # (activation ns, faults) as /usv/fault would carry
    estimates: list[tuple[int, FaultState]]      # likewise /usv/fault_estimate ([] without an estimator)
    t_end: float                   # s, after the last period
    final_state: np.ndarray        # (6,) at t_end
    references: list = dataclasses.field(default_factory=list)  # a mission's MissionReferences, in order


def run_closed_loop(controller: TrackingController, plant: PlantSimulator, duration: float,
                    control_period: float = 0.1, injector: FaultInjector | None = None,
                    stop: Callable[[float, np.ndarray], bool] | None = None, mission=None,
                    estimator: FaultEstimator | None = None) -> ClosedLoopLog:
    """Run `duration` s of sim time with the faults of `injector`, told to the controller and the
    mission or (with `estimator`) estimated, and the references of `mission`; `stop(t, state)` may
    end it early."""
    steps = int(round(duration / control_period))
    timeline = FaultTimeline()
    announcements = [(0, FaultState())]   # the injector's start-up status: healthy
    believed = FaultTimeline()            # the estimator's announcements
    estimates = [(0, FaultState())] if estimator is not None else []

    def estimator_heard(estimator_steps) -> None:
        for s in estimator_steps:
            if s.announcement is not None:
                estimates.append(s.announcement)
                believed.announce(*s.announcement)
                if mission is not None:           # the mission manager hears what the controller does
                    mission.on_faults(*s.announcement)

    if estimator is not None:
        estimator_heard(estimator.on_odometry(plant.time_ns, plant.state[3:]))
    ts, xs, us, ds, outs, cols = [], [], [], [], [], []
    fault_time = None
    for _ in range(steps):
        t_ns, t, x = plant.time_ns, plant.time, plant.state
        faults = timeline.state_at(t_ns)
        if faults != plant.faults:
            plant.set_faults(faults)
        told = faults if estimator is None else believed.state_at(t_ns)
        if told != controller.faults:
            controller.set_faults(told)
        if fault_time is None and faults.faults:
            fault_time = t
        if mission is not None:
            ref = mission.before_step(t_ns, x)
            if ref is not None:
                controller.set_path(PolylinePath.timed(ref.points, ref.times))
        out = controller.compute(t, odometry_view(x))
        if mission is not None:
            mission.after_step(t_ns, out.cross_track, out.goal_reached)
        if estimator is not None:
            estimator_heard(estimator.on_command(t_ns, out.thrust))
        res = plant.step(out.thrust, control_period)
        if estimator is not None:
            estimator_heard(estimator.on_odometry(plant.time_ns, plant.state[3:]))
        if injector is not None:
            before = injector.state
            injector.on_odometry(t, x[0], x[1])
            if injector.state != before:
                announcements.append(injector.announcement(t_ns))
                timeline.announce(*announcements[-1])
                if mission is not None and estimator is None:
                    mission.on_faults(*announcements[-1])
        ts.append(t)
        xs.append(x)
        us.append(out.thrust)
        ds.append(res.delivered)
        outs.append(out)
        cols.append(res.collision)
        if stop is not None and stop(t, x):
            break
    return ClosedLoopLog(np.array(ts), np.array(xs), np.array(us), np.array(ds), outs, fault_time,
                         cols, announcements, estimates, plant.time, plant.state,
                         list(mission.references) if mission is not None else [])
