"""Thruster fault models (SPEC §6; paper §3.4) shared by the plant, the injector and the MPC.

* PROPORTIONAL: the thruster delivers lambda * T (eq. 28), 0 <= lambda <= 1.
* LIMITING: the thruster saturates at T_fault_max < T_h_max (eq. 32-33).

The numeric codes equal usv_interfaces/ThrusterFault's constants.
"""
from __future__ import annotations

import dataclasses
import enum
import math

import numpy as np

from usv_core.errors import UsvError
from usv_core.vessel import ThrusterParams


class Thruster(enum.IntEnum):
    LEFT = 0
    RIGHT = 1


class FaultKind(enum.IntEnum):
    NONE = 0
    PROPORTIONAL = 1
    LIMITING = 2


class FaultError(UsvError, ValueError):
    """An invalid fault description; `field` names what is wrong."""

    def __init__(self, field: str, message: str):
        super().__init__(message)
        self.field = field  # "thruster" | "kind" | "effectiveness" | "max_thrust"


@dataclasses.dataclass(frozen=True)
class ThrusterFault:
    thruster: Thruster
    kind: FaultKind
    effectiveness: float = 1.0   # lambda, for PROPORTIONAL
    max_thrust: float = math.inf  # N, for LIMITING

    def describe(self) -> str:
        """'left proportional lambda = 0.5', 'right limiting T_max = 50 N' or 'left healthy'."""
        name = self.thruster.name.lower()
        if self.kind is FaultKind.PROPORTIONAL:
            return f"{name} proportional lambda = {self.effectiveness:g}"
        if self.kind is FaultKind.LIMITING:
            return f"{name} limiting T_max = {self.max_thrust:g} N"
        return f"{name} healthy"

    @classmethod
    def validated(cls, thruster: int, kind: int, effectiveness: float, max_thrust: float,
                  thrusters: ThrusterParams) -> "ThrusterFault":
        """Check a raw fault description (e.g. from a message); raise FaultError naming the field."""
        try:
            thruster = Thruster(int(thruster))
        except ValueError:
            raise FaultError("thruster", f"unknown thruster {thruster} (LEFT=0, RIGHT=1)") from None
        try:
            kind = FaultKind(int(kind))
        except ValueError:
            raise FaultError("kind", f"unknown fault kind {kind} (NONE=0, PROPORTIONAL=1, LIMITING=2)") from None
        if kind is FaultKind.PROPORTIONAL:
            if not (math.isfinite(effectiveness) and 0.0 <= effectiveness <= 1.0):
                raise FaultError("effectiveness", f"effectiveness (lambda) must be in [0, 1], got {effectiveness}")
            return cls(thruster, kind, effectiveness=float(effectiveness))
        if kind is FaultKind.LIMITING:
            if not (math.isfinite(max_thrust) and 0.0 < max_thrust < thrusters.max_thrust):
                raise FaultError("max_thrust", f"max_thrust must satisfy 0 < T_fault_max < {thrusters.max_thrust} N "
                                 f"(the healthy maximum), got {max_thrust}")
            return cls(thruster, kind, max_thrust=float(max_thrust))
        return cls(thruster, FaultKind.NONE)


@dataclasses.dataclass(frozen=True)
class FaultState:
    """The active fault of each thruster (None = healthy)."""

    left: ThrusterFault | None = None
    right: ThrusterFault | None = None

    def with_fault(self, fault: ThrusterFault) -> "FaultState":
        """This state with `fault` set on its thruster (kind NONE clears it)."""
        value = None if fault.kind is FaultKind.NONE else fault
        return dataclasses.replace(self, **{fault.thruster.name.lower(): value})

    @property
    def faults(self) -> list[ThrusterFault]:
        return [f for f in (self.left, self.right) if f is not None]

    def __getitem__(self, thruster: Thruster) -> ThrusterFault | None:
        return self.left if Thruster(thruster) is Thruster.LEFT else self.right

    def describe(self) -> str:
        """'left proportional lambda = 0.5, right limiting T_max = 50 N', or 'healthy'."""
        return ", ".join(f.describe() for f in self.faults) or "healthy"

    def effectiveness(self) -> np.ndarray:
        """[lambda_l, lambda_r]: 1 for a healthy or limiting-fault thruster (eq. 30)."""
        return np.array([f.effectiveness if f is not None and f.kind is FaultKind.PROPORTIONAL else 1.0
                         for f in (self.left, self.right)])

    def bounds(self, thrusters: ThrusterParams) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) thrust bounds (N) per thruster with limiting faults applied (eq. 34).

        A limiting fault caps both directions at T_fault_max in magnitude.
        """
        lo = np.full(2, thrusters.min_thrust)
        hi = np.full(2, thrusters.max_thrust)
        for i, f in enumerate((self.left, self.right)):
            if f is not None and f.kind is FaultKind.LIMITING:
                hi[i] = min(hi[i], f.max_thrust)
                lo[i] = max(lo[i], -f.max_thrust)
        return lo, hi

    def delivered(self, commanded, thrusters: ThrusterParams) -> np.ndarray:
        """What the thrusters really deliver for `commanded` [T_l, T_r] (N): healthy saturation,
        then the limiting cap, then the proportional loss."""
        lo, hi = self.bounds(thrusters)
        return np.clip(np.asarray(commanded, dtype=float), lo, hi) * self.effectiveness()


def fault_state_of(descriptions, thrusters: ThrusterParams) -> FaultState:
    """The FaultState that a list of raw (thruster, kind, effectiveness, max_thrust) entries (a
    /usv/fault message) describes, each validated; FaultError for a bad entry, and for a
    thruster listed twice (which of its two faults would be meant is unknowable)."""
    state, seen = FaultState(), set()
    for thruster, kind, effectiveness, max_thrust in descriptions:
        fault = ThrusterFault.validated(thruster, kind, effectiveness, max_thrust, thrusters)
        if fault.thruster in seen:
            raise FaultError("thruster", f"thruster {fault.thruster.name} listed twice")
        seen.add(fault.thruster)
        state = state.with_fault(fault)
    return state


class FaultTimeline:
    """Fault states as announced on /usv/fault: each takes effect at its announced time.

    The injector announces a fault decided at sim time t for t + activation_delay (the
    FaultStatus stamp). The plant and the controller hear of it a few milliseconds of wall time
    later and each applies it to the first control period starting at or after that time, so in
    lock-step both use it from the same period in every run (the onset is deterministic as long
    as the message arrives within the delay; a later arrival is applied at once and reported).
    A stamp of 0 means "from now on". The newest announcement is the truth from its time on: it
    replaces any announcement that was due at or after it.
    """

    def __init__(self):
        self._entries: list[tuple[int, FaultState]] = []  # (activation ns, state), increasing

    def announce(self, activation_ns: int, state: FaultState) -> None:
        if not isinstance(state, FaultState):
            raise FaultError("faults", f"expected a FaultState, got {type(state).__name__}")
        self._entries = [e for e in self._entries if e[0] < activation_ns]
        self._entries.append((int(activation_ns), state))

    def state_at(self, t_ns: int) -> FaultState:
        """The faults acting on a control period that starts at `t_ns`; older entries are dropped."""
        due = [i for i, (a, _) in enumerate(self._entries) if a <= t_ns]
        if not due:
            return FaultState()
        del self._entries[:due[-1]]
        return self._entries[0][1]

    @property
    def pending(self) -> list[tuple[int, FaultState]]:
        """Announced states not yet due at the last `state_at` time (first entry: the active one)."""
        return list(self._entries)
