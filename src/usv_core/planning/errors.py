"""Typed errors of the planning library; the planner node maps each to a PlanPath error code."""
from usv_core.errors import UsvError


class PlanningError(UsvError):
    """Base class of every planning failure; the message names the cause."""


class InvalidRequestError(PlanningError, ValueError):
    """A problem or planner setting is malformed (NaN / inf, negative radius or speed...)."""


class UnknownPlannerError(PlanningError, KeyError):
    """The planner name is not one of the registered planners."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class StartOutsideMapError(PlanningError):
    """The start position lies outside the map."""


class StartOccupiedError(PlanningError):
    """The start position is in an obstacle or closer to one than the hull clearance."""


class GoalOutsideMapError(PlanningError):
    """The goal position lies outside the map."""


class GoalOccupiedError(PlanningError):
    """The goal position is in an obstacle or closer to one than the hull clearance."""


class NoPathFoundError(PlanningError):
    """The iteration budget was used up without a feasible path into the goal region."""


class PlanningTimeoutError(PlanningError):
    """The time limit was reached without a feasible path into the goal region."""


class PlanningCanceledError(PlanningError):
    """Planning was canceled (e.g. the node is shutting down)."""


class NoMapError(PlanningError):
    """No map is known yet to plan on."""
