"""How a planning request ends: one PlannerStatus per outcome (OMPL's PlannerStatus, one member per
failure the planner service reports), and PlanningError carrying the status of a request refused
before a planner ran. The planner node maps each status to a PlanPath error code in one table."""
from __future__ import annotations

import enum

from usv_core.errors import UsvError


class PlannerStatus(enum.Enum):
    EXACT_SOLUTION = "exact solution"          # a feasible trajectory into the goal region
    APPROXIMATE_SOLUTION = "approximate solution"  # budget used up; only a path towards the goal
    NO_SOLUTION = "no solution"                # budget used up and nothing usable (or post-processing failed)
    TIMEOUT = "timeout"                        # deadline reached without reaching the goal region
    ABORT = "abort"                            # canceled before a trajectory into the goal region
    START_OUTSIDE_MAP = "start outside the map"
    START_OCCUPIED = "start occupied"          # in an obstacle or closer to one than the hull clearance
    GOAL_OUTSIDE_MAP = "goal outside the map"
    GOAL_OCCUPIED = "goal occupied"            # in an obstacle or closer to one than the hull clearance
    INVALID_REQUEST = "invalid request"        # malformed problem, setting or budget (NaN, negative...)
    UNKNOWN_PLANNER = "unknown planner"        # not one of the registered planner names
    NO_MAP = "no map"                          # no map known yet to plan on

    @property
    def solved(self) -> bool:
        return self is PlannerStatus.EXACT_SOLUTION


class PlanningError(UsvError):
    """A request refused before a planner ran: its `status` and a message naming the cause."""

    def __init__(self, status: PlannerStatus, message: str):
        super().__init__(message)
        self.status = status


class InvalidRequestError(PlanningError, ValueError):
    """A problem, planner setting or budget is malformed (NaN / inf, negative radius or speed...)."""

    def __init__(self, message: str):
        super().__init__(PlannerStatus.INVALID_REQUEST, message)


class UnknownPlannerError(PlanningError, KeyError):
    """The planner name is not one of the registered planners."""

    def __init__(self, message: str):
        super().__init__(PlannerStatus.UNKNOWN_PLANNER, message)

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""
