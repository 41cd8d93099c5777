"""The planning model of SPEC §2 (paper eq. 6): a unicycle with acceleration inputs.

State X = [x, y, theta, v, w] (m, m, rad, m/s, rad/s), controls u = [u1, u2] (m/s^2, rad/s^2):

    x' = v cos(theta),  y' = v sin(theta),  theta' = w,  v' = u1,  w' = u2
    a_min <= u1 <= a_max,  alpha_min <= u2 <= alpha_max,  0 <= v <= v_max,  |w| <= w_max

Trajectories are piecewise-constant controls ("phases"). A phase with u1 = 0 (constant speed)
or with u2 = w = 0 (straight line) integrates in closed form (Fresnel integrals for the clothoid
arcs), which is what the steering function produces; `propagate` integrates any phase
numerically (the OMPL control-based baseline uses it).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.special import fresnel

from usv_core.errors import ConfigError
from usv_core.vessel import PlanningLimits

STATE_DIM = 5
X, Y, THETA, V, W = range(STATE_DIM)


@dataclasses.dataclass(frozen=True)
class KinodynamicLimits:
    """Bounds of the planning model, plus the cruise speed the planners steer at."""

    v_max: float      # m/s
    w_max: float      # rad/s
    a_min: float      # m/s^2 (< 0)
    a_max: float      # m/s^2 (> 0)
    alpha_min: float  # rad/s^2 (< 0)
    alpha_max: float  # rad/s^2 (> 0)
    cruise_speed: float  # m/s, 0 < cruise_speed <= v_max

    def __post_init__(self):
        for name in ("v_max", "w_max", "a_max", "alpha_max", "cruise_speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"planning limit '{name}' must be a finite number > 0, got {value}")
        for name in ("a_min", "alpha_min"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value < 0):
                raise ConfigError(f"planning limit '{name}' must be a finite number < 0, got {value}")
        if self.cruise_speed > self.v_max:
            raise ConfigError(f"cruise_speed ({self.cruise_speed} m/s) must be <= v_max ({self.v_max} m/s)")

    @classmethod
    def from_planning(cls, limits: PlanningLimits, cruise_speed: float = 0.0) -> "KinodynamicLimits":
        """From the vessel configuration's planning block; cruise speed 0 = v_max."""
        return cls(v_max=limits.v_max, w_max=limits.w_max, a_min=limits.a_min, a_max=limits.a_max,
                   alpha_min=limits.alpha_min, alpha_max=limits.alpha_max,
                   cruise_speed=float(cruise_speed) if cruise_speed else limits.v_max)

    @property
    def alpha_turn(self) -> float:
        """Angular acceleration magnitude (rad/s^2) used for both ramps of a turn (symmetric)."""
        return min(self.alpha_max, -self.alpha_min)


def propagate(state, control, duration: float, max_step: float = 0.1) -> tuple[float, ...]:
    """Eq. 6 from `state` [x, y, theta, v, w] under constant `control` [u1, u2] for `duration` s.

    Steps of at most `max_step` s: v, w and theta are advanced exactly (linear / quadratic in t),
    x and y with Simpson's rule, whose midpoint heading is taken as theta + w dt / 2 (without the
    u2 dt^2 / 8 term, as the benchmarks' OMPL runs were made). Pure Python on scalars:
    it is the OMPL control-based baseline's propagator callback (scripts/benchmark_planners.py).
    """
    x, y, th, v, w = (float(c) for c in state)
    u1, u2 = float(control[0]), float(control[1])
    n = max(1, int(math.ceil(duration / max_step)))
    dt = duration / n
    for _ in range(n):
        th2 = th + 0.5 * dt * w
        th4 = th + dt * w + 0.5 * dt * dt * u2
        v2, v4 = v + 0.5 * dt * u1, v + dt * u1
        x += dt / 6.0 * (v * math.cos(th) + 4.0 * v2 * math.cos(th2) + v4 * math.cos(th4))
        y += dt / 6.0 * (v * math.sin(th) + 4.0 * v2 * math.sin(th2) + v4 * math.sin(th4))
        th, v, w = th4, v4, w + dt * u2
    return x, y, th, v, w


def integrate_phase(state, u1: float, u2: float, t) -> np.ndarray:
    """Exact states (len(t), 5) after t >= 0 seconds of the phase (u1, u2) from `state`.

    Closed form for the two phase kinds the steering function emits: constant speed (u1 = 0:
    straight line, circular arc or clothoid) and straight-line speed change (u2 = 0 and w = 0).
    Raises ValueError for other phases (use propagate).
    """
    x0, y0, th0, v0, w0 = (float(c) for c in state)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    out = np.empty((t.size, STATE_DIM))
    if u1 == 0.0:
        out[:, V] = v0
        out[:, W] = w0 + u2 * t
        out[:, THETA] = th0 + w0 * t + 0.5 * u2 * t * t
        if v0 == 0.0:
            out[:, X], out[:, Y] = x0, y0
        elif u2 == 0.0 and w0 == 0.0:
            out[:, X] = x0 + v0 * t * math.cos(th0)
            out[:, Y] = y0 + v0 * t * math.sin(th0)
        elif u2 == 0.0:
            out[:, X] = x0 + v0 / w0 * (np.sin(out[:, THETA]) - math.sin(th0))
            out[:, Y] = y0 - v0 / w0 * (np.cos(out[:, THETA]) - math.cos(th0))
        else:
            dx, dy = _clothoid_displacement(th0, w0, u2, t)
            out[:, X] = x0 + v0 * dx
            out[:, Y] = y0 + v0 * dy
        return out
    if u2 == 0.0 and w0 == 0.0:
        dist = v0 * t + 0.5 * u1 * t * t
        out[:, X] = x0 + dist * math.cos(th0)
        out[:, Y] = y0 + dist * math.sin(th0)
        out[:, THETA] = th0
        out[:, V] = v0 + u1 * t
        out[:, W] = 0.0
        return out
    raise ValueError("integrate_phase: no closed form for a phase with u1 != 0 while turning "
                     f"(u1={u1}, u2={u2}, w0={w0}); use propagate")


def _clothoid_displacement(th0, w0, u2, t):
    """Unit-speed displacement int_0^t (cos, sin)(th0 + w0 s + u2 s^2 / 2) ds for u2 != 0.

    Completing the square turns the heading into th_c + u2/2 (s + w0/u2)^2, a Fresnel integral.
    Arguments broadcast (arrays of turns and times).
    """
    u2 = np.asarray(u2, dtype=float)
    a = np.abs(u2)
    k = np.sqrt(math.pi / a)
    shift = w0 / u2
    th_c = th0 - 0.5 * w0 * w0 / u2
    s1, c1 = fresnel((t + shift) / k)
    s0, c0 = fresnel(shift / k)
    dc, ds = c1 - c0, np.sign(u2) * (s1 - s0)
    cos_c, sin_c = np.cos(th_c), np.sin(th_c)
    return k * (cos_c * dc - sin_c * ds), k * (sin_c * dc + cos_c * ds)
