"""Steering function / TPBVP solver of the planning model (SPEC §2): continuous-curvature
turn - straight - turn ("CC-Dubins-like") connections with a trapezoidal speed profile.

The method. Every vertex of a kinodynamic tree has w = 0 and a speed v. An edge from
X0 = (x0, y0, theta0, v0, 0) to a target position p1 (and optionally a target heading theta1 and
speed v1) is three pieces, each built from bang-zero-bang controls so that every bound of SPEC §2
holds exactly, by construction:

1. turn 1 at the constant speed v0 (u1 = 0) by a signed heading change d1: the yaw rate ramps
   up at a_up to a peak w_p = min(w_cap, sqrt(a_eff |d1|)), holds, and ramps back to 0 at a_dn
   (clothoid - circular arc - clothoid; a turn on the spot when v0 = 0). A left turn has
   w_cap = w_max, a_up = alpha_max, a_dn = -alpha_min; a right turn w_cap = -w_min,
   a_up = -alpha_min, a_dn = alpha_max (KinodynamicLimits.turn_bounds), and a_eff =
   2 a_up a_dn / (a_up + a_dn) makes the two ramps' heading changes add up to |d1|. For a healthy
   vessel both directions are alike and a_up = a_dn = a_eff = alpha;
2. a straight of length L (u2 = w = 0) whose speed goes v0 -> v_m -> v1 at a_max / a_min, v_m the
   cruise speed (or the peak/valley speed when the straight is too short to reach it);
3. turn 2 at the constant speed v1 by d2 (only when a target heading is asked for).

The turn displacement at unit speed, D(d) (two Fresnel integrals and an arc), is linear in the
speed, so the boundary conditions reduce to one scalar equation in the straight's heading phi:
the straight must point at the target,

    G(phi) = cross(e(phi), q - v0 D(d1(phi))) - v1 D_y(d2(phi)) = 0,   L = e(phi).(...) >= 0,

with q the target in the start frame, d1 = phi (wrapped in the turn's direction) and
d2 = theta1 - phi. G has an analytic derivative, so a vectorised Newton iteration solves a whole
batch of boundary-value problems (every near vertex of an RRT* step) at once. Free-heading
problems (targets without theta1) have d2 = 0 and two turn directions; full-state problems try
the four CSC words (LSL, LSR, RSL, RSR) and keep the fastest. A problem is infeasible when Newton
does not converge to L >= 0 (target inside the turning circles) or the speed change does not fit
in L; the callers then skip that connection (Kino-RRT*) or move the point (FindFeasiblePoint).

The cost per call is measured by `scripts/benchmark_steering.py`.
"""
from __future__ import annotations

import dataclasses
import math
import typing

import numpy as np
from scipy.special import fresnel

from usv_core.planning.kinodynamic_model import KinodynamicLimits, _clothoid_displacement

TWO_PI = 2.0 * math.pi
_TABLE_SIZE = 1 << 15


@dataclasses.dataclass
class EdgeBatch:
    """n steering solutions as a struct of arrays; entries are meaningful where `ok`."""

    x0: np.ndarray
    y0: np.ndarray
    th0: np.ndarray
    v0: np.ndarray        # m/s, speed of turn 1 (= start speed)
    d1: np.ndarray        # rad, signed heading change of turn 1 (+ = left / counter-clockwise)
    length: np.ndarray    # m, straight length L
    vm: np.ndarray        # m/s, cruise (or peak / valley) speed on the straight
    v1: np.ndarray        # m/s, arrival speed (= speed of turn 2)
    d2: np.ndarray        # rad, signed heading change of turn 2 (0 for free-heading targets)
    duration: np.ndarray  # s
    x1: np.ndarray
    y1: np.ndarray
    th1: np.ndarray
    ok: np.ndarray        # bool, a feasible solution exists

    def __len__(self) -> int:
        return len(self.ok)

    def take(self, idx) -> "EdgeBatch":
        """The sub-batch at integer or boolean index `idx`."""
        return EdgeBatch(**{f.name: np.atleast_1d(getattr(self, f.name)[idx])
                            for f in dataclasses.fields(self)})

    def end_states(self) -> np.ndarray:
        """(n, 5) arrival states [x, y, theta, v, w=0]."""
        return np.column_stack((self.x1, self.y1, self.th1, self.v1, np.zeros(len(self))))


