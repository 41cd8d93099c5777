"""Fault schedule of the fault injector (SPEC §6-7): which thruster fault starts when.

One entry per string, `<thruster> <kind> [<value>] <trigger>`, case-insensitive:

    right proportional 0.5 x>=75      lambda = 0.5 on the right thruster once x >= 75 m   (S3)
    right limiting 50 x>=100          T_fault_max = 50 N once x >= 100 m                  (S4)
    left proportional 0.3 t>=20       at sim time >= 20 s
    right limiting 40 distance>=150   after 150 m travelled (sum of odometry steps)
    right none y<=-10                 clears the right thruster's fault once y <= -10 m

Triggers: `t>=S` (s of sim time), `x>=V`, `x<=V`, `y>=V`, `y<=V` (m, `map` frame), `distance>=D`
(m). An entry fires once, at the first odometry sample where its condition holds (a vessel that
starts past a position trigger fires it at the first sample). The value is lambda in [0, 1] for
`proportional`, T_fault_max (N, 0 < T < healthy maximum) for `limiting`, and absent for `none`.
"""
from __future__ import annotations

import dataclasses
import math
import re
from typing import Sequence

from usv_core.errors import ConfigError
from usv_core.faults import FaultError, FaultKind, FaultState, Thruster, ThrusterFault
from usv_core.limits import MAX_COORDINATE
from usv_core.params import check_params, param
from usv_core.vessel import ThrusterParams

TRIGGER_VARIABLES = ("t", "x", "y", "distance")
_ENTRY = re.compile(
    r"^\s*(?P<thruster>\w+)\s+(?P<kind>\w+)\s+(?:(?P<value>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|nan|inf)\s+)?"
    r"(?P<var>\w+)\s*(?P<op>>=|<=)\s*(?P<threshold>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*$",
    re.IGNORECASE)


@dataclasses.dataclass(frozen=True)
class Trigger:
    variable: str     # t | x | y | distance
    operator: str     # >= | <=
    threshold: float  # s or m

    def holds(self, values: dict[str, float]) -> bool:
        v = values[self.variable]
        return v >= self.threshold if self.operator == ">=" else v <= self.threshold

    def __str__(self) -> str:
        return f"{self.variable}{self.operator}{self.threshold:g}"


@dataclasses.dataclass(frozen=True)
class ScheduledFault:
    fault: ThrusterFault
    trigger: Trigger
    text: str  # the entry as given


def parse_entry(text: str, thrusters: ThrusterParams, name: str = "schedule") -> ScheduledFault:
    """One schedule string -> ScheduledFault; ConfigError naming `name` and the problem."""
    m = _ENTRY.match(text or "")
    if m is None:
        raise ConfigError(f"{name}: cannot parse {text!r}; expected '<left|right> <proportional|limiting|none> "
                          "[value] <t|x|y|distance><>=|<=><number>', e.g. 'right proportional 0.5 x>=75'")
    thruster_name, kind_name = m["thruster"].upper(), m["kind"].upper()
    if thruster_name not in Thruster.__members__:
        raise ConfigError(f"{name}: unknown thruster {m['thruster']!r} in {text!r} (left | right)")
    if kind_name not in FaultKind.__members__:
        raise ConfigError(f"{name}: unknown fault kind {m['kind']!r} in {text!r} (proportional | limiting | none)")
    kind = FaultKind[kind_name]
    value = m["value"]
    if kind is FaultKind.NONE and value is not None:
        raise ConfigError(f"{name}: 'none' (clear) takes no value, got {value} in {text!r}")
    if kind is not FaultKind.NONE and value is None:
        raise ConfigError(f"{name}: '{m['kind']}' needs a value ({'lambda' if kind is FaultKind.PROPORTIONAL else 'T_fault_max (N)'})"
                          f" in {text!r}")
    number = float(value) if value is not None else math.nan
    try:
        fault = ThrusterFault.validated(Thruster[thruster_name], kind, number, number, thrusters)
    except FaultError as exc:
        raise ConfigError(f"{name}: {exc} in {text!r}") from None
    var, op = m["var"].lower(), m["op"]
    if var not in TRIGGER_VARIABLES:
        raise ConfigError(f"{name}: unknown trigger variable {m['var']!r} in {text!r} (t | x | y | distance)")
    if var in ("t", "distance") and op != ">=":
        raise ConfigError(f"{name}: '{var}' triggers take '>=' (it only grows), got {op!r} in {text!r}")
    threshold = float(m["threshold"])
    if var in ("t", "distance") and threshold < 0:
        raise ConfigError(f"{name}: '{var}' threshold must be >= 0, got {threshold} in {text!r}")
    return ScheduledFault(fault, Trigger(var, op, threshold), text.strip())


