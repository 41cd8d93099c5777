"""Residual generation on the nominal model, and its calibration while the thrusters are healthy
(steps 1-2 of the fault estimator; usv_core.fault_estimation).

Residual (SPEC §4, nominal row of Table 2). Over one control period [t0, t1] the nominal model,
read as an inverse dynamics with the midpoint rule (m = the period's mean of each velocity),
gives the generalised force that explains the measured change of the velocities:

    tau_u_hat = m11 (u1 - u0) / dt + d11(u_m) u_m - m22 v_m r_m
    tau_r_hat = m33 (r1 - r0) / dt + d33(r_m) r_m - (m11 - m22) u_m v_m

and the residual is the part the commanded thrust does not explain:

    e = tau_hat - B T_cmd,   B T = [T_l + T_r, l (T_r - T_l)]   (N, N m)

(A model's one-step prediction error, which is what the controller's network learns from, would
shrink a thrust deficit by the drag's response within the step, ~5 % at cruise; the inverse
dynamics does not.) A thruster delivering T_i - delta_i instead of T_i shifts e by -B_i delta_i,
B_l = [1, -l], B_r = [1, l]; B is invertible, so each thruster's deficit is observed on its own:

    deficit = -B^-1 (e - e_cal):  left (-(e_u - e_r / l) / 2), right (-(e_u + e_r / l) / 2).

Calibration. With healthy thrusters e is the plant-model mismatch plus the disturbance. The
mismatch of Table 2 is linear in the mass and damping errors (e_u = dm11 u' + dXu u + dXuu u|u|
+ dm22 v r + tau_wu, likewise in yaw), and the paper's disturbance is a sum of sinusoids (surge
0.5, 1.0, 1.5 rad/s; yaw 0.8, 1.4 rad/s; common period 2 pi / 0.1 = 62.8 s), the line spectrum
a dynamic-positioning wave filter assumes known. So each channel is regressed on

    surge  [1, u, u|u|, u', v r, sin(w t), cos(w t) for w in the surge frequencies]
    yaw    [1, r, r|r|, r', u v, sin(w t), cos(w t) for w in the yaw frequencies]

(u' = (u1 - u0) / dt, values at the period's midpoint) by exponentially weighted least squares
with a small ridge towards zero (the nominal model): `memory` s of data, so the few periods
between a fault's onset and its suspicion move the correction by a fraction of a newton. The
caller updates it only while no fault is believed or suspected: it is frozen otherwise, so a
fault is never learned as a model error.
"""
from __future__ import annotations

import math

import numpy as np

from usv_core.vessel import HydroParams, ThrusterParams


def generalised_force(nu0, nu1, dt: float, p: HydroParams) -> np.ndarray:
    """[tau_u (N), tau_r (N m)] that explains the change nu0 -> nu1 ([u, v, r]) over dt s."""
    u, v, r = (0.5 * (a + b) for a, b in zip(nu0, nu1))
    d11 = -(p.Xu + p.Xuu * abs(u))
    d33 = -(p.Nr + p.Nrr * abs(r))
    return np.array([p.m11 * (nu1[0] - nu0[0]) / dt + d11 * u - p.m22 * v * r,
                     p.m33 * (nu1[2] - nu0[2]) / dt + d33 * r - (p.m11 - p.m22) * u * v])


def thrust_force(thrust, thrusters: ThrusterParams) -> np.ndarray:
    """B T = [T_l + T_r (N), l (T_r - T_l) (N m)]."""
    return np.array([thrust[0] + thrust[1], thrusters.arm * (thrust[1] - thrust[0])])


def thruster_deficits(residual, thrusters: ThrusterParams) -> np.ndarray:
    """[delta_l, delta_r] (N): the thrust each thruster failed to deliver, -B^-1 residual."""
    e_u, e_r = residual
    return np.array([-(e_u - e_r / thrusters.arm) / 2.0, -(e_u + e_r / thrusters.arm) / 2.0])


def regressors(nu0, nu1, t_mid: float, dt: float, surge_frequencies, yaw_frequencies):
    """(phi_surge, phi_yaw): the calibration's regressors of one transition (module docstring)."""
    u, v, r = (0.5 * (a + b) for a, b in zip(nu0, nu1))
    surge = [1.0, u, u * abs(u), (nu1[0] - nu0[0]) / dt, v * r]
    yaw = [1.0, r, r * abs(r), (nu1[2] - nu0[2]) / dt, u * v]
    for w in surge_frequencies:
        surge += [math.sin(w * t_mid), math.cos(w * t_mid)]
    for w in yaw_frequencies:
        yaw += [math.sin(w * t_mid), math.cos(w * t_mid)]
    return np.array(surge), np.array(yaw)


class Calibration:
    """The residual's correction e_cal = [phi_u . theta_u, phi_r . theta_r], theta by
    exponentially weighted ridge least squares (memory `memory` s)."""

    def __init__(self, n_surge: int, n_yaw: int, memory: float, ridge: float):
        self.memory, self.ridge = float(memory), float(ridge)
        self._gram = [np.zeros((n, n)) for n in (n_surge, n_yaw)]
        self._moment = [np.zeros(n) for n in (n_surge, n_yaw)]
        self.theta = [np.zeros(n) for n in (n_surge, n_yaw)]
        self.samples = 0

    def correction(self, phi_surge, phi_yaw) -> np.ndarray:
        """The mismatch and disturbance the calibration predicts for these regressors."""
        return np.array([phi_surge @ self.theta[0], phi_yaw @ self.theta[1]])

    def update(self, phi_surge, phi_yaw, residual, dt: float) -> None:
        """Learn one healthy transition's residual (weights decay by exp(-dt / memory))."""
        decay = math.exp(-dt / self.memory)
        for i, (phi, e) in enumerate(((phi_surge, residual[0]), (phi_yaw, residual[1]))):
            self._gram[i] = decay * self._gram[i] + np.outer(phi, phi)
            self._moment[i] = decay * self._moment[i] + phi * e
            self.theta[i] = np.linalg.solve(self._gram[i] + self.ridge * np.eye(len(phi)), self._moment[i])
        self.samples += 1
