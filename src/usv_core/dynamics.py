"""3-DOF surge/sway/yaw vessel model (SPEC §4; paper eq. 13-17) and its RK4 integration.

State  x = [X, Y, psi, u, v, r]  (m, m, rad, m/s, m/s, rad/s): pose in `map` (ENU), velocities
in `base_link`. Input: thrusts [T_l, T_r] (N), mapped to tau = [tau_u, 0, tau_r] by the thruster
geometry (tau_u = T_l + T_r, tau_r = arm (T_r - T_l)). The disturbance tau_w = [tau_wu, tau_wv,
tau_wr] enters additively.

    X' = u cos psi - v sin psi,   Y' = u sin psi + v cos psi,   psi' = r
    u' = (tau_u - d11 u + m22 v r + tau_wu) / m11
    v' = (-d22 v - m11 u r + tau_wv) / m22
    r' = (tau_r - d33 r + (m11 - m22) u v + tau_wr) / m33
    d11 = -(Xu + Xuu |u|),  d22 = -(Yv + Yvv |v|),  d33 = -(Nr + Nrr |r|)
"""
from __future__ import annotations

import functools
import math
from typing import Callable

import casadi as ca
import numpy as np

from usv_core.vessel import HydroParams, ThrusterParams

STATE_NAMES = ("x", "y", "psi", "u", "v", "r")


def thrust_to_tau(thrust, thrusters: ThrusterParams) -> np.ndarray:
    """[T_l, T_r] (N) -> [tau_u (N), tau_r (N m)]."""
    t_l, t_r = float(thrust[0]), float(thrust[1])
    return np.array([t_l + t_r, thrusters.arm * (t_r - t_l)])


def _derivative_terms(psi, u, v, r, tau_u, tau_r, tau_w, p: HydroParams, cos, sin, fabs):
    """The six terms of dx/dt; cos / sin / fabs from math for numbers, from casadi for symbols."""
    d11 = -(p.Xu + p.Xuu * fabs(u))
    d22 = -(p.Yv + p.Yvv * fabs(v))
    d33 = -(p.Nr + p.Nrr * fabs(r))
    c, s = cos(psi), sin(psi)
    return (u * c - v * s,
            u * s + v * c,
            r,
            (tau_u - d11 * u + p.m22 * v * r + tau_w[0]) / p.m11,
            (-d22 * v - p.m11 * u * r + tau_w[1]) / p.m22,
            (tau_r - d33 * r + (p.m11 - p.m22) * u * v + tau_w[2]) / p.m33)


def state_derivative(state, tau, params: HydroParams, tau_w=(0.0, 0.0, 0.0)) -> np.ndarray:
    """dx/dt of the 3-DOF model for body forces tau = [tau_u, tau_r] and disturbance tau_w."""
    _, _, psi, u, v, r = state
    return np.array(_derivative_terms(psi, u, v, r, tau[0], tau[1], tau_w, params, math.cos, math.sin, abs))


def rk4_step(state, tau, params: HydroParams, dt: float, tau_w=(0.0, 0.0, 0.0)) -> np.ndarray:
    """One classical Runge-Kutta step of `dt` seconds with tau and tau_w held constant."""
    x = np.asarray(state, dtype=float)
    k1 = state_derivative(x, tau, params, tau_w)
    k2 = state_derivative(x + 0.5 * dt * k1, tau, params, tau_w)
    k3 = state_derivative(x + 0.5 * dt * k2, tau, params, tau_w)
    k4 = state_derivative(x + dt * k3, tau, params, tau_w)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def rk4_step_disturbed(state, tau, params: HydroParams, dt: float, t: float,
                       disturbance: Callable[[float], np.ndarray]) -> np.ndarray:
    """One RK4 step of `dt` s from time `t` (s) with tau held constant and the time-varying
    disturbance tau_w = disturbance(time) evaluated at the stage times t, t + dt/2, t + dt
    (so the step keeps RK4's fourth order for a smooth disturbance)."""
    x = np.asarray(state, dtype=float)
    w_start, w_mid, w_end = disturbance(t), disturbance(t + 0.5 * dt), disturbance(t + dt)
    k1 = state_derivative(x, tau, params, w_start)
    k2 = state_derivative(x + 0.5 * dt * k1, tau, params, w_mid)
    k3 = state_derivative(x + 0.5 * dt * k2, tau, params, w_mid)
    k4 = state_derivative(x + dt * k3, tau, params, w_end)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@functools.lru_cache(maxsize=32)
