"""usv_interfaces/FaultStatus <-> usv_core.faults.FaultState, shared by the nodes."""
from __future__ import annotations

from usv_core.faults import FaultKind, FaultState, fault_state_of
from usv_core.vessel import ThrusterParams
from usv_interfaces.msg import FaultStatus, ThrusterFault


def faults_of_message(msg: FaultStatus, thrusters: ThrusterParams) -> FaultState:
    """The FaultState a FaultStatus announces, each fault validated (FaultError otherwise)."""
    return fault_state_of([(f.thruster, f.kind, f.effectiveness, f.max_thrust) for f in msg.faults],
                          thrusters)


def fault_status_message(state: FaultState, activation_ns: int | None) -> FaultStatus:
    """A FaultStatus announcing `state` from sim time activation_ns (None: stamp 0, "from now on")."""
    status = FaultStatus()
    if activation_ns is not None:
        status.header.stamp.sec, status.header.stamp.nanosec = divmod(activation_ns, 1_000_000_000)
    for f in state.faults:
        status.faults.append(ThrusterFault(thruster=int(f.thruster), kind=int(f.kind),
                                           effectiveness=float(f.effectiveness),
                                           max_thrust=float(f.max_thrust) if f.kind is FaultKind.LIMITING else 0.0))
    return status
