"""The planners' output: a time-parametrised trajectory (x, y, theta, v, w, t).

Kinodynamic planners return piecewise-constant controls ("phases", from the steering function)
integrated exactly from the start state, so every sample satisfies the SPEC §2 bounds when the
controls and the knot speeds do. The geometric planners (RRT*, RRT*-smart) return their polyline
timed at the constant cruise speed (heading = segment direction, w = 0, heading jumps at the
vertices); it is marked `kinodynamic = False`: it is collision-checked but not dynamically
feasible.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_core.planning.kinodynamic_model import STATE_DIM, V, W, integrate_phase


@dataclasses.dataclass(frozen=True, eq=False)
class Trajectory:
    knot_times: np.ndarray    # (m+1,) s, phase boundaries (polyline: vertex times)
    knot_states: np.ndarray   # (m+1, 5) states [x, y, theta, v, w] at the knots
    phases: np.ndarray        # (m, 3) [duration s, u1 m/s^2, u2 rad/s^2]; empty for a polyline
    waypoints: np.ndarray     # (k, 5) states at the path's vertices (edge ends), start first
    waypoint_times: np.ndarray  # (k,) s
    kinodynamic: bool         # True: integrated controls within the model bounds
    v_max: float = math.inf   # m/s, speed bound (sampled speeds are snapped onto it within 1e-9)
    w_max: float = math.inf   # rad/s, yaw-rate bound of left turns (likewise)
    w_min: float = -math.inf  # rad/s, of right turns (likewise)

    # --- construction ------------------------------------------------------------------------------
    @classmethod
    def from_phases(cls, start_state, edges_phases: list[list[tuple[float, float, float]]],
                    v_max: float, w_max: float, w_min: float | None = None) -> "Trajectory":
        """Integrate the phases of consecutive edges from `start_state` (exact closed forms).

        The controls keep v in [0, v_max] and w in [w_min, w_max] (w_min None: -w_max) exactly;
        floating-point rounding of the closed forms (~1e-15) is snapped back onto the bounds so
        that samples satisfy them too.
        """
        w_min = -w_max if w_min is None else w_min
        state = np.asarray(start_state, dtype=float).copy()
        times, states, phases = [0.0], [state.copy()], []
        waypoints, waypoint_times = [state.copy()], [0.0]
        t = 0.0
        for edge in edges_phases:
            for duration, u1, u2 in edge:
                if duration <= 0.0:
                    continue
                state = integrate_phase(state, u1, u2, [duration])[0]
                if abs(state[W]) < 1e-12:       # end of a turn: the yaw rate returns to 0 exactly
                    state[W] = 0.0
                state[V] = _snap(np.array([state[V]]), 0.0, v_max)[0]
                state[W] = _snap(np.array([state[W]]), w_min, w_max)[0]
                t += duration
                times.append(t)
                states.append(state.copy())
                phases.append((duration, u1, u2))
            waypoints.append(state.copy())
            waypoint_times.append(t)
        return cls(np.array(times), np.array(states), np.array(phases, dtype=float).reshape(-1, 3),
                   np.array(waypoints), np.array(waypoint_times), True, float(v_max), float(w_max),
                   float(w_min))

    @classmethod
    def from_polyline(cls, points, speed: float, start_heading: float) -> "Trajectory":
        """A polyline (N, 2) timed at constant `speed` m/s (not kinodynamically feasible)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        d = np.diff(pts, axis=0)
        seg = np.hypot(d[:, 0], d[:, 1])
        heading = np.arctan2(d[:, 1], d[:, 0]) if len(d) else np.zeros(0)
        knot_heading = np.append(heading, heading[-1]) if len(d) else np.array([start_heading])
        times = np.concatenate(([0.0], np.cumsum(seg) / speed))
        states = np.column_stack((pts, knot_heading, np.full(len(pts), speed), np.zeros(len(pts))))
        waypoints = states.copy()
        waypoints[0, 2] = start_heading
        return cls(times, states, np.zeros((0, 3)), waypoints, times.copy(), False)

    # --- properties -------------------------------------------------------------------------------
    @property
    def duration(self) -> float:
        return float(self.knot_times[-1])

    @property
    def length(self) -> float:
        """Driven distance (m): exact integral of v dt."""
        if not self.kinodynamic:
            d = np.diff(self.knot_states[:, :2], axis=0)
            return float(np.hypot(d[:, 0], d[:, 1]).sum())
        v0 = self.knot_states[:-1, V]
        dur, u1 = self.phases[:, 0], self.phases[:, 1]
        return float(np.sum(v0 * dur + 0.5 * u1 * dur * dur))

    @property
    def edge_durations(self) -> np.ndarray:
        return np.diff(self.waypoint_times)

    # --- sampling ---------------------------------------------------------------------------------
    def states_at(self, times) -> np.ndarray:
        """States (N, 5) at times (s, clipped to [0, duration])."""
        t = np.clip(np.atleast_1d(np.asarray(times, dtype=float)), 0.0, self.duration)
        out = np.empty((t.size, STATE_DIM))
        k = np.clip(np.searchsorted(self.knot_times, t, side="right") - 1, 0, len(self.knot_times) - 2) \
            if len(self.knot_times) > 1 else np.zeros(t.size, dtype=int)
        if len(self.knot_times) == 1:
            out[:] = self.knot_states[0]
            return out
        if not self.kinodynamic:
            t0, t1 = self.knot_times[k], self.knot_times[k + 1]
            f = np.where(t1 > t0, (t - t0) / np.where(t1 > t0, t1 - t0, 1.0), 0.0)[:, None]
            out[:, :2] = self.knot_states[k, :2] * (1.0 - f) + self.knot_states[k + 1, :2] * f
            out[:, 2:] = self.knot_states[k, 2:]
            return out
        for phase in np.unique(k):
            sel = k == phase
            _, u1, u2 = self.phases[phase]
            out[sel] = integrate_phase(self.knot_states[phase], u1, u2, t[sel] - self.knot_times[phase])
        out[:, V] = _snap(out[:, V], 0.0, self.v_max)
        out[:, W] = _snap(out[:, W], self.w_min, self.w_max)
        return out

    def sample(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(times, states) every `dt` s from 0, always including the final time."""
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"sample period must be > 0 s, got {dt}")
        n = int(math.floor(self.duration / dt))
        times = np.arange(n + 1) * dt
        if times[-1] < self.duration - 1e-9:
            times = np.append(times, self.duration)
        return times, self.states_at(times)


def _snap(values: np.ndarray, lo: float, hi: float, tol: float = 1e-9) -> np.ndarray:
    """Values within `tol` outside [lo, hi] (floating-point rounding) put on the bound."""
    values = np.where((values < lo) & (values > lo - tol), lo, values)
    return np.where((values > hi) & (values < hi + tol), hi, values)