def rk4_period(params: HydroParams, substeps: int, disturbed: bool) -> ca.Function:
    """`substeps` steps of `rk4_step_disturbed` as one CasADi (SX) function, for the plant's period:

        [x (6), tau (2), t0 (s), h (s), scale, phase (s)]
            -> [x after the steps (6), X, Y after each step (2 substeps)]

    with the paper's disturbance scale * tau_w(t + phase) (or zero). The same operations in the same order as the numpy
    functions (checked bit for bit by test_dynamics), evaluated by CasADi's virtual machine at a
    fraction of the cost of the per-stage Python and small numpy arrays. One sub-step is built
    from Python and called symbolically `substeps` times (the same expression graph, built ~5x
    faster than term by term)."""
    sub_x, sub_t = ca.SX.sym("x", 6), ca.SX.sym("t0")
    tau_u, tau_r, h, scale, phase = (ca.SX.sym(name) for name in ("tau_u", "tau_r", "h", "scale", "phase"))

    def f(x, t):
        w = (tuple(scale * w for w in _disturbance_terms(t + phase, ca.cos, ca.sin)) if disturbed
             else (0.0, 0.0, 0.0))
        return _derivative_terms(x[2], x[3], x[4], x[5], tau_u, tau_r, w, params, ca.cos, ca.sin, ca.fabs)

    x = [sub_x[i] for i in range(6)]
    k1 = f(x, sub_t)
    k2 = f([a + 0.5 * h * b for a, b in zip(x, k1)], sub_t + 0.5 * h)
    k3 = f([a + 0.5 * h * b for a, b in zip(x, k2)], sub_t + 0.5 * h)
    k4 = f([a + h * b for a, b in zip(x, k3)], sub_t + h)
    x = [a + (h / 6.0) * (b1 + 2.0 * b2 + 2.0 * b3 + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
    substep = ca.Function("rk4_substep", [sub_x, sub_t, tau_u, tau_r, h, scale, phase], [ca.vertcat(*x)])

    arg = ca.SX.sym("arg", 12)
    x, positions = arg[:6], []
    for i in range(substeps):
        x = substep(x, arg[8] + i * arg[9], arg[6], arg[7], arg[9], arg[10], arg[11])
        positions += [x[0], x[1]]
    return ca.Function("rk4_period", [arg], [ca.vertcat(x, *positions)])


def steady_surge_speed(total_thrust: float, params: HydroParams) -> float:
    """Forward speed u > 0 where -(Xu + Xuu u) u = T (straight course, no disturbance)."""
    a, b = -params.Xuu, -params.Xu  # a u^2 + b u - T = 0
    if a == 0.0:
        return total_thrust / b
    return (-b + math.sqrt(b * b + 4.0 * a * total_thrust)) / (2.0 * a)


def _disturbance_terms(t, cos, sin):
    return (3.0 * cos(0.5 * t) * cos(t) + 1.5 * cos(0.5 * t) * sin(0.5 * t),
            0.6 * sin(0.1 * t),
            0.9 * sin(1.1 * t) * cos(0.3 * t))


def paper_disturbance(t: float) -> np.ndarray:
    """The paper's disturbance tau_w(t) in base_link (N, N, N m), t in seconds (SPEC §4)."""
    return np.array(_disturbance_terms(t, math.cos, math.sin))


def odometry_yaw(psi: float) -> float:
    """psi (rad) as an odometry message carries it: through its quaternion (z = sin psi/2,
    w = cos psi/2) read back with atan2, as every node reads the plant's yaw - so a core loop
    hands its controller and mission manager what the graph's nodes see, to the last bit."""
    z, w = math.sin(0.5 * psi), math.cos(0.5 * psi)
    return math.atan2(2.0 * (w * z + 0.0 * 0.0), w * w + 0.0 * 0.0 - 0.0 * 0.0 - z * z)


def odometry_view(state) -> np.ndarray:
    """The plant's state [x, y, psi, u, v, r] as an odometry message carries it (psi through the
    quaternion: odometry_yaw)."""
    x = np.array(state, dtype=float)
    x[2] = odometry_yaw(float(x[2]))
    return x
