"""RBF network (SPEC §5): online learning cuts the nominal model's one-step error; forgetting."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from usv_core.control.model import NominalModel
from usv_core.control.rbf import RBFConfig, RBFError, RBFNetwork
from usv_core.params import load_config
from usv_core.faults import FaultKind, FaultState, Thruster, ThrusterFault
from usv_core.plant import PlantSimulator
from usv_core.vessel import load_vessel_config

VESSEL = load_vessel_config()
MODEL = NominalModel(VESSEL.nominal_model, VESSEL.thrusters)
DT = 0.1


def excitation(seed: int, duration: float, faults: FaultState | None = None):
    """Transitions of the REAL plant under seeded piecewise-constant thrusts (2 s each), with
    features q and the nominal model's one-step velocity error target y (m/s^2)."""
    rng = np.random.default_rng(seed)
    plant = PlantSimulator(VESSEL, [0, 0, 0, 0.5, 0, 0], disturbance_enabled=False)
    if faults is not None:
        plant.set_faults(faults)
    qs, ys = [], []
    for k in range(int(round(duration / DT))):
        if k % 20 == 0:
            base, diff = rng.uniform(10, 80), rng.uniform(-30, 30)
            thrust = np.clip([base - diff, base + diff], -50, 100)
        x = plant.state
        plant.step(thrust, DT)
        predicted = np.asarray(MODEL.step(x, thrust, [1, 1], DT)).ravel()
        qs.append(np.r_[x[3:], thrust])
        ys.append((plant.state[3:] - predicted[3:]) / DT)
    return np.array(qs), np.array(ys)


def train(net: RBFNetwork, data) -> None:
    for q, y in zip(*data):
        net.train(q, y, DT)


def error_ratio(net: RBFNetwork, data) -> float:
    """RMS one-step error with the network / RMS error of the nominal model alone."""
    q, y = data
    return float(np.sqrt(np.mean((y - net.predict(q)) ** 2)) / np.sqrt(np.mean(y ** 2)))


def test_short_excitation_halves_the_one_step_prediction_error_on_fresh_data():
    net = RBFNetwork()  # default size, RLS
    train(net, excitation(seed=1, duration=60.0))
    fresh = excitation(seed=2, duration=30.0)  # another trajectory, weights frozen
    ratio = error_ratio(net, fresh)
    assert ratio <= 0.5, f"network left {ratio:.0%} of the nominal model's one-step error"


def test_forgetting_tracks_a_changed_plant():
    fault = FaultState().with_fault(ThrusterFault(Thruster.RIGHT, FaultKind.PROPORTIONAL, effectiveness=0.5))
    healthy, faulty, faulty_test = (excitation(1, 60.0), excitation(3, 40.0, fault),
                                    excitation(4, 30.0, fault))
    ratios = {}
    for forgetting in (0.995, 1.0):
        net = RBFNetwork(RBFConfig(forgetting=forgetting))
        train(net, healthy)
        train(net, faulty)
        ratios[forgetting] = error_ratio(net, faulty_test)
    assert ratios[0.995] < 0.5
    assert ratios[0.995] < ratios[1.0]


def test_gradient_rule_reduces_the_error_too():
    net = RBFNetwork(RBFConfig(rule="gradient", learning_rate=1.0))
    data = excitation(1, 60.0)
    before = error_ratio(net, data)
    train(net, data)
    assert before == pytest.approx(1.0)
    assert error_ratio(net, data) < 0.99


def test_symbolic_output_equals_the_numeric_one():
    net = RBFNetwork(RBFConfig(num_centres=7))
    net.W = np.random.default_rng(0).normal(size=net.W.shape)
    q = ca.SX.sym("q", 5)
    w = ca.SX.sym("W", net.num_weights, 3)
    f = ca.Function("nn", [q, w], [net.symbolic(q, w)])
    for sample in ([0.8, 0.0, 0.0, 40.0, 40.0], [0.2, -0.1, 0.3, -20.0, 90.0]):
        np.testing.assert_allclose(np.asarray(f(sample, net.W)).ravel(), net.predict(sample), rtol=1e-12)
    # weights_flat is CasADi's column-major layout of W
    np.testing.assert_array_equal(np.asarray(ca.DM(net.W)).flatten(order="F"), net.weights_flat())


def test_untrained_network_is_zero_and_bias_only_fits_a_constant():
    net = RBFNetwork(RBFConfig(num_centres=3))
    assert np.all(net.predict([0.5, 0, 0, 30, 30]) == 0.0)
    for _ in range(200):
        net.train([0.5, 0.0, 0.0, 30.0, 30.0], [0.01, -0.02, 0.03], DT)
    np.testing.assert_allclose(net.predict([0.5, 0, 0, 30, 30]), [0.01, -0.02, 0.03], atol=1e-6)


