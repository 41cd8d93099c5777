"""Reference generation for path tracking: projection, look-ahead, speed profile, errors.

A path is either a `StraightLine` (origin, heading; infinite ahead, for S3/S4) or a
`PolylinePath` (the positions of a nav_msgs/Path, e.g. the planner's trajectory with its planned
times, or fixed waypoints, e.g. S4's dog-leg). Each control step
`ReferenceGenerator.horizon(state, N, dt, t)`:

1. projects the vessel position onto the path (arc length s_0, searched in a window ahead of the
   previous projection so a path that passes near itself is followed in order);
2. path following (`tracking = path`, the default): advances along the path with the speed
   profile, s_{i+1} = s_i + v_ref(s_i) dt; trajectory tracking (`tracking = time`, eq. 22's
   x_ref(t)): s_i is where the plan is at t + i dt by its times, v_ref,i its speed - giving the
   reference points p_i = path(s_i), the path tangents and v_ref,i for the MPC horizon;
3. reports the signed cross-track error (positive = vessel left of the path), the heading error
   (vessel yaw minus path tangent, wrapped) and whether the goal is reached.

Speed profile: the cruise speed (default 0.8 m/s, SPEC §7), capped by the path's own top speed
(`max_speed`: a path planned for a degraded vessel is tracked no faster than it was planned) and
reduced near the end of a finite path so the vessel stops there:
v_ref(s) = min(v_cruise, v_path, sqrt(2 a_stop (L - s))).
Look-ahead: the MPC (mpc.py, `mpc.look_ahead`) steers the heading towards the line-of-sight (LOS)
direction psi_t + atan(-e_ct / look_ahead) (Fossen's LOS guidance), so a vessel far off the path
turns towards it at a bounded angle instead of only feeling the short horizon's position error.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_core.errors import UsvError
from usv_core.limits import MAX_COORDINATE, MAX_PATH_POSES
from usv_core.params import check_params, param


class ReferencePathError(UsvError, ValueError):
    """An invalid path or reference parameter; the message names it."""


def wrap_angle(a):
    """Wrap an angle (rad) to [-pi, pi)."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


@dataclasses.dataclass(frozen=True)
class Projection:
    s: float            # m, arc length of the closest path point
    cross_track: float  # m, signed: positive = left of the path
    tangent: float      # rad, path direction at s


class StraightLine:
    """The infinite line through `origin` with direction `heading` (rad); s = 0 at the origin."""

    length = math.inf
    max_speed = math.inf
    times = None

    def __init__(self, origin, heading: float):
        origin = np.asarray(origin, dtype=float).reshape(-1)
        if origin.shape != (2,) or not np.all(np.isfinite(origin)):
            raise ReferencePathError(f"line origin must be two finite numbers [x, y], got {origin.tolist()}")
        if not math.isfinite(heading):
            raise ReferencePathError(f"line heading must be finite, got {heading}")
        self.origin = origin
        self.heading = float(heading)
        self._dir = np.array([math.cos(heading), math.sin(heading)])

    @classmethod
    def through(cls, start, end) -> "StraightLine":
        start, end = np.asarray(start, float), np.asarray(end, float)
        d = end - start
        if not np.all(np.isfinite(d)) or np.hypot(*d) < 1e-9:
            raise ReferencePathError(f"line end {end.tolist()} must differ from its start {start.tolist()}")
        return cls(start, math.atan2(d[1], d[0]))

    def project(self, xy, s_hint: float | None = None) -> Projection:
        d = np.asarray(xy, float) - self.origin
        s = float(d @ self._dir)
        ct = float(-self._dir[1] * d[0] + self._dir[0] * d[1])
        return Projection(s, ct, self.heading)

    def point(self, s):
        """Positions (…, 2) and tangents (rad) at arc lengths s."""
        s = np.asarray(s, float)
        pts = self.origin + s[..., None] * self._dir
        return pts, np.full(s.shape, self.heading)


