"""Core model unit tests: steady surge speed, RK4 order, straight course."""
from __future__ import annotations

import math

import numpy as np
import pytest

from usv_core.dynamics import (paper_disturbance, rk4_step, rk4_step_disturbed, state_derivative,
                               steady_surge_speed, thrust_to_tau)
from usv_core.plant import PlantSimulator
from usv_core.vessel import load_vessel_config

VESSEL = load_vessel_config()
REAL = VESSEL.real_plant


def positive_root(total_thrust: float, xu: float, xuu: float) -> float:
    """Positive root of -(Xu + Xuu u) u = T, i.e. (-Xuu) u^2 + (-Xu) u - T = 0."""
    a, b, c = -xuu, -xu, -total_thrust
    return (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)


@pytest.mark.parametrize("thrust_each", [10.0, 35.0, 50.0, 100.0])
def test_steady_surge_speed_matches_the_quadratic_root(thrust_each):
    plant = PlantSimulator(VESSEL, disturbance_enabled=False)
    for _ in range(600):  # 60 s, many surge time constants (m11 / d11 ~ 1-4 s)
        plant.step([thrust_each, thrust_each], 0.1)
    expected = positive_root(2 * thrust_each, REAL.Xu, REAL.Xuu)
    u = plant.state[3]
    assert u == pytest.approx(expected, rel=0.01)
    assert steady_surge_speed(2 * thrust_each, REAL) == pytest.approx(expected, rel=1e-12)


def _integrate(step, x0, t_end: float, dt: float) -> np.ndarray:
    x = np.array(x0, dtype=float)
    n = round(t_end / dt)
    for i in range(n):
        x = step(x, i * dt, dt)
    return x


def _order_ratios(step, x0, t_end=8.0, dts=(0.4, 0.2, 0.1)):
    ref = _integrate(step, x0, t_end, 0.0025)
    errors = [np.linalg.norm(_integrate(step, x0, t_end, dt) - ref) for dt in dts]
    return [errors[i] / errors[i + 1] for i in range(len(errors) - 1)], errors


def test_rk4_error_shrinks_about_16x_when_the_step_halves():
    tau = thrust_to_tau([30.0, 70.0], VESSEL.thrusters)  # a steady turn to port
    x0 = [0.0, 0.0, 0.3, 0.6, 0.05, 0.02]               # u, v, r keep their sign: smooth |.| terms
    ratios, errors = _order_ratios(lambda x, t, dt: rk4_step(x, tau, REAL, dt), x0)
    assert all(e > 0 for e in errors)
    for r in ratios:
        assert 12.0 < r < 20.0, (ratios, errors)


def test_rk4_with_time_varying_disturbance_keeps_fourth_order():
    tau = thrust_to_tau([30.0, 70.0], VESSEL.thrusters)
    x0 = [0.0, 0.0, 0.3, 0.6, 0.05, 0.02]
    ratios, errors = _order_ratios(
        lambda x, t, dt: rk4_step_disturbed(x, tau, REAL, dt, t, paper_disturbance), x0)
    for r in ratios:
        assert 12.0 < r < 20.0, (ratios, errors)


def test_disturbed_step_with_constant_disturbance_equals_plain_rk4():
    tau = thrust_to_tau([40.0, 60.0], VESSEL.thrusters)
    x0 = np.array([1.0, 2.0, 0.5, 0.7, -0.1, 0.05])
    w = np.array([2.0, -0.5, 0.3])
    a = rk4_step(x0, tau, REAL, 0.1, w)
    b = rk4_step_disturbed(x0, tau, REAL, 0.1, 3.0, lambda t: w)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)


@pytest.mark.parametrize("psi0", [0.0, 0.7, -2.5])
def test_equal_thrusts_without_disturbance_keep_a_straight_course(psi0):
    plant = PlantSimulator(VESSEL, [3.0, -4.0, psi0, 0.0, 0.0, 0.0], disturbance_enabled=False)
    for _ in range(300):
        plant.step([60.0, 60.0], 0.1)
    x, y, psi, u, v, r = plant.state
    assert psi == pytest.approx(psi0, abs=1e-12)
    assert v == pytest.approx(0.0, abs=1e-12) and r == pytest.approx(0.0, abs=1e-12)
    # the position moved along the initial heading only
    d = np.array([x - 3.0, y + 4.0])
    heading = np.array([math.cos(psi0), math.sin(psi0)])
    cross = heading[0] * d[1] - heading[1] * d[0]
    assert abs(cross) < 1e-9
    assert d @ heading > 20.0  # ~30 s at ~0.84 m/s


def test_derivative_signs_follow_rep103():
    """A stronger right thruster turns the vessel counter-clockwise (positive yaw rate)."""
    tau = thrust_to_tau([0.0, 50.0], VESSEL.thrusters)
    assert tau[1] > 0
    d = state_derivative([0, 0, 0, 0, 0, 0], tau, REAL)
    assert d[5] > 0 and d[3] > 0


def test_disturbance_matches_the_paper_formula():
    t = 7.3
    w = paper_disturbance(t)
    assert w[0] == pytest.approx(3 * math.cos(0.5 * t) * math.cos(t) + 1.5 * math.cos(0.5 * t) * math.sin(0.5 * t))
    assert w[1] == pytest.approx(0.6 * math.sin(0.1 * t))
    assert w[2] == pytest.approx(0.9 * math.sin(1.1 * t) * math.cos(0.3 * t))


@pytest.mark.parametrize("disturbed, scale, phase", [(True, 1.0, 0.0), (False, 1.0, 0.0), (True, 0.7, 21.3)])
def test_period_function_is_bit_for_bit_the_per_step_rk4(disturbed, scale, phase):
    """The plant's period function (rk4_period), interpreted and compiled, does the numpy RK4's
    operations in its order, the disturbance's amplitude and phase factors included."""
    from usv_core.control.compiled import CFunction
    from usv_core.dynamics import rk4_period
    rng = np.random.default_rng(5)
    period = rk4_period(REAL, 10, disturbed)
    period_c = CFunction(period)  # what the plant calls: the same function compiled
    x = np.array([3.0, -2.0, 0.4, 0.7, -0.05, 0.02])
    for _ in range(50):
        tau = thrust_to_tau(rng.uniform(-50.0, 100.0, 2), VESSEL.thrusters)
        t0, h = float(rng.uniform(0.0, 500.0)), 0.01
        out = np.array(period(np.concatenate((x, tau, (t0, h, scale, phase)))).elements())
        np.testing.assert_array_equal(period_c(np.concatenate((x, tau, (t0, h, scale, phase))))[0], out)
        expected, positions = x, []
        for i in range(10):
            w = (lambda t: scale * paper_disturbance(t + phase)) if disturbed else (lambda t: np.zeros(3))
            expected = rk4_step_disturbed(expected, tau, REAL, h, t0 + i * h, w)
            positions.append(expected[:2])
        np.testing.assert_array_equal(out[:6], expected)
        np.testing.assert_array_equal(out[6:].reshape(10, 2), np.array(positions))
        x = expected
