"""What the RBF network should learn, and what it did: the true model error and its slopes.

The network's training target is the one-step velocity error of the nominal model,
y = (nu_{k+1} - F_nom(x_k, T_k; dt)_nu) / dt (rbf.py). Without disturbance the real plant makes
nu_{k+1} = F_real(x_k, T_k; dt)_nu, so the error the network should learn is

    e(q) = (F_real(x, T; dt) - F_nom(x, T; dt))_nu / dt,      q = [u, v, r, T_l, T_r]

(F_real: the plant's RK4 at `substeps` steps per dt with the real coefficients of Table 2,
F_nom: the controller's RK4 step with the nominal ones). Its slopes de/dT_l, de/dT_r in the yaw
row are the model error's yaw authority: arm * (1/m33_real - 1/m33_nom) per N, about -/+0.0046
rad/s^2 per N for the vessel of SPEC §4. `learned_slopes` reads the same numbers off a trained
network (its analytic Jacobian), so the two can be compared at one operating point.
"""
from __future__ import annotations

import numpy as np

from usv_core.control.model import NominalModel
from usv_core.control.rbf import N_FEATURES, RBFNetwork
from usv_core.dynamics import rk4_step, thrust_to_tau
from usv_core.vessel import VesselConfig

#: Row of nn / e for the yaw acceleration, columns of the thrust features.
YAW, T_LEFT, T_RIGHT = 2, 3, 4


def model_error(vessel: VesselConfig, q, dt: float = 0.1, substeps: int = 10) -> np.ndarray:
    """e(q) (m/s^2, m/s^2, rad/s^2) of the module docstring, for the features q (5,)."""
    q = np.asarray(q, float).reshape(N_FEATURES)
    x = np.concatenate([[0.0, 0.0, 0.0], q[:3]])
    tau = thrust_to_tau(q[3:], vessel.thrusters)
    real = x
    for _ in range(substeps):
        real = rk4_step(real, tau, vessel.real_plant, dt / substeps)
    nominal = NominalModel(vessel.nominal_model, vessel.thrusters)
    nom = np.array(nominal.step(x, q[3:], np.ones(2), dt)).reshape(-1)
    return (real[3:] - nom[3:]) / dt


def model_error_jacobian(vessel: VesselConfig, q, dt: float = 0.1, step: float = 1.0) -> np.ndarray:
    """d e / d q (3 x 5) by central differences (`step` in each feature's unit x 1e-2 for the
    velocities, N for the thrusts)."""
    q = np.asarray(q, float).reshape(N_FEATURES)
    steps = np.array([1e-2, 1e-2, 1e-2, 1.0, 1.0]) * step
    cols = []
    for i in range(N_FEATURES):
        dq = np.zeros(N_FEATURES)
        dq[i] = steps[i]
        cols.append((model_error(vessel, q + dq, dt) - model_error(vessel, q - dq, dt)) / (2 * steps[i]))
    return np.column_stack(cols)


def learned_slopes(network: RBFNetwork, q) -> np.ndarray:
    """[d nn_r / d T_l, d nn_r / d T_r] (rad/s^2 per N) of the trained network at q."""
    return network.jacobian(q)[YAW, [T_LEFT, T_RIGHT]]


def true_slopes(vessel: VesselConfig, q, dt: float = 0.1) -> np.ndarray:
    """[d e_r / d T_l, d e_r / d T_r] (rad/s^2 per N) of the true model error at q."""
    return model_error_jacobian(vessel, q, dt)[YAW, [T_LEFT, T_RIGHT]]