class PolylinePath:
    """A path through the points (n, 2) (m), linear between them; s = arc length from the first.
    `max_speed` (m/s): the top speed it was planned for (inf: none given). `times` (n,) s: when
    the plan reaches each point, from its start (increasing; None: a path without timing)."""

    times = None

    @classmethod
    def timed(cls, points, times) -> "PolylinePath":
        """The path a plan gives: its points with their planned times (pose stamps), tracked no
        faster than its top speed; a plan whose times do not increase has no timing."""
        t = np.asarray(times, dtype=float).reshape(-1)
        top = planned_top_speed(points, t)
        return cls(points, top, t if math.isfinite(top) else None)

    def __init__(self, points, max_speed: float = math.inf, times=None):
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ReferencePathError(f"path points must be an (n, 2) array, got shape {pts.shape}")
        if len(pts) > MAX_PATH_POSES:
            raise ReferencePathError(f"a path of {len(pts)} points is longer than the {MAX_PATH_POSES} the "
                                     "controller takes (usv_core.limits.MAX_PATH_POSES)")
        if not np.all(np.isfinite(pts)):
            raise ReferencePathError("path points must be finite")
        if np.any(np.abs(pts) > MAX_COORDINATE):
            raise ReferencePathError(f"implausible path: a coordinate of {np.abs(pts).max():.6g} m exceeds "
                                 f"{MAX_COORDINATE:g} m")
        # Drop repeated points (zero-length segments have no direction).
        keep = np.ones(len(pts), bool)
        keep[1:] = np.hypot(*np.diff(pts, axis=0).T) > 1e-9
        if times is not None:
            times = np.asarray(times, dtype=float).reshape(-1)
            if times.shape != (len(pts),) or not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0.0):
                raise ReferencePathError(f"path times must be {len(pts)} finite, increasing seconds")
            self.times = times[keep]
        pts = pts[keep]
        if len(pts) < 2:
            raise ReferencePathError("a path needs at least two distinct points")
        if not max_speed > 0.0:
            raise ReferencePathError(f"a path's top speed must be > 0 m/s, got {max_speed}")
        self.max_speed = float(max_speed)
        self.points = pts
        seg = np.diff(pts, axis=0)
        self._seg_len = np.hypot(seg[:, 0], seg[:, 1])
        self._seg_dir = seg / self._seg_len[:, None]
        self._seg_heading = np.arctan2(seg[:, 1], seg[:, 0])
        self._s = np.concatenate([[0.0], np.cumsum(self._seg_len)])
        self.length = float(self._s[-1])

    @property
    def arc_lengths(self) -> np.ndarray:
        """s (m) at each point."""
        return self._s

    def project(self, xy, s_hint: float | None = None, window_back: float = 5.0,
                window_ahead: float = 50.0) -> Projection:
        """Closest point, among segments overlapping [s_hint - back, s_hint + ahead] if a hint is
        given (only those segments are computed: a step costs the window, not the path)."""
        p = np.asarray(xy, float)
        n = len(self._seg_len)
        i0, i1 = 0, n
        if s_hint is not None:
            lo, hi = s_hint - window_back, s_hint + window_ahead
            # the segments with s_start <= hi and s_end >= lo: one contiguous run, s increasing
            i0 = int(np.searchsorted(self._s[1:], lo, side="left"))
            i1 = int(np.searchsorted(self._s[:-1], hi, side="right"))
        windowed = s_hint is not None and i0 < i1
        if not windowed:                         # no hint, or no segment in the window: all
            i0, i1 = 0, n
        seg_len, seg_dir, start = self._seg_len[i0:i1], self._seg_dir[i0:i1], self.points[i0:i1]
        t_lo, t_hi = np.zeros_like(seg_len), seg_len
        if windowed:
            t_lo = np.clip(lo - self._s[i0:i1], 0.0, seg_len)
            t_hi = np.clip(hi - self._s[i0:i1], 0.0, seg_len)
        t_all = np.clip(np.einsum("ij,ij->i", p - start, seg_dir), t_lo, t_hi)
        closest = start + t_all[:, None] * seg_dir
        k = int(np.argmin(np.hypot(*(p - closest).T)))
        i, t = i0 + k, float(t_all[k])
        d = p - closest[k]
        ct = float(-self._seg_dir[i, 1] * d[0] + self._seg_dir[i, 0] * d[1])
        if t <= 0.0 and i == 0 or t >= self._seg_len[i] and i == n - 1:
            # Beyond an end: the signed distance to the extended end segment.
            rel_i = p - self.points[i]
            ct = float(-self._seg_dir[i, 1] * rel_i[0] + self._seg_dir[i, 0] * rel_i[1])
        return Projection(float(self._s[i] + t), ct, float(self._seg_heading[i]))

    def point(self, s):
        s = np.clip(np.asarray(s, float), 0.0, self.length)
        i = np.clip(np.searchsorted(self._s, s, side="right") - 1, 0, len(self._seg_len) - 1)
        pts = self.points[i] + (s - self._s[i])[..., None] * self._seg_dir[i]
        return pts, self._seg_heading[i]