class SteeringFunction:
    """Batch TPBVP solver for the SPEC §2 model; counts the boundary-value problems it solves."""

    def __init__(self, limits: KinodynamicLimits, newton_iterations: int = 12,
                 tolerance: float = 1e-7):
        self.limits = limits
        self.symmetric = limits.symmetric       # both turning directions alike (a healthy vessel)
        self._left = _TurnBounds.of(*limits.turn_bounds(1.0))
        self._right = self._left if self.symmetric else _TurnBounds.of(*limits.turn_bounds(-1.0))
        self.a_up = limits.a_max                # m/s^2
        self.a_down = -limits.a_min             # m/s^2 (> 0)
        self.cruise = limits.cruise_speed       # m/s
        self.newton_iterations = newton_iterations
        self.tolerance = tolerance              # m, residual of the boundary condition
        self.calls = 0                          # TPBVPs solved (one per start/target pair)
        # Tabulated unit-speed turn shape for the Newton iterations (a final Newton step and the
        # returned solution use the closed form, so the table only affects the convergence speed);
        # one table per turning direction (unsigned: the sign is applied on lookup).
        self._tab_h = TWO_PI / (_TABLE_SIZE - 2)
        grid = np.arange(_TABLE_SIZE) * self._tab_h
        self._table = np.column_stack(self.turn_shape(grid)[:4])
        self._table_right = self._table
        if not self.symmetric:
            dx, dy, ddx, ddy, _ = self.turn_shape(-grid)
            self._table_right = np.column_stack((dx, -dy, -ddx, ddy))

    # --- turn primitive ------------------------------------------------------------------------
    def _bounds(self, sgn) -> "_TurnBounds":
        """The turn bounds per element of sgn (+1 left, -1 right): the one set when symmetric."""
        if self.symmetric:
            return self._left
        left = sgn > 0
        return _TurnBounds(*(np.where(left, a, b) for a, b in zip(self._left, self._right)))

    def turn_shape(self, delta):
        """Unit-speed displacement of a turn by signed `delta` (rad), its derivative, its time.

        Returns (dx, dy, ddx, ddy, T): D(delta) in the turn's start frame (m per m/s), dD/ddelta,
        and the duration T (s), which does not depend on the speed.
        """
        delta = np.asarray(delta, dtype=float)
        sgn = np.where(delta < 0.0, -1.0, 1.0)
        m = np.abs(delta)
        b = self._bounds(sgn)
        wp = np.where(m >= b.w_cap * b.w_cap / b.a_eff, b.w_cap, np.sqrt(b.a_eff * m))
        tr_up, tr_dn = wp / b.a_up, wp / b.a_dn
        thr_up, thr_dn = 0.5 * wp * tr_up, 0.5 * wp * tr_dn
        with np.errstate(divide="ignore"):
            inv_wp = np.where(wp > 0.0, 1.0 / np.where(wp > 0.0, wp, 1.0), 0.0)
        t_hold = np.maximum(m - (thr_up + thr_dn), 0.0) * inv_wp
        fs_up, fc_up = fresnel(tr_up / b.k_up)
        fs_dn, fc_dn = (fs_up, fc_up) if self.symmetric else fresnel(tr_dn / b.k_dn)
        s_thr, c_thr = np.sin(thr_up), np.cos(thr_up)
        s_mt, c_mt = np.sin(m - thr_dn), np.cos(m - thr_dn)
        cm, sm = np.cos(m), np.sin(m)
        p3x = b.k_dn * (cm * fc_dn + sm * fs_dn)
        p3y = b.k_dn * (sm * fc_dn - cm * fs_dn)
        dx = b.k_up * fc_up + (s_mt - s_thr) * inv_wp + p3x
        dy = b.k_up * fs_up + (c_thr - c_mt) * inv_wp + p3y
        ddx = c_mt * inv_wp - p3y
        ddy = s_mt * inv_wp + p3x
        return dx, sgn * dy, sgn * ddx, ddy, tr_up + tr_dn + t_hold

    def _turn_shape_table(self, delta):
        """turn_shape's (dx, dy, ddx, ddy) by linear interpolation in a table (Newton iterates)."""
        sgn = np.where(delta < 0.0, -1.0, 1.0)
        u = np.minimum(np.abs(delta) / self._tab_h, _TABLE_SIZE - 1.000001)
        i = u.astype(np.intp)
        f = (u - i)[:, None]
        vals = self._table[i] * (1.0 - f) + self._table[i + 1] * f
        if not self.symmetric:
            right = self._table_right[i] * (1.0 - f) + self._table_right[i + 1] * f
            vals = np.where((sgn < 0.0)[:, None], right, vals)
        return vals[:, 0], sgn * vals[:, 1], sgn * vals[:, 2], vals[:, 3]

    def turn_profile(self, delta):
        """(w_peak, t_ramp_up, t_hold, t_ramp_down) of a turn by signed `delta` (rad/s, s, s, s)."""
        delta = np.asarray(delta, dtype=float)
        m = np.abs(delta)
        b = self._bounds(np.where(delta < 0.0, -1.0, 1.0))
        wp = np.where(m >= b.w_cap * b.w_cap / b.a_eff, b.w_cap, np.sqrt(b.a_eff * m))
        wp = np.minimum(wp, b.w_cap)
        tr_up, tr_dn = wp / b.a_up, wp / b.a_dn
        safe = np.where(wp > 0.0, wp, 1.0)
        t_hold = np.where(wp > 0.0, np.maximum(m - 0.5 * wp * (tr_up + tr_dn), 0.0) / safe, 0.0)
        return wp, tr_up, t_hold, tr_dn

    # --- speed profile on the straight -----------------------------------------------------------
    def straight_profile(self, length, va, vb):
        """Speed profile va -> vm -> vb over `length` m: (vm, t_ramp1, t_cruise, t_ramp2, ok).

        vm is the cruise speed when the straight is long enough, otherwise the peak (or valley)
        speed of a two-ramp profile. ok is False when |vb^2 - va^2| / 2a does not fit in `length`.
        """
        L = np.asarray(length, dtype=float)
        va = np.asarray(va, dtype=float)
        vb = np.asarray(vb, dtype=float)
        ap, am, vc = self.a_up, self.a_down, self.cruise
        need = np.where(vb >= va, (vb * vb - va * va) / (2 * ap), (va * va - vb * vb) / (2 * am))
        ok = need <= L + 1e-9
        d_a = np.where(vc >= va, (vc * vc - va * va) / (2 * ap), (va * va - vc * vc) / (2 * am))
        d_b = np.where(vc >= vb, (vc * vc - vb * vb) / (2 * am), (vb * vb - vc * vc) / (2 * ap))
        full = d_a + d_b <= L
        peak = np.sqrt(np.maximum((2 * ap * am * L + am * va * va + ap * vb * vb) / (ap + am), 0.0))
        valley = np.sqrt(np.maximum((ap * va * va + am * vb * vb - 2 * ap * am * L) / (ap + am), 0.0))
        vm = np.where(full, vc, np.where(vc >= np.maximum(va, vb), np.minimum(peak, vc),
                                         np.maximum(valley, vc)))
        # A profile that only just fits: the peak lies between va and vb (one ramp).
        vm = np.where(ok & ~full & (vc < np.maximum(va, vb)) & (vc > np.minimum(va, vb)), vb, vm)
        t1 = np.where(vm >= va, (vm - va) / ap, (va - vm) / am)
        t2 = np.where(vb >= vm, (vb - vm) / ap, (vm - vb) / am)
        d1 = 0.5 * (va + vm) * t1
        d2 = 0.5 * (vm + vb) * t2
        rest = np.maximum(L - d1 - d2, 0.0)
        tc = np.where(vm > 0.0, rest / np.where(vm > 0.0, vm, 1.0), 0.0)
        ok = ok & ((vm > 0.0) | (L <= 1e-12))
        return vm, t1, tc, t2, ok

    # --- the TPBVP -------------------------------------------------------------------------------------
    def connect(self, starts, targets, target_theta=None, target_speed=None,
                exact_speed: bool = False) -> EdgeBatch:
        """Solve n TPBVPs from `starts` (n, >=4: x, y, theta, v; w = 0) to `targets` (n, 2).

        target_theta: None for a free arrival heading (turn + straight), else (n,) headings
        (turn + straight + turn, arriving with w = 0). target_speed: arrival speed(s), default the
        cruise speed; with exact_speed=False a free-heading arrival may be slower when the
        straight is too short to accelerate (never when stopping: a lower target is exact).
        """
        starts = np.atleast_2d(np.asarray(starts, dtype=float))
        targets = np.atleast_2d(np.asarray(targets, dtype=float))
        n = max(len(starts), len(targets))
        starts = np.broadcast_to(starts, (n, starts.shape[1]))
        targets = np.broadcast_to(targets, (n, 2))
        self.calls += n
        x0, y0, th0, v0 = (np.ascontiguousarray(starts[:, i]) for i in range(4))
        v1 = np.broadcast_to(np.asarray(self.cruise if target_speed is None else target_speed,
                                        dtype=float), (n,)).copy()
        c0, s0 = np.cos(th0), np.sin(th0)
        dxw, dyw = targets[:, 0] - x0, targets[:, 1] - y0
        qx, qy = c0 * dxw + s0 * dyw, -s0 * dxw + c0 * dyw
        if target_theta is None:
            d1, L, ok, sh1 = self._solve_free(qx, qy, v0)
            d2 = np.zeros(n)
            sh2 = (d2, d2, d2)
            if not exact_speed:
                reach = np.sqrt(v0 * v0 + 2.0 * self.a_up * np.maximum(L, 0.0))
                v1 = np.where(v1 > v0, np.minimum(v1, reach), v1)
        else:
            th1_local = np.broadcast_to(np.asarray(target_theta, dtype=float), (n,)) - th0
            d1, d2, L, ok, sh1, sh2 = self._solve_csc(qx, qy, v0, v1, th1_local)
        vm, t_a, t_c, t_b, ok_speed = self.straight_profile(np.maximum(L, 0.0), v0, v1)
        ok = ok & ok_speed
        # arrival pose from the solved parameters (local frame, then world)
        cp, sp = np.cos(d1), np.sin(d1)
        ex = v0 * sh1[0] + L * cp + v1 * (cp * sh2[0] - sp * sh2[1])
        ey = v0 * sh1[1] + L * sp + v1 * (sp * sh2[0] + cp * sh2[1])
        x1 = x0 + c0 * ex - s0 * ey
        y1 = y0 + s0 * ex + c0 * ey
        th1 = np.mod(th0 + d1 + d2 + math.pi, TWO_PI) - math.pi
        duration = sh1[2] + t_a + t_c + t_b + sh2[2]
        return EdgeBatch(x0=x0, y0=y0, th0=th0, v0=v0, d1=d1, length=np.maximum(L, 0.0), vm=vm, v1=v1,
                         d2=d2, duration=duration, x1=x1, y1=y1, th1=th1, ok=ok)

    def _newton(self, residual, x, shape=None, iterations=None):
        """Vectorised Newton on x with `residual(x, shape_fn) -> (G, dG/dx)`: by default the
        tabulated turn shape (~1e-8 m accurate) until the step is < 1e-9 rad."""
        shape = shape or self._turn_shape_table
        for _ in range(iterations or self.newton_iterations):
            G, Gp = residual(x, shape)
            step = np.clip(np.where(Gp != 0.0, -G / np.where(Gp != 0.0, Gp, 1.0), 0.0), -1.0, 1.0)
            x = x + step
            if not np.any(np.abs(step) > 1e-9):
                break
        return x

    def _needs_polish(self, G) -> bool:
        """Some residual (closed form) is above the tolerance but close: worth an exact step."""
        return bool(np.any((np.abs(G) > self.tolerance) & (np.abs(G) < 1e-2)))

    def _solve_free(self, qx, qy, v0):
        """Newton on G(d) = cross(e(d), q - v0 D(d)): turn by d, then straight to q."""
        def residual(d, shape):
            dx, dy, ddx, ddy = shape(d)[:4]
            gx, gy = qx - v0 * dx, qy - v0 * dy
            c, s = np.cos(d), np.sin(d)
            return c * gy - s * gx, -(c * gx + s * gy) - v0 * (c * ddy - s * ddx)

        def final(d):
            dx, dy, _, _, t = self.turn_shape(d)
            gx, gy = qx - v0 * dx, qy - v0 * dy
            c, s = np.cos(d), np.sin(d)
            return c * gy - s * gx, c * gx + s * gy, (dx, dy, t)

        d = self._newton(residual, np.arctan2(qy, qx))
        G, L, shape = final(d)
        if self._needs_polish(G):
            d = self._newton(residual, d, self.turn_shape, 2)
            G, L, shape = final(d)
        ok = np.isfinite(G) & (np.abs(G) <= self.tolerance) & (L >= -self.tolerance) & (np.abs(d) < TWO_PI)
        return d, L, ok, shape

    def _solve_csc(self, qx, qy, v0, v1, th1):
        """Newton on the straight's heading phi for the four CSC words; keep the fastest."""
        n = len(qx)
        signs = np.array([(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)])
        s1 = np.repeat(signs[:, 0], n)
        s2 = np.repeat(signs[:, 1], n)
        QX, QY, V0, V1, TH1 = (np.tile(a, 4) for a in (qx, qy, v0, v1, th1))

        def residual(phi, shape):
            f1x, f1y, f1dx, f1dy = shape(_wrap_dir(phi, s1))[:4]
            _, f2y, _, f2dy = shape(_wrap_dir(TH1 - phi, s2))[:4]
            gx, gy = QX - V0 * f1x, QY - V0 * f1y
            c, s = np.cos(phi), np.sin(phi)
            return (c * gy - s * gx - V1 * f2y,
                    -(c * gx + s * gy) - V0 * (c * f1dy - s * f1dx) + V1 * f2dy)

        def final(phi):
            d1 = _wrap_dir(phi, s1)
            d2 = _wrap_dir(TH1 - phi, s2)
            f1 = self.turn_shape(d1)
            f2 = self.turn_shape(d2)
            gx, gy = QX - V0 * f1[0], QY - V0 * f1[1]
            c, s = np.cos(phi), np.sin(phi)
            return d1, d2, f1, f2, c * gy - s * gx - V1 * f2[1], c * gx + s * gy - V1 * f2[0]

        phi = self._newton(residual, np.arctan2(QY, QX))
        d1, d2, f1, f2, G, L = final(phi)
        if self._needs_polish(G):
            phi = self._newton(residual, phi, self.turn_shape, 2)
            d1, d2, f1, f2, G, L = final(phi)
        ok = np.isfinite(G) & (np.abs(G) <= self.tolerance) & (L >= -self.tolerance)
        # rank the words by turning time + straight length at cruise (speed profile added later)
        score = np.where(ok, f1[4] + f2[4] + np.maximum(L, 0.0) / self.cruise, np.inf).reshape(4, n)
        best = np.argmin(score, axis=0)
        pick = best * n + np.arange(n)
        return (d1[pick], d2[pick], L[pick], ok[pick], (f1[0][pick], f1[1][pick], f1[4][pick]),
                (f2[0][pick], f2[1][pick], f2[4][pick]))

    # --- geometry of solved edges ----------------------------------------------------------------
    def edge_points(self, edges: EdgeBatch, step: float):
        """Points every <= `step` m along each edge: (points (N, 2), owner (N,) edge index)."""
        n = len(edges)
        _, up1, hold1, dn1 = self.turn_profile(edges.d1)
        _, up2, hold2, dn2 = self.turn_profile(edges.d2)
        T1 = up1 + dn1 + hold1
        T2 = up2 + dn2 + hold2
        n1 = np.where(edges.v0 * T1 > 0, np.ceil(edges.v0 * T1 / step).astype(np.int64) + 1, 1)
        ns = np.ceil(edges.length / step).astype(np.int64) + 1
        n2 = np.where(edges.v1 * T2 > 0, np.ceil(edges.v1 * T2 / step).astype(np.int64), 0)
        idx = np.arange(n)
        # turn 1 samples
        own1 = np.repeat(idx, n1)
        frac1 = _ramp_fractions(n1)
        pts1 = self._turn_points(edges.x0[own1], edges.y0[own1], edges.th0[own1], edges.v0[own1],
                                 edges.d1[own1], frac1 * T1[own1])
        # straight from the end of turn 1
        sh1 = self.turn_shape(edges.d1)
        c0, s0 = np.cos(edges.th0), np.sin(edges.th0)
        px = edges.x0 + edges.v0 * (c0 * sh1[0] - s0 * sh1[1])
        py = edges.y0 + edges.v0 * (s0 * sh1[0] + c0 * sh1[1])
        phi = edges.th0 + edges.d1
        owns = np.repeat(idx, ns)
        fracs = _ramp_fractions(ns)
        dist = fracs * edges.length[owns]
        ptss = np.column_stack((px[owns] + dist * np.cos(phi[owns]), py[owns] + dist * np.sin(phi[owns])))
        parts = [pts1, ptss]
        owners = [own1, owns]
        if np.any(n2 > 0):
            qx = px + edges.length * np.cos(phi)
            qy = py + edges.length * np.sin(phi)
            own2 = np.repeat(idx, n2)
            frac2 = _ramp_fractions(n2, include_start=False)
            parts.append(self._turn_points(qx[own2], qy[own2], phi[own2], edges.v1[own2], edges.d2[own2],
                                           frac2 * T2[own2]))
            owners.append(own2)
        return np.concatenate(parts), np.concatenate(owners)

    def _turn_points(self, x0, y0, th0, v, delta, tau):
        """World positions at time tau (s) into turns by signed delta at speed v from (x0, y0, th0)."""
        sgn = np.where(delta < 0.0, -1.0, 1.0)
        m = np.abs(delta)
        b = self._bounds(sgn)
        wp, tr_up, t_hold, tr_dn = self.turn_profile(delta)
        thr = 0.5 * wp * tr_up
        safe_wp = np.where(wp > 0.0, wp, 1.0)
        # phase A: ramp up
        ta = np.minimum(tau, tr_up)
        fs, fc = fresnel(ta / b.k_up)
        lx, ly = b.k_up * fc, b.k_up * fs
        # phase B: hold (arc)
        tb = np.clip(tau - tr_up, 0.0, t_hold)
        hb = thr + wp * tb
        lx = lx + np.where(wp > 0, (np.sin(hb) - np.sin(thr)) / safe_wp, 0.0)
        ly = ly + np.where(wp > 0, (np.cos(thr) - np.cos(hb)) / safe_wp, 0.0)
        # phase C: ramp down (clothoid from heading m - thr_dn at yaw rate wp)
        tc = np.clip(tau - tr_up - t_hold, 0.0, tr_dn)
        cx, cy = _clothoid_displacement(m - 0.5 * wp * tr_dn, wp, -b.a_dn, tc)
        lx = lx + np.where(tc > 0, cx, 0.0)
        ly = ly + np.where(tc > 0, cy, 0.0)
        ly = sgn * ly
        c, s = np.cos(th0), np.sin(th0)
        return np.column_stack((x0 + v * (c * lx - s * ly), y0 + v * (s * lx + c * ly)))

    # --- controls of one solved edge ----------------------------------------------------------------
    def phases(self, edges: EdgeBatch, i: int) -> list[tuple[float, float, float]]:
        """The piecewise-constant controls [(duration s, u1 m/s^2, u2 rad/s^2), ...] of edge i."""
        out = self._turn_phases(float(edges.d1[i]))
        _, t_a, t_c, t_b, _ = self.straight_profile(np.array([edges.length[i]]), np.array([edges.v0[i]]),
                                                    np.array([edges.v1[i]]))
        vm = float(edges.vm[i])
        va, vb = float(edges.v0[i]), float(edges.v1[i])
        if t_a[0] > 0:
            out.append((float(t_a[0]), self.a_up if vm >= va else -self.a_down, 0.0))
        if t_c[0] > 0:
            out.append((float(t_c[0]), 0.0, 0.0))
        if t_b[0] > 0:
            out.append((float(t_b[0]), self.a_up if vb >= vm else -self.a_down, 0.0))
        out += self._turn_phases(float(edges.d2[i]))
        return out

    def _turn_phases(self, delta: float) -> list[tuple[float, float, float]]:
        if delta == 0.0:
            return []
        sgn = 1.0 if delta > 0 else -1.0
        b = self._bounds(sgn)
        _, tr_up, t_hold, tr_dn = (float(x) for x in self.turn_profile(delta))
        out = [(tr_up, 0.0, sgn * float(b.a_up))]
        if t_hold > 0:
            out.append((t_hold, 0.0, 0.0))
        out.append((tr_dn, 0.0, -sgn * float(b.a_dn)))
        return out


