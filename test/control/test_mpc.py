"""The tracking MPC: formulation (converged solvers agree), bounds, warm start, input checks."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from usv_core.control.model import NominalModel
from usv_core.control.mpc import MPCConfig, MPCError, MPCWeights, TrackingMPC
from usv_core.control.rbf import RBFConfig, RBFNetwork
from usv_core.control.reference import ReferenceGenerator, StraightLine
from usv_core.vessel import load_vessel_config

VESSEL = load_vessel_config()
MODEL = NominalModel(VESSEL.nominal_model, VESSEL.thrusters)
LO, HI = np.array([-50.0, -50.0]), np.array([100.0, 100.0])


def problem(state, heading=0.0):
    ref = ReferenceGenerator(StraightLine([0, 0], heading)).horizon(state, 20, 0.1)
    return ref.xy, ref.tangent, ref.speed


def solve(mpc, state, lam=(1, 1), lo=LO, hi=HI, u_prev=(0, 0), weights=None):
    return mpc.solve(state, *problem(state), lam, lo, hi, u_prev, weights)


OFF_LINE = np.array([0.0, 5.0, 0.0, 0.5, 0.0, 0.0])   # S3's start: bounds are active


def test_gauss_newton_sqp_and_ipopt_find_the_same_optimum():
    gn = solve(TrackingMPC(MODEL, MPCConfig(solver="gn_sqp", max_iter=50, tol=1e-9)), OFF_LINE)
    ip = solve(TrackingMPC(MODEL, MPCConfig(solver="ipopt", tol=1e-10)), OFF_LINE)
    sq = solve(TrackingMPC(MODEL, MPCConfig(solver="sqp", max_iter=50)), OFF_LINE)
    assert gn.ok and ip.ok and sq.ok, (gn.status, ip.status, sq.status)
    assert gn.cost == pytest.approx(ip.cost, rel=1e-4)
    assert sq.cost == pytest.approx(ip.cost, rel=1e-4)
    np.testing.assert_allclose(gn.inputs, ip.inputs, atol=0.5)  # N
    # the plan respects the bounds and starts at the measured state
    assert np.all(gn.inputs >= LO - 1e-6) and np.all(gn.inputs <= HI + 1e-6)
    np.testing.assert_allclose(gn.states[0], OFF_LINE, atol=1e-9)
    # 5 m left of the line heading along it: the plan turns right (clockwise), i.e. T_l > T_r first
    assert gn.inputs[0, 0] > gn.inputs[0, 1]


def test_real_time_iteration_tracks_the_converged_optimum_in_closed_loop():
    """Along a closed-loop approach to the line, the one-QP-per-step command stays close to the
    fully converged optimum for the same measured state (the RTI's premise)."""
    from usv_core.plant import PlantSimulator
    rti = TrackingMPC(MODEL, MPCConfig(solver="gn_rti"))
    exact = TrackingMPC(MODEL, MPCConfig(solver="gn_sqp", max_iter=50, tol=1e-8))
    plant = PlantSimulator(VESSEL, OFF_LINE, disturbance_enabled=False)
    u_prev = np.zeros(2)
    gaps = []
    for k in range(150):
        x = plant.state
        a = solve(rti, x, u_prev=u_prev)
        b = solve(exact, x, u_prev=u_prev)
        assert a.ok and b.ok
        if k >= 10:  # after the cold start
            gaps.append(np.abs(a.thrust - b.thrust).max())
        plant.step(a.thrust, 0.1)
        u_prev = a.thrust
    assert np.median(gaps) < 0.1 and np.max(gaps) < 2.0, (np.median(gaps), np.max(gaps))  # N


def test_each_rti_step_is_one_qp():
    mpc = TrackingMPC(MODEL, MPCConfig(solver="gn_rti"))
    sol = solve(mpc, OFF_LINE)
    assert sol.ok and sol.iterations == 1 and sol.solve_time > 0


def test_reduced_bounds_are_respected():
    mpc = TrackingMPC(MODEL)
    sol = solve(mpc, OFF_LINE, lo=np.array([-50.0, -50.0]), hi=np.array([100.0, 50.0]))
    assert sol.ok and sol.inputs[:, 1].max() <= 50.0 + 1e-6


def test_yaw_wrap_in_the_measurement_does_not_break_the_warm_start():
    mpc = TrackingMPC(MODEL)
    state = np.array([0.0, 0.0, math.pi - 0.02, 0.8, 0.0, 0.0])
    first = mpc.solve(state, *problem(state, heading=math.pi), (1, 1), LO, HI, (40, 40))
    wrapped = state.copy()
    wrapped[2] = -math.pi + 0.01   # the odometry's yaw jumps by -2 pi
    second = mpc.solve(wrapped, *problem(wrapped, heading=math.pi), (1, 1), LO, HI, first.thrust)
    assert first.ok and second.ok, second.status
    assert abs(second.thrust[0] - first.thrust[0]) < 10 and abs(second.thrust[1] - first.thrust[1]) < 10


def test_network_weights_enter_the_prediction():
    net = RBFNetwork()
    mpc = TrackingMPC(MODEL, MPCConfig(solver="gn_sqp", max_iter=30), net)
    state = np.array([0.0, 0.0, 0.0, 0.8, 0.0, 0.0])
    cruise = (40.0, 40.0)
    zero = solve(mpc, state, u_prev=cruise, weights=net.weights_flat())
    w = np.zeros_like(net.W)
    w[-1, 0] = -0.2  # bias: the plant decelerates 0.2 m/s^2 more than the nominal model says
    mpc.reset()
    slower = solve(mpc, state, u_prev=cruise, weights=w.flatten(order="F"))
    assert zero.ok and slower.ok
    # it pushes harder to hold the speed (0.2 m/s^2 x m11 = 28 N more in steady state)
    assert slower.thrust.sum() > zero.thrust.sum() + 10.0
    assert slower.states[-1, 3] < zero.states[-1, 3] + 1e-3


@pytest.mark.parametrize("feature", ["delivered", "commanded"])
def test_network_sees_the_thrust_of_its_feature_choice_under_a_proportional_fault(feature):
    """Eq. 31 makes u_f = lam .* u the model's input: by default the network is evaluated on it
    too, so its correction stays where it was learned (on delivered thrust) when a fault halves a
    thruster; `thrust_feature: commanded` evaluates it on the command instead."""
    net = RBFNetwork(RBFConfig(thrust_feature=feature))
    net.W = np.random.default_rng(3).normal(0.0, 0.05, net.W.shape)
    mpc = TrackingMPC(MODEL, MPCConfig(solver="gn_sqp", max_iter=50), net)
    state = np.array([0.0, 0.5, 0.0, 0.8, 0.0, 0.0])
    lam = np.array([0.5, 1.0])
    sol = solve(mpc, state, lam=lam, u_prev=(60.0, 40.0), weights=net.weights_flat())
    assert sol.ok, sol.status
    x0, u0, dt = sol.states[0], sol.inputs[0], 0.1
    nominal = np.asarray(MODEL.step(x0, u0, lam, dt)).reshape(-1)
    delivered = nominal[3:] + dt * net.predict(np.concatenate([x0[3:], lam * u0]))
    commanded = nominal[3:] + dt * net.predict(np.concatenate([x0[3:], u0]))
    used, other = (delivered, commanded) if feature == "delivered" else (commanded, delivered)
    np.testing.assert_allclose(sol.states[1, 3:], used, atol=1e-6)
    assert np.max(np.abs(sol.states[1, 3:] - other)) > 1e-4


def test_missing_network_weights_and_non_finite_inputs_are_refused():
    with pytest.raises(MPCError, match="weights"):
        solve(TrackingMPC(MODEL, network=RBFNetwork()), OFF_LINE)
    bad = OFF_LINE.copy()
    bad[3] = math.nan
    with pytest.raises(MPCError, match="not finite"):
        solve(TrackingMPC(MODEL), bad)


@pytest.mark.parametrize("change, match", [
    ({"horizon": 0}, "horizon"),
    ({"dt": 0.0}, "dt"),
    ({"solver": "acados"}, "solver"),
    ({"qpsol": "gurobi"}, "qpsol"),
    ({"look_ahead": 0.0}, "look_ahead"),
    ({"weights": MPCWeights(heading=-1.0)}, "heading"),
])
def test_invalid_configuration_is_refused(change, match):
    with pytest.raises(MPCError, match=match):
        dataclasses.replace(MPCConfig(), **change).validate()


def test_compiled_rti_gives_the_interpreted_rti_bit_for_bit_and_is_cached(tmp_path, monkeypatch):
    """gn_rti_compiled = gn_rti with C-compiled linearisation and cost: the same numbers; a second
    build of the same problem loads the cached libraries (short horizon: a quick compile)."""
    monkeypatch.setenv("USV_CACHE_DIR", str(tmp_path))
    net = RBFNetwork(RBFConfig(num_centres=2))
    cfg = MPCConfig(horizon=2, solver="gn_rti")
    plain = TrackingMPC(MODEL, cfg, net)
    fast = TrackingMPC(MODEL, dataclasses.replace(cfg, solver="gn_rti_compiled"), net)
    libraries = sorted(tmp_path.glob("*.so"))
    assert len(libraries) == 2  # gn_lin, gn_cost
    weights = np.random.default_rng(2).normal(scale=0.05, size=net.num_weights * 3)
    state, u_prev = OFF_LINE.copy(), np.zeros(2)
    for _ in range(5):
        ref = ReferenceGenerator(StraightLine([0, 0], 0.0)).horizon(state, 2, 0.1)
        a, b = (m.solve(state, ref.xy, ref.tangent, ref.speed, (1, 0.5), LO, HI, u_prev, weights)
                for m in (plain, fast))
        assert a.ok and b.ok
        np.testing.assert_array_equal(a.inputs, b.inputs)
        np.testing.assert_array_equal(a.states, b.states)
        assert a.cost == b.cost
        state, u_prev = a.states[1], a.thrust
    mtimes = [p.stat().st_mtime_ns for p in libraries]
    TrackingMPC(MODEL, dataclasses.replace(cfg, solver="gn_rti_compiled"), net)
    assert sorted(tmp_path.glob("*.so")) == libraries
    assert [p.stat().st_mtime_ns for p in libraries] == mtimes


def test_cfunction_gives_the_interpreted_function_bit_for_bit(tmp_path, monkeypatch):
    """CFunction (compiled, called through ctypes) = the CasADi Function, several inputs; a sparse
    input is refused by name."""
    import casadi as ca
    from usv_core.control.compiled import CFunction, CompileError
    monkeypatch.setenv("USV_CACHE_DIR", str(tmp_path))
    fast = CFunction(MODEL.step)
    rng = np.random.default_rng(4)
    for _ in range(200):
        args = (rng.normal(size=6), rng.uniform(-50, 100, 2), rng.uniform(0, 1, 2), rng.uniform(0.01, 0.2))
        np.testing.assert_array_equal(fast(*args)[0], np.array(MODEL.step(*args).elements()))
    x = ca.SX.sym("x", ca.Sparsity.diag(2))
    with pytest.raises(CompileError, match="sparse_in"):
        CFunction(ca.Function("sparse_in", [x], [ca.sum1(ca.sum2(x))]))