SOURCES = ("path", "line", "waypoints")
TRACKINGS = ("path", "time")


@dataclasses.dataclass(frozen=True)
class ReferenceConfig:
    source: str = param("path", "Reference: a path (/usv/reference_path), a straight line or fixed "
                        "waypoints", choices=SOURCES)
    line_origin: tuple[float, ...] = param((0.0, 0.0), "Straight line: a point [x, y] (map)",
                                           unit="m", length=2)
    line_heading: float = param(0.0, "Straight line: direction (map, counter-clockwise from x)",
                                unit="rad", lo=-4 * math.pi, hi=4 * math.pi)
    waypoints: tuple[float, ...] = param((), "Waypoints: the polyline [x0, y0, x1, y1, ...] (map, at "
                                         "least two points); the vessel stops at the last", unit="m")
    tracking: str = param("path", "path: path following (the reference advances from the vessel's "
                          "projection at the speed profile); time: trajectory tracking (the reference "
                          "of step i is where the plan is at t + i dt by its pose stamps, eq. 22's "
                          "x_ref(t); a path without stamps is timed at the cruise speed), the clock "
                          "starting when the path is first tracked", choices=TRACKINGS)
    cruise_speed: float = param(0.8, "Reference speed on the path (SPEC §7 default)", unit="m/s",
                                lo=0.01, hi=10.0)
    stop_decel: float = param(0.05, "Deceleration of the speed profile before a path end",
                              unit="m/s^2", lo=1e-3, hi=10.0)
    goal_radius: float = param(2.0, "Goal reached within this distance of the path end", unit="m",
                               lo=0.01, hi=1e3)

    def validate(self) -> "ReferenceConfig":
        check_params(self, ReferencePathError)
        if self.source == "waypoints":
            self.fixed_path()
        return self

    def fixed_path(self) -> "StraightLine | PolylinePath":
        """The path of source = line or waypoints (source = path: the one /usv/reference_path brings)."""
        if self.source == "line":
            return StraightLine(self.line_origin, self.line_heading)
        if self.source != "waypoints":
            raise ReferencePathError(f"reference.source = {self.source!r} has no fixed path")
        if len(self.waypoints) < 4 or len(self.waypoints) % 2:
            raise ReferencePathError("reference.waypoints must be [x0, y0, x1, y1, ...]: an even number "
                                     f"of at least 4 values, got {len(self.waypoints)}")
        return PolylinePath(np.reshape(self.waypoints, (-1, 2)))


@dataclasses.dataclass(frozen=True)
class ReferenceHorizon:
    """The reference over the MPC horizon (index i = 1..N) and the current tracking errors."""

    xy: np.ndarray          # (N, 2) m, reference positions
    tangent: np.ndarray     # (N,) rad, path direction at each reference point, unwrapped near yaw
    speed: np.ndarray       # (N,) m/s, reference surge speed
    progress: float         # m, s_0
    cross_track: float      # m, signed, positive = left of the path
    heading_error: float    # rad, yaw minus path tangent at s_0, wrapped to [-pi, pi)
    goal_reached: bool
    lag: float = 0.0        # m, tracking = time: where the plan is now minus s_0 (> 0: behind it)


