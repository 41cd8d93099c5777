"""usv_interfaces/FaultStatus <-> usv_core.faults.FaultState, and the /usv/fault input the plant
and the controller share."""
from __future__ import annotations

from typing import Callable

from usv_common.geometry import time_to_ns
from usv_core.faults import FaultError, FaultKind, FaultState, FaultTimeline, fault_state_of
from usv_core.vessel import ThrusterParams
from usv_interfaces.msg import FaultStatus, ThrusterFault


def faults_of_message(msg: FaultStatus, thrusters: ThrusterParams) -> FaultState:
    """The FaultState a FaultStatus announces, each fault validated (FaultError otherwise)."""
    return fault_state_of([(f.thruster, f.kind, f.effectiveness, f.max_thrust) for f in msg.faults],
                          thrusters)


def fault_status_message(activation_ns: int, state: FaultState) -> FaultStatus:
    """A FaultStatus announcing `state` from sim time activation_ns (0: "from the next period on")."""
    status = FaultStatus()
    status.header.stamp.sec, status.header.stamp.nanosec = divmod(int(activation_ns), 1_000_000_000)
    for f in state.faults:
        status.faults.append(ThrusterFault(thruster=int(f.thruster), kind=int(f.kind),
                                           effectiveness=float(f.effectiveness),
                                           max_thrust=float(f.max_thrust) if f.kind is FaultKind.LIMITING else 0.0))
    return status


class FaultInput:
    """/usv/fault as the plant and the controller hear it: each announcement validated and kept
    in a FaultTimeline, and `apply_due(t)` hands the faults due at the period starting at t to
    `apply` when they change - so both nodes switch at the same control period."""

    def __init__(self, logger, thrusters: ThrusterParams, apply: Callable[[FaultState], None],
                 note: str = ""):
        self.timeline = FaultTimeline()
        self.current = FaultState()
        self._logger, self._thrusters, self._apply, self._note = logger, thrusters, apply, note

    def on_message(self, msg: FaultStatus, now_ns: int) -> None:
        """Validate and keep an announcement; an invalid one is refused (logged), the previous
        faults stay. `now_ns`: the node's current step, to report an announcement that is late."""
        try:
            faults = faults_of_message(msg, self._thrusters)
        except FaultError as exc:
            self._logger.error(f"/usv/fault rejected ({exc.field}): {exc}; keeping the previous faults")
            return
        activation_ns = time_to_ns(msg.header.stamp)
        if 0 < activation_ns < now_ns:
            self._logger.warning(f"/usv/fault due at t = {activation_ns * 1e-9:.2f} s arrived at t = "
                                 f"{now_ns * 1e-9:.2f} s: applied from now (onset not reproducible)")
        self.timeline.announce(activation_ns, faults)

    def apply_due(self, t_ns: int) -> None:
        """Before the control period starting at t_ns: apply the faults announced for it."""
        faults = self.timeline.state_at(t_ns)
        if faults != self.current:
            self.current = faults
            self._logger.info(f"faults from the step at t = {t_ns * 1e-9:.3f} s: "
                              f"{faults.describe()}{self._note}")
            self._apply(faults)
