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

import math
from typing import Callable

import numpy as np

from usv_core.vessel import HydroParams, ThrusterParams

STATE_NAMES = ("x", "y", "psi", "u", "v", "r")


def thrust_to_tau(thrust, thrusters: ThrusterParams) -> np.ndarray:
    """[T_l, T_r] (N) -> [tau_u (N), tau_r (N m)]."""
    t_l, t_r = float(thrust[0]), float(thrust[1])
    return np.array([t_l + t_r, thrusters.arm * (t_r - t_l)])


def state_derivative(state, tau, params: HydroParams, tau_w=(0.0, 0.0, 0.0)) -> np.ndarray:
    """dx/dt of the 3-DOF model for body forces tau = [tau_u, tau_r] and disturbance tau_w."""
    _, _, psi, u, v, r = state
    tau_u, tau_r = tau
    p = params
    d11 = -(p.Xu + p.Xuu * abs(u))
    d22 = -(p.Yv + p.Yvv * abs(v))
    d33 = -(p.Nr + p.Nrr * abs(r))
    c, s = math.cos(psi), math.sin(psi)
    return np.array([
        u * c - v * s,
        u * s + v * c,
        r,
        (tau_u - d11 * u + p.m22 * v * r + tau_w[0]) / p.m11,
        (-d22 * v - p.m11 * u * r + tau_w[1]) / p.m22,
        (tau_r - d33 * r + (p.m11 - p.m22) * u * v + tau_w[2]) / p.m33,
    ])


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


def steady_surge_speed(total_thrust: float, params: HydroParams) -> float:
    """Forward speed u > 0 where -(Xu + Xuu u) u = T (straight course, no disturbance)."""
    a, b = -params.Xuu, -params.Xu  # a u^2 + b u - T = 0
    if a == 0.0:
        return total_thrust / b
    return (-b + math.sqrt(b * b + 4.0 * a * total_thrust)) / (2.0 * a)


def paper_disturbance(t: float) -> np.ndarray:
    """The paper's disturbance tau_w(t) in base_link (N, N, N m), t in seconds (SPEC §4)."""
    return np.array([
        3.0 * math.cos(0.5 * t) * math.cos(t) + 1.5 * math.cos(0.5 * t) * math.sin(0.5 * t),
        0.6 * math.sin(0.1 * t),
        0.9 * math.sin(1.1 * t) * math.cos(0.3 * t),
    ])


def odometry_yaw(psi: float) -> float:
    """psi (rad) as an odometry message carries it: through its quaternion (z = sin psi/2,
    w = cos psi/2) read back with atan2, as every node reads the plant's yaw - so a core loop
    hands its controller and mission manager what the graph's nodes see, to the last bit."""
    z, w = math.sin(0.5 * psi), math.cos(0.5 * psi)
    return math.atan2(2.0 * (w * z + 0.0 * 0.0), w * w + 0.0 * 0.0 - 0.0 * 0.0 - z * z)