class ReferenceGenerator:
    """Builds each step's MPC reference from a path and the speed profile."""

    def __init__(self, path, config: ReferenceConfig = ReferenceConfig()):
        self.path = path
        self.config = config.validate()
        self._s_hint: float | None = None
        self._goal_reached = False
        self._clock: tuple[float, float] | None = None   # tracking = time: (t, s_0) of the first step

    def plan_progress(self, t):
        """tracking = time: the arc length (m) where the plan is at sim time(s) t (s): by its
        times when it has them, else at the cruise speed (no faster than the path's top speed)
        from the first step's projection; the clock starts at the first step."""
        t0, s0 = self._clock
        tau = np.asarray(t, float) - t0
        times = self.path.times
        if times is not None:
            return np.interp(tau + times[0], times, self.path.arc_lengths)
        v = min(self.config.cruise_speed, self.path.max_speed)
        return np.minimum(s0 + v * np.maximum(tau, 0.0), self.path.length)

    def speed_profile(self, s):
        """v_ref(s) (m/s): cruise speed, braking to a stop at the end of a finite path."""
        s = np.asarray(s, float)
        v = np.full(s.shape, min(self.config.cruise_speed, self.path.max_speed))
        if math.isfinite(self.path.length):
            remaining = np.maximum(self.path.length - s, 0.0)
            v = np.minimum(v, np.sqrt(2.0 * self.config.stop_decel * remaining))
        return v

    def horizon(self, state, n_steps: int, dt: float, t: float | None = None) -> ReferenceHorizon:
        """Reference points for steps 1..n_steps of dt seconds from the vessel state [X, Y, psi, ...]
        at sim time t (s; needed by tracking = time)."""
        x, y, psi = float(state[0]), float(state[1]), float(state[2])
        proj = self.path.project((x, y), self._s_hint)
        self._s_hint = proj.s
        if self.config.tracking == "time":
            return self._timed_horizon(proj, psi, (x, y), n_steps, dt, t)
        s = np.empty(n_steps)
        s_i = proj.s
        cruise = min(self.config.cruise_speed, self.path.max_speed)
        length, decel = self.path.length, self.config.stop_decel
        finite = math.isfinite(length)
        for i in range(n_steps):  # speed_profile(s_i) in plain floats (the same operations)
            v = min(cruise, math.sqrt(2.0 * decel * max(length - s_i, 0.0))) if finite else cruise
            s_i = s_i + v * dt
            s[i] = s_i
        return self._reference(proj, psi, (x, y), s, self.speed_profile(s))

    def _timed_horizon(self, proj: Projection, psi: float, xy, n_steps: int, dt: float,
                       t: float | None) -> ReferenceHorizon:
        """tracking = time: the plan's positions at t + i dt; v_ref,i the plan's own speed."""
        if t is None or not math.isfinite(t):
            raise ReferencePathError(f"reference.tracking = time needs the step's sim time, got {t}")
        if self._clock is None:
            self._clock = (float(t), proj.s)
        s_all = self.plan_progress(t + dt * np.arange(n_steps + 1))
        s = s_all[1:]
        return self._reference(proj, psi, xy, s, np.diff(s_all) / dt, lag=float(s_all[0]) - proj.s)

    def _reference(self, proj: Projection, psi: float, xy, s, speed, lag: float = 0.0) -> ReferenceHorizon:
        """The horizon at arc lengths s with speeds `speed`; the goal check; the errors."""
        pts, tangent = self.path.point(s)
        if math.isfinite(self.path.length):
            end = self.path.point(np.array([self.path.length]))[0][0]
            if (np.hypot(xy[0] - end[0], xy[1] - end[1]) <= self.config.goal_radius
                    and proj.s >= self.path.length - self.config.goal_radius):
                self._goal_reached = True
        # Unwrap the tangent near the current yaw so the MPC's heading error is continuous.
        tangent = psi + wrap_angle(np.asarray(tangent, float) - psi)
        return ReferenceHorizon(
            xy=pts, tangent=tangent, speed=speed, progress=proj.s,
            cross_track=proj.cross_track, heading_error=float(wrap_angle(psi - proj.tangent)),
            goal_reached=self._goal_reached, lag=lag)


def planned_top_speed(points, times) -> float:
    """The top speed (m/s) of a path planned through `points` (n, 2) at `times` (n,) s: the
    largest chord length / time step; inf when the times do not increase (a path without timing)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    t = np.asarray(times, dtype=float).reshape(-1)
    dt = np.diff(t)
    if len(dt) == 0 or not np.all(dt > 0.0):
        return math.inf
    return float(np.max(np.hypot(*np.diff(pts, axis=0).T) / dt))