class _TurnBounds(typing.NamedTuple):
    """One turning direction's bounds (scalars, or arrays per turn) and what follows from them."""

    w_cap: float   # rad/s, peak yaw rate
    a_up: float    # rad/s^2, ramp-up rate
    a_dn: float    # rad/s^2, ramp-down rate
    a_eff: float   # rad/s^2, a_up = a_dn = a_eff when symmetric
    k_up: float    # s, Fresnel scale of the ramp-up, sqrt(pi / a_up)
    k_dn: float    # s, of the ramp-down

    @classmethod
    def of(cls, w_cap: float, a_up: float, a_dn: float) -> "_TurnBounds":
        a_eff = a_up if a_up == a_dn else 2.0 * a_up * a_dn / (a_up + a_dn)
        return cls(w_cap, a_up, a_dn, a_eff, math.sqrt(math.pi / a_up), math.sqrt(math.pi / a_dn))


def _wrap_dir(x, direction):
    """Angle x wrapped to [0, 2 pi) for direction +1 (left), to (-2 pi, 0] for -1 (right)."""
    return np.where(direction > 0, np.mod(x, TWO_PI), -np.mod(-x, TWO_PI))


def _ramp_fractions(counts, include_start: bool = True) -> np.ndarray:
    """Concatenated fractions in [0, 1]: for each count c, c evenly spaced values ending at 1."""
    counts = np.asarray(counts, dtype=np.int64)
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0)
    starts = np.repeat(np.cumsum(counts) - counts, counts)
    local = np.arange(total) - starts
    c = np.repeat(counts, counts).astype(float)
    if include_start:
        return np.where(c > 1, local / np.maximum(c - 1, 1), 0.0)
    return (local + 1) / c
