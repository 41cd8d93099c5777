"""Independent checks of a planned trajectory, written without the planner's own machinery.

* bounds: the controls (phases) lie within [a_min, a_max] x [alpha_min, alpha_max]; sampled
  states satisfy 0 <= v <= v_max and |w| <= w_max;
* dynamics: the SPEC §2 model is re-integrated here from the trajectory's start state and
  controls with a fixed-step RK4 of our own, and must reproduce the trajectory's states; the
  sampled states also agree with the model by finite differences;
* clearance: every sampled position (every <= 0.25 m of travel) is at least the required
  clearance (hull radius + safety margin) from every occupied cell, each taken as its full
  square, and from the map's border - distances computed exactly with a KD-tree over the
  occupied cell centres, not with the map's distance transform;
* thrust (a degraded vessel): at every sampled state the thrusts the vessel's nominal surge / yaw
  model (SPEC §4 without sway) needs for the trajectory's (v, w) and controls (u1, u2) lie within
  what the faulty thrusters deliver - computed here from the fault's definition (eq. 28-34), not
  with the planner's limit derivation.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

BOUND_TOL = 0.0  # the bounds hold exactly


def _rk4(state, u1, u2, duration, h=0.02):
    def f(s):
        return np.array([s[3] * math.cos(s[2]), s[3] * math.sin(s[2]), s[4], u1, u2])
    s = np.array(state, dtype=float)
    n = max(1, int(math.ceil(duration / h)))
    dt = duration / n
    for _ in range(n):
        k1 = f(s)
        k2 = f(s + 0.5 * dt * k1)
        k3 = f(s + 0.5 * dt * k2)
        k4 = f(s + dt * k3)
        s = s + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


def check_dynamics(traj, start_state, limits, position_tol=2e-3, bounds_from=0.0):
    """Controls within bounds; RK4 re-integration reproduces every knot; states within bounds
    from `bounds_from` s on (before it: a lead-in from a measured start above v_max)."""
    assert traj.kinodynamic
    ph = traj.phases
    assert np.all(ph[:, 0] > 0)
    assert np.all(ph[:, 1] >= limits.a_min - BOUND_TOL) and np.all(ph[:, 1] <= limits.a_max + BOUND_TOL)
    assert np.all(ph[:, 2] >= limits.alpha_min - BOUND_TOL) and np.all(ph[:, 2] <= limits.alpha_max + BOUND_TOL)
    np.testing.assert_allclose(traj.knot_states[0], start_state, atol=1e-12)
    s = np.array(start_state, dtype=float)
    for k, (dur, u1, u2) in enumerate(ph):
        s = _rk4(s, u1, u2, dur)
        ref = traj.knot_states[k + 1]
        assert math.hypot(s[0] - ref[0], s[1] - ref[1]) < position_tol, f"knot {k + 1}: position drift"
        assert abs(math.remainder(s[2] - ref[2], 2 * math.pi)) < 1e-6
        assert abs(s[3] - ref[3]) < 1e-9 and abs(s[4] - ref[4]) < 1e-9
        s = ref.copy()  # restart from the knot so drift does not accumulate
    times, states = dense_samples(traj)
    v, w = states[:, 3], states[:, 4]
    bounded = times >= bounds_from
    assert v.min() >= -BOUND_TOL and v[bounded].max() <= limits.v_max + BOUND_TOL, (v.min(), v.max())
    w = w[bounded]
    assert w.max() <= limits.w_max + BOUND_TOL and w.min() >= limits.w_min - BOUND_TOL, (w.min(), w.max())
    # finite differences agree with the model
    dt = np.diff(times)
    mid = 0.5 * (states[1:] + states[:-1])
    sel = dt > 1e-6
    if not np.any(sel):   # a trajectory that stays (the start lies in the goal region): nothing to difference
        return
    dx = np.diff(states[:, 0])[sel] / dt[sel]
    dy = np.diff(states[:, 1])[sel] / dt[sel]
    speed_fd = np.hypot(dx, dy)
    assert np.max(np.abs(speed_fd - mid[sel, 3])) < 5e-3
    dth = np.diff(np.unwrap(states[:, 2]))[sel] / dt[sel]
    assert np.max(np.abs(dth - mid[sel, 4])) < 5e-3
    assert np.max(np.abs(np.diff(v)[sel] / dt[sel])) <= max(limits.a_max, -limits.a_min) + 1e-6
    assert np.max(np.abs(np.diff(states[:, 4])[sel] / dt[sel])) <= max(limits.alpha_max, -limits.alpha_min) + 1e-6


def dense_samples(traj, spacing=0.25):
    """Samples at least every `spacing` m of travel (and every 0.5 s), knots included."""
    dt = min(0.5, spacing / max(float(traj.knot_states[:, 3].max()), 1e-3))
    times = np.union1d(np.arange(0.0, traj.duration, dt), traj.knot_times)
    return times, traj.states_at(times)


def min_clearance(points, occ_map):
    """Exact distance (m) from each point to the nearest blocked cell square or the map border."""
    res = occ_map.resolution
    assert occ_map.origin[2] == 0.0
    blocked = np.argwhere(occ_map.blocked)           # (iy, ix)
    centres = (blocked[:, ::-1] + 0.5) * res + np.asarray(occ_map.origin[:2])
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    ox, oy = occ_map.origin[:2]
    w, h = occ_map.size_m
    border = np.minimum.reduce([p[:, 0] - ox, ox + w - p[:, 0], p[:, 1] - oy, oy + h - p[:, 1]])
    if len(centres) == 0:
        return border
    tree = cKDTree(centres)
    out = border.copy()
    # the nearest square is among the centres within (nearest-centre distance + a half diagonal)
    d_near, _ = tree.query(p)
    for i, (pt, dn) in enumerate(zip(p, d_near)):
        for j in tree.query_ball_point(pt, dn + res * math.sqrt(2.0)):
            c = centres[j]
            d = math.hypot(max(abs(pt[0] - c[0]) - 0.5 * res, 0.0), max(abs(pt[1] - c[1]) - 0.5 * res, 0.0))
            if d < out[i]:
                out[i] = d
    return out


def check_clearance(traj, occ_map, required):
    _, states = dense_samples(traj)
    clearance = min_clearance(states[:, :2], occ_map)
    worst = float(clearance.min())
    assert worst >= required - 1e-9, f"trajectory comes within {worst:.3f} m of an obstacle (< {required} m)"
    return worst


def check_goal(traj, goal, stop: bool):
    end = traj.knot_states[-1]
    assert math.hypot(end[0] - goal.x, end[1] - goal.y) <= goal.radius + 1e-9
    if stop:
        assert abs(end[3]) < 1e-9 and abs(end[4]) < 1e-9


def synthetic_map(kind: str = "blocks"):
    """Small maps for the planner tests (1 m cells, frame 'map', origin 0).

    blocks: 160 x 120 m with three rectangular islands between start (10, 10) and goal (150, 110);
    walled: the same with a closed wall around the goal (unreachable);
    channel: two islands leaving a 14 m wide channel on the direct line.
    """
    from usv_core.maps.occupancy import OccupancyMap
    occ = np.zeros((120, 160), dtype=bool)   # [iy, ix]
    if kind in ("blocks", "walled"):
        occ[20:70, 40:55] = True
        occ[62:110, 85:100] = True
        occ[0:40, 110:125] = True
    if kind == "walled":
        occ[85:120, 125:127] = True
        occ[85:87, 125:160] = True
    if kind == "channel":
        occ[0:53, 60:80] = True
        occ[67:120, 60:80] = True
    return OccupancyMap(occupied=occ, resolution=1.0)


def delivered_bounds(vessel, faults):
    """(lower, upper) thrust each thruster delivers (N) with `faults` [(thruster, kind, value)]:
    proportional lam scales the healthy range, limiting T caps it at +-T (eq. 28, 32)."""
    lo = np.full(2, vessel.thrusters.min_thrust)
    hi = np.full(2, vessel.thrusters.max_thrust)
    for thruster, kind, value in faults:
        i = {"left": 0, "right": 1}[thruster]
        if kind == "proportional":
            lo[i], hi[i] = lo[i] * value, hi[i] * value
        else:
            lo[i], hi[i] = max(lo[i], -value), min(hi[i], value)
    return lo, hi


def required_thrust(traj, vessel, skip_until=0.0):
    """(times, (n, 2) [T_l, T_r] N) the nominal model without sway needs along the trajectory:
    tau_u = m11 u1 + d11(v) v, tau_r = m33 u2 + d33(w) w at dense samples after `skip_until` s."""
    p, arm = vessel.nominal_model, vessel.thrusters.arm
    times, states = dense_samples(traj)
    keep = times >= skip_until
    times, states = times[keep], states[keep]
    k = np.clip(np.searchsorted(traj.knot_times, times, side="right") - 1, 0, len(traj.phases) - 1)
    u1, u2 = traj.phases[k, 1], traj.phases[k, 2]
    v, w = states[:, 3], states[:, 4]
    tau_u = p.m11 * u1 - (p.Xu + p.Xuu * np.abs(v)) * v
    tau_r = p.m33 * u2 - (p.Nr + p.Nrr * np.abs(w)) * w
    return times, np.column_stack((0.5 * (tau_u - tau_r / arm), 0.5 * (tau_u + tau_r / arm)))


def check_thrust(traj, vessel, faults, skip_until=0.0, tol=1e-6):
    """Every sample's required thrust within the faulty thrusters' delivered bounds; the worst
    margin (N, >= 0)."""
    lo, hi = delivered_bounds(vessel, faults)
    _, thrust = required_thrust(traj, vessel, skip_until)
    margin = np.minimum(thrust - lo, hi - thrust)
    worst = float(margin.min())
    assert worst >= -tol, f"the trajectory needs {thrust[np.argmin(margin.min(axis=1))]} N, beyond [{lo}, {hi}]"
    return worst
