"""mpc.solver acados_rti: the same problem and real-time iteration as gn_rti, built and cached."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from usv_core.control import acados_rti
from usv_core.control.model import NominalModel
from usv_core.control.mpc import MPCConfig, MPCError, TrackingMPC
from usv_core.control.rbf import RBFConfig, RBFNetwork
from usv_core.control.reference import ReferenceGenerator, StraightLine
from usv_core.plant import PlantSimulator
from usv_core.vessel import load_vessel_config

VESSEL = load_vessel_config()
MODEL = NominalModel(VESSEL.nominal_model, VESSEL.thrusters)
LO, HI = np.array([-50.0, -50.0]), np.array([100.0, 100.0])
OFF_LINE = np.array([0.0, 5.0, 0.0, 0.5, 0.0, 0.0])

def horizon(state, n=20):
    ref = ReferenceGenerator(StraightLine([0, 0], 0.0)).horizon(state, n, 0.1)
    return ref.xy, ref.tangent, ref.speed


def test_commands_follow_gn_rti_step_by_step_with_a_network_and_a_fault():
    """Both solvers see the same measured state, network weights, lam and bounds at every step of
    a closed loop (gn_rti's commands applied): the same iteration gives the same commands, and the
    same cost (acados drops the constant stage-0 state term and scales stage costs by dt)."""
    net = RBFNetwork(RBFConfig())
    weights = np.random.default_rng(3).normal(scale=0.02, size=net.num_weights * 3)
    gn = TrackingMPC(MODEL, MPCConfig(solver="gn_rti"), net)
    ac = TrackingMPC(MODEL, MPCConfig(solver="acados_rti"), net)
    plant = PlantSimulator(VESSEL, OFF_LINE, disturbance_enabled=False)
    u_prev, diffs = np.zeros(2), []
    for k in range(120):
        lam, hi = ((1.0, 1.0), HI) if k < 60 else ((1.0, 0.5), np.array([100.0, 30.0]))
        x = plant.state
        a, b = (m.solve(x, *horizon(x), lam, LO, hi, u_prev, weights) for m in (gn, ac))
        assert a.ok and b.ok, (a.status, b.status)
        assert b.cost == pytest.approx(a.cost, rel=1e-3, abs=1e-3)
        np.testing.assert_allclose(b.states[0], x, atol=1e-9)
        assert np.all(b.inputs >= LO) and np.all(b.inputs <= hi)
        diffs.append(np.abs(a.thrust - b.thrust).max())
        plant.step(a.thrust, 0.1)
        u_prev = a.thrust
    assert np.median(diffs) < 1e-3 and max(diffs) < 0.1, (np.median(diffs), max(diffs))  # N


def test_the_shooting_gap_is_the_linearisation_points():
    """The gap acados reports is max |g| at the guess it linearised at, as gn_rti's check reads."""
    rti = TrackingMPC(MODEL, MPCConfig(solver="acados_rti", horizon=5))._acados  # noqa: SLF001
    rti.shift(OFF_LINE, np.array([40.0, 40.0]), LO, HI)   # no solution yet: a constant guess
    rti.params[:, 3], rti.params[:, 4:6] = 0.8, 1.0
    status, _, gap = rti.step(LO, HI)
    assert status == 0 and rti.warm
    # the constant guess's gaps: what one step of the model moves the state
    x_next = np.asarray(MODEL.step(OFF_LINE, [40.0, 40.0], [1.0, 1.0], 0.1)).ravel()
    assert gap == pytest.approx(np.abs(x_next - OFF_LINE).max(), rel=1e-9)


def test_a_build_is_cached_per_problem(tmp_path, monkeypatch):
    monkeypatch.setenv("USV_CACHE_DIR", str(tmp_path))
    cfg = MPCConfig(solver="acados_rti", horizon=3)
    TrackingMPC(MODEL, cfg)
    builds = sorted((tmp_path / "acados").iterdir())
    assert len(builds) == 1 and (builds[0] / "libusv_step.so").exists()
    mtime = (builds[0] / "libusv_step.so").stat().st_mtime_ns
    again = TrackingMPC(MODEL, cfg)
    assert sorted((tmp_path / "acados").iterdir()) == builds
    assert (builds[0] / "libusv_step.so").stat().st_mtime_ns == mtime
    assert again.solve(OFF_LINE, *horizon(OFF_LINE, 3), (1, 1), LO, HI, (0, 0)).ok
    TrackingMPC(MODEL, dataclasses.replace(cfg, weights=dataclasses.replace(cfg.weights, heading=10.0)))
    assert len(list((tmp_path / "acados").iterdir())) == 2  # another cost: another build


def test_a_missing_or_shadowing_install_is_named(tmp_path, monkeypatch):
    monkeypatch.setenv("USV_ACADOS_PREFIX", str(tmp_path / "nowhere"))
    with pytest.raises(MPCError, match="scripts/setup.sh"):
        TrackingMPC(MODEL, MPCConfig(solver="acados_rti", horizon=4))
    fake = tmp_path / "prefix"
    (fake / "acados" / "install" / "lib").mkdir(parents=True)
    (fake / "acados" / "install" / "lib" / "libacados.so").touch()
    (fake / "acados" / "acados_template").mkdir()
    (fake / "acados" / "acados_template" / "__init__.py").touch()
    (fake / "acados" / "install" / "bin").mkdir()
    (fake / "acados" / "install" / "bin" / "t_renderer").touch(mode=0o755)
    (fake / "casadi").mkdir()
    monkeypatch.setenv("USV_ACADOS_PREFIX", str(fake))
    with pytest.raises(MPCError, match="shadow the project's casadi"):
        TrackingMPC(MODEL, MPCConfig(solver="acados_rti", horizon=4))


def test_after_a_failed_step_the_next_starts_afresh():
    """A step that fails (here bounds no command can meet) drops the warm start: the next step
    gives what a new solver gives from the same state."""
    used, fresh = (TrackingMPC(MODEL, MPCConfig(solver="acados_rti", horizon=8)) for _ in range(2))
    x = OFF_LINE
    for _ in range(3):
        assert used.solve(x, *horizon(x, 8), (1, 1), LO, HI, (0, 0)).ok
    failed = used.solve(x, *horizon(x, 8), (1, 1), np.array([60.0, 60.0]), np.array([50.0, 50.0]), (0, 0))
    assert not failed.ok and not used.warm_started
    a = used.solve(x, *horizon(x, 8), (1, 1), LO, HI, (0, 0))
    b = fresh.solve(x, *horizon(x, 8), (1, 1), LO, HI, (0, 0))
    assert a.ok and b.ok
    np.testing.assert_allclose(a.inputs, b.inputs, atol=1e-9)
