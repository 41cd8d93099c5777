"""The Gauss-Newton real-time iteration's one-call step: the loop's numbers, and a failed QP."""
from __future__ import annotations

import casadi as ca
import numpy as np

from usv_core.control.gn_rti import GaussNewtonRTI

W = ca.MX.sym("w", 2)
P = ca.MX.sym("p")
# min (w0 - 2)^2 + w1^2  s.t.  w0 + w1 = p,  -1 <= w <= 1
RESIDUALS = ca.vertcat(W[0] - 2.0, W[1])
CONSTRAINTS = W[0] + W[1] - P
LBX, UBX = np.array([-1.0, -1.0]), np.array([1.0, 1.0])


def rti(step: bool) -> GaussNewtonRTI:
    gn = GaussNewtonRTI(W, P, RESIDUALS, CONSTRAINTS, max_iter=1)
    if not step:
        gn._step = None  # the general loop, one iteration
    return gn


def test_the_one_call_step_gives_the_loops_numbers_bit_for_bit():
    for p, lam in ((1.0, None), (0.5, (np.array([0.3, 0.0]), np.array([-0.2])))):
        args = (np.array([0.0, 0.0]), [p], LBX, UBX, *(lam or (None, None)))
        a, b = rti(True).solve(*args), rti(False).solve(*args)
        assert a.success and b.success, (a.qp_status, b.qp_status)
        np.testing.assert_array_equal(a.w, b.w)
        np.testing.assert_array_equal(a.lam_x, b.lam_x)
        np.testing.assert_array_equal(a.lam_a, b.lam_a)
        assert (a.cost, a.cost_next, a.constraint_violation, a.step_norm) == \
            (b.cost, b.cost_next, b.constraint_violation, b.step_norm)
    np.testing.assert_allclose(a.w, [1.0, -0.5], atol=1e-5)  # w0 at its bound
    assert a.cost_next == np.sum((a.w - [2.0, 0.0]) ** 2)


def test_a_failed_qp_takes_no_step_and_reports_it():
    """w0 + w1 = 5 is infeasible within the bounds: no step, no cost, the solver's status."""
    w0 = np.array([0.25, -0.5])
    res = rti(True).solve(w0, [5.0], LBX, UBX)
    assert not res.success
    assert res.qp_status
    np.testing.assert_array_equal(res.w, w0)
    assert np.isnan(res.cost_next) and res.step_norm == np.inf
    assert res.constraint_violation == 5.25
