"""Problem definition (OMPL's ProblemDefinition): start state and goal region (SPEC §2).

The goal region is the ball B_r(x_goal) of the paper's §2.1 intersected with free space: a state
satisfies the goal when its position is within `radius` m of the goal position.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_core.planning.errors import InvalidRequestError
from usv_core.planning.kinodynamic_model import KinodynamicLimits


@dataclasses.dataclass(frozen=True)
class GoalRegion:
    x: float       # m
    y: float       # m
    radius: float  # m, > 0

    def distance(self, points) -> np.ndarray:
        """Distance (m) from positions (N, 2) to the goal position."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.hypot(p[:, 0] - self.x, p[:, 1] - self.y)

    def contains(self, points) -> np.ndarray:
        return self.distance(points) <= self.radius


@dataclasses.dataclass(frozen=True)
class ProblemDefinition:
    """Start state [x, y, theta, v, w=0] (m, m, rad, m/s) and a goal region."""

    start: tuple[float, float, float, float]   # x, y, theta, v
    goal: GoalRegion

    @classmethod
    def create(cls, start_xy, start_yaw: float, start_speed: float, goal_xy, goal_radius: float,
               limits: KinodynamicLimits) -> "ProblemDefinition":
        """Validated problem; raises InvalidRequestError naming the bad field."""
        sx, sy = _finite_pair("start position", start_xy)
        gx, gy = _finite_pair("goal position", goal_xy)
        yaw = _finite("start yaw", start_yaw)
        speed = _finite("start speed", start_speed)
        if speed < 0.0:
            raise InvalidRequestError(f"start speed must be >= 0 m/s (no reverse), got {speed}")
        if speed > limits.v_max:
            raise InvalidRequestError(f"start speed {speed} m/s exceeds v_max = {limits.v_max} m/s")
        radius = _finite("goal radius", goal_radius)
        if radius <= 0.0:
            raise InvalidRequestError(f"goal radius must be > 0 m, got {radius}")
        yaw = math.atan2(math.sin(yaw), math.cos(yaw))
        return cls(start=(sx, sy, yaw, speed), goal=GoalRegion(gx, gy, radius))

    @property
    def start_state(self) -> np.ndarray:
        """[x, y, theta, v, w] with w = 0."""
        return np.array([*self.start, 0.0])


def _finite(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidRequestError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InvalidRequestError(f"{name} must be finite, got {v}")
    return v


def _finite_pair(name: str, value) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise InvalidRequestError(f"{name} must be two numbers (x, y), got {value!r}") from None
    return _finite(f"{name} x", a), _finite(f"{name} y", b)
