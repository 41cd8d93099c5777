"""Reference paths announced ahead of their switch time (/usv/reference_switch, then the path on
/usv/reference_path stamped with that time), as the controller keeps them.

A mission manager that replans announces the switch time t_s as soon as it decides to replan,
and publishes the new path (header.stamp = t_s) once the planner has answered. The controller
tracks the new path from the first control step starting at or after t_s; a step at or after
an announced t_s whose path has not arrived yet waits for it (lock-step; `waiting`), so the
switch happens at the same step however long planning took - as a fault does at its activation
time (usv_core.faults.FaultTimeline).
"""
from __future__ import annotations


class ReferenceSwitches:
    """Announced switch times (ns) and the paths that arrived for them."""

    def __init__(self):
        self._announced: dict[int, str] = {}   # t_s -> reason, path not arrived yet
        self._arrived: dict[int, object] = {}  # t_s -> path (or None: no reference), not yet due

    def announce(self, switch_ns: int, reason: str = "") -> None:
        if switch_ns not in self._arrived:
            self._announced[int(switch_ns)] = reason

    def expects(self, switch_ns: int) -> bool:
        """An announced switch at `switch_ns` whose path has not arrived."""
        return int(switch_ns) in self._announced

    def arrive(self, switch_ns: int, path) -> None:
        """The path for the announced switch at `switch_ns` (None: none, zero thrust from then)."""
        self._announced.pop(int(switch_ns), None)
        self._arrived[int(switch_ns)] = path

    def due(self, t_ns: int) -> tuple[bool, object]:
        """(True, path) when an arrived path's switch time is at or before t_ns (the latest such
        one; older ones are dropped with it), else (False, None)."""
        times = sorted(t for t in self._arrived if t <= t_ns)
        if not times:
            return False, None
        path = self._arrived[times[-1]]
        for t in times:
            del self._arrived[t]
        return True, path

    def waiting(self, t_ns: int) -> int | None:
        """The earliest announced switch time at or before t_ns whose path has not arrived (the
        step at t_ns must wait for it), or None."""
        times = [t for t in self._announced if t <= t_ns]
        return min(times) if times else None

    def give_up(self, switch_ns: int) -> str:
        """Stop waiting for the path of `switch_ns` (it did not come in time); its reason."""
        return self._announced.pop(int(switch_ns), "")