def test_buffer_is_bounded_and_residual_is_the_apriori_velocity_error():
    net = RBFNetwork(RBFConfig(buffer_size=10))
    first = net.train([0.5, 0, 0, 30, 30], [0.02, 0.0, 0.0], DT)
    np.testing.assert_allclose(first, [0.02, 0.0, 0.0])   # a-priori error of an untrained net
    assert net.residual() == pytest.approx(np.sqrt(np.mean(np.square([0.02 * DT, 0, 0]))))
    for _ in range(50):
        net.train([0.5, 0, 0, 30, 30], [0.02, 0.0, 0.0], DT)
    assert len(net.buffer) == 10
    assert net.residual() < 1e-4


def test_non_finite_sample_is_refused_and_leaves_the_weights():
    net = RBFNetwork()
    net.train([0.5, 0, 0, 30, 30], [0.01, 0.0, 0.0], DT)
    w = net.W.copy()
    with pytest.raises(RBFError, match="finite"):
        net.train([0.5, np.nan, 0, 30, 30], [0.01, 0.0, 0.0], DT)
    with pytest.raises(RBFError, match="dt"):
        net.train([0.5, 0, 0, 30, 30], [0.01, 0.0, 0.0], 0.0)
    np.testing.assert_array_equal(net.W, w)


def test_halton_centres_are_seeded():
    a, b, c = (RBFNetwork(RBFConfig(seed=s)).centres for s in (5, 5, 6))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert a.shape == (RBFConfig().num_centres, 5) and np.all(np.abs(a) <= 1.0)


def test_explicit_centres_are_used():
    centres = [0.0] * 5 + [0.5] * 5
    net = RBFNetwork(RBFConfig(num_centres=2, centres=tuple(centres)))
    np.testing.assert_array_equal(net.centres, np.reshape(centres, (2, 5)))


@pytest.mark.parametrize("values, field", [
    ({"num_centres": 0}, "num_centres"),
    ({"width": -1.0}, "width"),
    ({"feature_low": (0, 0, 0, 0, 0), "feature_high": (1, 1, 1, 1, 0)}, "feature_high"),
    ({"centres": (0.0, 1.0)}, "centres"),
    ({"rule": "adam"}, "rule"),
    ({"rule": "gradient", "learning_rate": 2.5}, "learning_rate"),
    ({"forgetting": 1.2}, "forgetting"),
    ({"buffer_size": 0}, "buffer_size"),
    ({"momentum": 0.9}, "momentum"),
])
def test_invalid_configuration_is_refused_naming_the_field(values, field):
    with pytest.raises(RBFError, match=field):
        load_config(RBFConfig, values, RBFError)


def test_jacobian_matches_central_differences_of_the_prediction():
    net = RBFNetwork()
    train(net, excitation(seed=3, duration=30.0))
    q = np.array([0.7, 0.02, -0.01, 35.0, 42.0])
    steps = np.array([1e-4, 1e-4, 1e-4, 1e-3, 1e-3])
    fd = np.column_stack([(net.predict(q + np.eye(5)[i] * steps[i]) - net.predict(q - np.eye(5)[i] * steps[i]))
                          / (2 * steps[i]) for i in range(5)])
    assert np.abs(fd).max() > 0.0
    np.testing.assert_allclose(net.jacobian(q), fd, rtol=1e-5, atol=1e-9)


def test_bias_drift_grows_only_the_bias_covariance_and_zero_leaves_rls_unchanged():
    data = excitation(seed=4, duration=5.0)
    plain, zero, drift = (RBFNetwork(RBFConfig(bias_drift=b)) for b in (0.0, 0.0, 0.5))
    for net in (plain, zero, drift):
        train(net, data)
    # bias_drift = 0 is the plain RLS recursion, reproduced here step by step
    ref = RBFNetwork()
    for q, y in zip(*data):
        phi = ref.regressor(q)
        err = y - phi @ ref.W
        p_phi = ref.P @ phi
        gain = p_phi / (ref.config.forgetting + phi @ p_phi)
        ref.W = ref.W + np.outer(gain, err)
        P = ref.P - np.outer(gain, p_phi)
        ref.P = 0.5 * (P + P.T) / ref.config.forgetting
    np.testing.assert_array_equal(zero.W, plain.W)
    np.testing.assert_allclose(plain.W, ref.W, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(plain.P, ref.P, rtol=1e-9, atol=1e-9)
    assert drift.P[-1, -1] > plain.P[-1, -1]
    assert not np.array_equal(drift.W, plain.W)