def parse_schedule(entries: Sequence[str], thrusters: ThrusterParams, name: str = "schedule") -> list[ScheduledFault]:
    return [parse_entry(e, thrusters, f"{name}[{i}]") for i, e in enumerate(entries)]


@dataclasses.dataclass(frozen=True)
class FaultInjectorConfig:
    """What the fault injector injects and when it takes effect (the node's and the core loop's)."""

    schedule: tuple[str, ...] = param(
        (), "Scheduled faults, one per string: '<left|right> <proportional|limiting|none> [value] "
        "<t|x|y|distance><>=|<=><number>', e.g. 'right proportional 0.5 x>=75'")
    activation_delay: float = param(
        0.5, "Sim time between deciding a fault and its effect (the FaultStatus stamp), so every "
        "node applies it from the same control period", unit="s", lo=0.0, hi=60.0)

    def validate(self) -> "FaultInjectorConfig":
        check_params(self, ConfigError)
        return self

    def injector(self, thrusters: ThrusterParams) -> "FaultInjector":
        """A FaultInjector with this schedule (ConfigError naming a bad entry)."""
        return FaultInjector(parse_schedule(self.schedule, thrusters),
                             int(round(self.activation_delay * 1e9)))


class FaultInjector:
    """The active faults: a schedule fired by odometry samples, plus manual changes; each change
    is announced for its decision time + the activation delay (usv_core.faults.FaultTimeline)."""

    def __init__(self, schedule: Sequence[ScheduledFault] = (), activation_delay_ns: int = 0):
        self.schedule = list(schedule)
        self.activation_delay_ns = int(activation_delay_ns)
        self.fired: list[bool] = [False] * len(self.schedule)
        self.state = FaultState()
        self.distance = 0.0  # m travelled (sum of odometry steps)
        self._last_xy: tuple[float, float] | None = None

    def announcement(self, decided_ns: int | None) -> tuple[int, FaultState]:
        """(activation time ns, faults) announcing the current faults decided at sim time
        decided_ns: decided_ns + the activation delay, or 0 ("from the next period on") when
        nothing has been decided on odometry yet (decided_ns None)."""
        return (0 if decided_ns is None else decided_ns + self.activation_delay_ns), self.state

    def set_fault(self, fault: ThrusterFault) -> bool:
        """Set (or with kind NONE clear) one thruster's fault; True if the state changed."""
        new = self.state.with_fault(fault)
        changed = new != self.state
        self.state = new
        return changed

    def clear_all(self) -> bool:
        changed = bool(self.state.faults)
        self.state = FaultState()
        return changed

    def on_odometry(self, t: float, x: float, y: float) -> list[ScheduledFault]:
        """Advance the travelled distance and fire every pending entry whose trigger holds now
        (in schedule order). Returns the entries fired by this sample."""
        if not all(math.isfinite(v) for v in (t, x, y)):
            raise ConfigError(f"odometry sample must be finite, got t={t}, x={x}, y={y}")
        if max(abs(x), abs(y)) > MAX_COORDINATE:
            raise ConfigError(f"implausible odometry position ({x:g}, {y:g}) m: beyond {MAX_COORDINATE:g} m")
        if self._last_xy is not None:
            self.distance += math.hypot(x - self._last_xy[0], y - self._last_xy[1])
        self._last_xy = (x, y)
        values = {"t": t, "x": x, "y": y, "distance": self.distance}
        fired = []
        for i, entry in enumerate(self.schedule):
            if not self.fired[i] and entry.trigger.holds(values):
                self.fired[i] = True
                self.set_fault(entry.fault)
                fired.append(entry)
        return fired
