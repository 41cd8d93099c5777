"""Planner termination condition (OMPL's PlannerTerminationCondition): iteration cap, wall-clock
deadline and a cancel flag, checked once per tree-growth iteration (the cancel flag also between
the beacons of the proposed planner's Algorithm 3)."""
from __future__ import annotations

import enum
import math
import threading
import time

from usv_core.planning.errors import InvalidRequestError


class TerminationReason(enum.Enum):
    ITERATIONS = "iterations"   # the sample budget K is used up
    DEADLINE = "deadline"       # the time limit is reached
    CANCELED = "canceled"       # the cancel flag is set


class Termination:
    """Stop after `max_iterations` samples, `time_limit` wall seconds, or when `cancel` is set.

    The clock starts at `start()` (called by Planner.solve); `reason(i)` returns why iteration i
    must not run, or None to continue.
    """

    def __init__(self, max_iterations: int, time_limit: float = math.inf,
                 cancel: threading.Event | None = None):
        if isinstance(max_iterations, bool) or int(max_iterations) != max_iterations or max_iterations < 1:
            raise InvalidRequestError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
        if not (time_limit > 0):  # also refuses NaN
            raise InvalidRequestError(f"time_limit must be > 0 s, got {time_limit!r}")
        self.max_iterations = int(max_iterations)
        self.time_limit = float(time_limit)
        self.cancel = cancel if cancel is not None else threading.Event()
        self._deadline = math.inf

    def start(self) -> "Termination":
        self._deadline = time.monotonic() + self.time_limit
        return self

    def reserving(self, seconds: float) -> "Termination":
        """A started view of this condition whose deadline is `seconds` earlier (same cancel flag,
        same iteration cap): the tree growth stops in time for the post-processing."""
        view = Termination(self.max_iterations, self.time_limit, self.cancel)
        view._deadline = self._deadline - max(0.0, float(seconds))
        return view

    def reason(self, iteration: int) -> TerminationReason | None:
        if self.cancel.is_set():
            return TerminationReason.CANCELED
        if iteration >= self.max_iterations:
            return TerminationReason.ITERATIONS
        if time.monotonic() >= self._deadline:
            return TerminationReason.DEADLINE
        return None
