"""The controller's prediction model: the nominal 3-DOF vessel model in CasADi (SPEC §4, §5).

Same equations as `usv_core.dynamics` (the numpy model the plant integrates), written
symbolically so the MPC can differentiate them:

    X' = u cos psi - v sin psi,   Y' = u sin psi + v cos psi,   psi' = r
    u' = (tau_u - d11 u + m22 v r) / m11
    v' = (-d22 v - m11 u r) / m22
    r' = (tau_r - d33 r + (m11 - m22) u v) / m33
    d11 = -(Xu + Xuu |u|_s),  d22 = -(Yv + Yvv |v|_s),  d33 = -(Nr + Nrr |r|_s)

with the smooth absolute value |a|_s = sqrt(a^2 + eps^2) so the drag terms are twice
differentiable at zero speed (eps = `abs_eps`, default 1e-3 in the unit of a).

Discretisation: one classical RK4 step of `dt` seconds with the thrust held (zero-order hold),
the same scheme the plant uses (the plant takes several sub-steps per control period).

The thrust enters through the fault-tolerant strategy's effectiveness vector lam = [lam_l, lam_r]
(paper eq. 31: u_f = [T_h, lam T_f]); lam = [1, 1] is the healthy/traditional model.
"""
from __future__ import annotations

import casadi as ca

from usv_core.vessel import HydroParams, ThrusterParams

NX = 6   # state [X, Y, psi, u, v, r]
NU = 2   # input [T_l, T_r] (N)
VELOCITY_STATES = (3, 4, 5)  # the rows B_d selects: u, v, r
DEFAULT_ABS_EPS = 1e-3


def smooth_abs(a, eps: float = DEFAULT_ABS_EPS):
    """sqrt(a^2 + eps^2): |a| within eps, smooth at zero."""
    return ca.sqrt(a * a + eps * eps)


def continuous_dynamics(state, thrust, params: HydroParams, thrusters: ThrusterParams,
                        abs_eps: float = DEFAULT_ABS_EPS):
    """dx/dt (CasADi expression) for state [X, Y, psi, u, v, r] and thrust [T_l, T_r] (N)."""
    psi, u, v, r = state[2], state[3], state[4], state[5]
    t_l, t_r = thrust[0], thrust[1]
    tau_u = t_l + t_r
    tau_r = thrusters.arm * (t_r - t_l)
    p = params
    d11 = -(p.Xu + p.Xuu * smooth_abs(u, abs_eps))
    d22 = -(p.Yv + p.Yvv * smooth_abs(v, abs_eps))
    d33 = -(p.Nr + p.Nrr * smooth_abs(r, abs_eps))
    return ca.vertcat(
        u * ca.cos(psi) - v * ca.sin(psi),
        u * ca.sin(psi) + v * ca.cos(psi),
        r,
        (tau_u - d11 * u + p.m22 * v * r) / p.m11,
        (-d22 * v - p.m11 * u * r) / p.m22,
        (tau_r - d33 * r + (p.m11 - p.m22) * u * v) / p.m33,
    )


def rk4(f, state, thrust, dt):
    """One RK4 step of `dt` (s) of x' = f(x, thrust) with the thrust held."""
    k1 = f(state, thrust)
    k2 = f(state + 0.5 * dt * k1, thrust)
    k3 = f(state + 0.5 * dt * k2, thrust)
    k4 = f(state + dt * k3, thrust)
    return state + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)


class NominalModel:
    """The nominal vessel model and its RK4 discretisation as CasADi Functions.

    * `f(x, T)`            -> dx/dt
    * `step(x, T, lam, dt)` -> x after dt seconds with delivered thrust lam .* T (eq. 31)
    """

    def __init__(self, params: HydroParams, thrusters: ThrusterParams,
                 abs_eps: float = DEFAULT_ABS_EPS):
        if not abs_eps > 0.0:
            raise ValueError(f"abs_eps must be > 0, got {abs_eps}")
        self.params = params
        self.thrusters = thrusters
        self.abs_eps = abs_eps
        x = ca.SX.sym("x", NX)
        t = ca.SX.sym("T", NU)
        lam = ca.SX.sym("lam", NU)
        dt = ca.SX.sym("dt")
        xdot = continuous_dynamics(x, t, params, thrusters, abs_eps)
        self.f = ca.Function("f_nom", [x, t], [xdot], ["x", "T"], ["xdot"])
        x_next = rk4(lambda xx, tt: continuous_dynamics(xx, tt, params, thrusters, abs_eps),
                     x, lam * t, dt)
        self.step = ca.Function("F_nom", [x, t, lam, dt], [x_next], ["x", "T", "lam", "dt"], ["x_next"])
