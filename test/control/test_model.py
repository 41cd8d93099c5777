"""The controller's CasADi nominal model agrees with the numpy model the plant integrates."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from usv_core.control.model import NominalModel, smooth_abs
from usv_core.dynamics import rk4_step, state_derivative, thrust_to_tau
from usv_core.vessel import load_vessel_config

VESSEL = load_vessel_config()
MODEL = NominalModel(VESSEL.nominal_model, VESSEL.thrusters)


def random_states(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-50, 50, n), rng.uniform(-50, 50, n), rng.uniform(-4, 4, n),
                            rng.uniform(-0.5, 1.5, n), rng.uniform(-0.4, 0.4, n), rng.uniform(-0.4, 0.4, n)])


def test_continuous_dynamics_match_the_numpy_model():
    rng = np.random.default_rng(1)
    for x in random_states(50):
        thrust = rng.uniform(-50, 100, 2)
        expected = state_derivative(x, thrust_to_tau(thrust, VESSEL.thrusters), VESSEL.nominal_model)
        got = np.asarray(MODEL.f(x, thrust)).ravel()
        # smooth |a| = sqrt(a^2 + eps^2) differs from |a| by < eps^2 / (2|a|): tiny away from zero
        np.testing.assert_allclose(got, expected, rtol=1e-4, atol=1e-5)


def test_rk4_step_matches_the_numpy_rk4_step():
    rng = np.random.default_rng(2)
    for x in random_states(30, seed=3):
        thrust = rng.uniform(-50, 100, 2)
        expected = rk4_step(x, thrust_to_tau(thrust, VESSEL.thrusters), VESSEL.nominal_model, 0.1)
        got = np.asarray(MODEL.step(x, thrust, [1.0, 1.0], 0.1)).ravel()
        np.testing.assert_allclose(got, expected, rtol=1e-4, atol=1e-6)


def test_effectiveness_scales_the_delivered_thrust():
    x = np.array([1.0, 2.0, 0.3, 0.7, 0.05, -0.02])
    scaled = np.asarray(MODEL.step(x, [60.0, 80.0], [1.0, 0.5], 0.1)).ravel()
    direct = np.asarray(MODEL.step(x, [60.0, 40.0], [1.0, 1.0], 0.1)).ravel()
    np.testing.assert_allclose(scaled, direct, rtol=1e-12, atol=1e-12)


def test_straight_course_stays_straight_and_thrust_difference_turns_left():
    x = np.array([0.0, 0.0, 0.0, 0.8, 0.0, 0.0])
    straight = np.asarray(MODEL.step(x, [40.0, 40.0], [1, 1], 0.1)).ravel()
    assert straight[1] == pytest.approx(0.0, abs=1e-12) and straight[5] == pytest.approx(0.0, abs=1e-12)
    turning = np.asarray(MODEL.step(x, [30.0, 50.0], [1, 1], 0.1)).ravel()
    assert turning[5] > 0.0  # REP-103: right thrust > left thrust yaws counter-clockwise


def test_smooth_abs_is_differentiable_at_zero():
    a = ca.SX.sym("a")
    f = ca.Function("f", [a], [smooth_abs(a, 1e-3), ca.jacobian(smooth_abs(a, 1e-3), a),
                               ca.hessian(smooth_abs(a, 1e-3), a)[0]])
    value, slope, curvature = (float(v) for v in f(0.0))
    assert value == pytest.approx(1e-3)
    assert slope == 0.0 and np.isfinite(curvature)
    assert float(f(2.0)[0]) == pytest.approx(2.0, abs=1e-6)


def test_jacobian_of_the_step_is_finite_at_rest():
    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", 2)
    jac = ca.Function("j", [x, u], [ca.jacobian(MODEL.step(x, u, [1, 1], 0.1), ca.vertcat(x, u))])
    assert np.all(np.isfinite(np.asarray(jac(np.zeros(6), np.zeros(2)))))


def test_non_positive_abs_eps_is_refused():
    with pytest.raises(ValueError, match="abs_eps"):
        NominalModel(VESSEL.nominal_model, VESSEL.thrusters, abs_eps=0.0)
