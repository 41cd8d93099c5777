"""Gauss-Newton SQP / real-time iteration for a least-squares NLP (Diehl's RTI scheme).

Problem:  min_w ||r(w, p)||^2   s.t.  g(w, p) = 0,  lbx <= w <= ubx.

Each iteration linearises at the current iterate w and solves the convex QP

    min_d  1/2 d^T H d + b^T d   s.t.  A d = -g(w),  lbx - w <= d <= ubx - w
    H = 2 J_r^T J_r + mu I,  b = 2 J_r^T r,  J_r = dr/dw,  A = dg/dw

then takes the full step w <- w + d. The Gauss-Newton Hessian is positive semi-definite by
construction (mu > 0 makes it definite), so any convex QP solver works; no multipliers are needed
to build it. The real-time iteration does ONE such step per control period from the previous
solution shifted by a step, which tracks the optimum when it moves slowly (the usual MPC case).
`max_iter > 1` iterates to convergence (step norm below `tol`).

The linearisation is one expanded (SX) CasADi Function; the QP is solved by a CasADi conic
plugin (`qpsol`: "qrqp", "osqp", "qpoases", "daqp", ...). For the real-time iteration the
linearisation, the QP, the step and the cost at the new iterate are one MX Function (`gn_step`):
one call per control period instead of three, with the same operations in the same order.
"""
from __future__ import annotations

import dataclasses
import time

import casadi as ca
import numpy as np

from usv_core.control.compiled import compiled


@dataclasses.dataclass(frozen=True)
class GNResult:
    w: np.ndarray
    cost: float          # ||r||^2 at the returned iterate's linearisation point (before the step)
    constraint_violation: float  # max |g| before the last step (m, rad, m/s ...)
    step_norm: float     # max |d| of the last step
    iterations: int
    qp_status: str
    success: bool        # every QP solved
    solve_time: float    # s
    lam_x: np.ndarray    # multipliers of the last QP's bounds (warm start of the next active set)
    lam_a: np.ndarray    # multipliers of the last QP's linear constraints
    cost_next: float     # ||r||^2 at the returned iterate (nan if a QP failed)


def vector(dm) -> np.ndarray:
    """A CasADi column (DM) as a numpy vector; DM.elements() is several times cheaper than
    np.asarray(dm) (DM.full) for the small vectors of one control step."""
    return np.array(dm.elements())


class GaussNewtonRTI:
    """See the module docstring."""

    def __init__(self, w: ca.MX, p: ca.MX, residuals: ca.MX, constraints: ca.MX,
                 qpsol: str = "qrqp", max_iter: int = 1, tol: float = 1e-6, mu: float = 1e-6,
                 compile: bool = False):
        """`compile`: the linearisation and the cost as compiled C (usv_core.control.compiled)."""
        jr = ca.jacobian(residuals, w)
        a = ca.jacobian(constraints, w)
        h = 2.0 * ca.mtimes(jr.T, jr) + mu * ca.DM.eye(w.shape[0])
        b = 2.0 * ca.mtimes(jr.T, residuals)
        lin = ca.Function("gn_lin", [w, p], [h, b, a, constraints, ca.sumsqr(residuals)])
        self._lin = lin.expand()
        self._cost = ca.Function("gn_cost", [w, p], [ca.sumsqr(residuals)]).expand()
        if compile:
            self._lin, self._cost = compiled(self._lin), compiled(self._cost)
        opts = {"error_on_fail": False}
        if qpsol == "qrqp":
            opts.update({"print_iter": False, "print_header": False, "print_info": False})
        elif qpsol == "osqp":
            opts.update({"osqp": {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6,
                                  "polish": True, "max_iter": 4000}, "warm_start_primal": True})
        elif qpsol == "qpoases":
            opts.update({"printLevel": "none"})
        self._qp = ca.conic("gn_qp", qpsol, {"h": h.sparsity(), "a": a.sparsity()}, opts)
        self.qpsol = qpsol
        self.max_iter = max_iter
        self.tol = tol
        self._step = self._rti_step(w, p) if max_iter == 1 else None

    def _rti_step(self, w: ca.MX, p: ca.MX) -> ca.Function:
        """One real-time iteration as one Function: (w, p, lbx, ubx, lam_x0, lam_a0) ->
        (w + d, |r(w)|^2, max |g(w)|, max |d|, lam_x, lam_a, |r(w + d)|^2). Its stats() are the QP's."""
        wk, pk = ca.MX.sym("w", w.sparsity()), ca.MX.sym("p", p.sparsity())
        lbx, ubx = ca.MX.sym("lbx", w.sparsity()), ca.MX.sym("ubx", w.sparsity())
        h, b, a, g, cost = self._lin(wk, pk)
        lam_x0 = ca.MX.sym("lam_x0", w.sparsity())
        lam_a0 = ca.MX.sym("lam_a0", g.sparsity())
        sol = self._qp(h=h, g=b, a=a, lba=-g, uba=-g, lbx=lbx - wk, ubx=ubx - wk,
                       lam_x0=lam_x0, lam_a0=lam_a0)
        d = sol["x"]
        w_next = wk + d
        viol = ca.mmax(ca.fabs(g)) if g.numel() else ca.MX(0.0)
        return ca.Function("gn_step", [wk, pk, lbx, ubx, lam_x0, lam_a0],
                           [w_next, cost, viol, ca.mmax(ca.fabs(d)), sol["lam_x"], sol["lam_a"],
                            self._cost(w_next, pk)])

    def solve(self, w0, p, lbx, ubx, lam_x0=None, lam_a0=None) -> GNResult:
        """Iterate from w0; lam_x0 / lam_a0 (e.g. the previous step's, shifted) warm-start the
        QP's active set, which is what makes an active-set QP solver cheap in an RTI loop."""
        t0 = time.perf_counter()
        if self._step is not None:
            return self._solve_rti(w0, p, lbx, ubx, lam_x0, lam_a0, t0)
        w = np.array(w0, dtype=float)
        status, success, step, cost, viol, it = "not run", True, np.inf, np.nan, np.nan, 0
        lam_x, lam_a = lam_x0, lam_a0
        for it in range(1, self.max_iter + 1):
            h, b, a, g, cost = self._lin(w, p)
            g = vector(g)
            viol = float(np.max(np.abs(g))) if g.size else 0.0
            args = {"h": h, "g": b, "a": a, "lba": -g, "uba": -g, "lbx": lbx - w, "ubx": ubx - w}
            if lam_x is not None and lam_a is not None:
                args["lam_x0"], args["lam_a0"] = lam_x, lam_a
            sol = self._qp(**args)
            st = self._qp.stats()
            status = str(st.get("return_status", ""))
            if not st.get("success", False):
                success = False
                break
            d = vector(sol["x"])
            lam_x = vector(sol["lam_x"])
            lam_a = vector(sol["lam_a"])
            w = w + d
            step = float(np.max(np.abs(d)))
            if step < self.tol:
                break
        return GNResult(w=w, cost=float(cost), constraint_violation=viol, step_norm=step,
                        iterations=it, qp_status=status, success=success,
                        cost_next=self.cost(w, p) if success else np.nan,
                        solve_time=time.perf_counter() - t0,
                        lam_x=lam_x if lam_x is not None else np.zeros(0),
                        lam_a=lam_a if lam_a is not None else np.zeros(0))

    def _solve_rti(self, w0, p, lbx, ubx, lam_x0, lam_a0, t0) -> GNResult:
        if lam_x0 is None or lam_a0 is None:
            lam_x0, lam_a0 = 0.0, 0.0  # the QP's own defaults: no warm start
        w, cost, viol, step, lam_x, lam_a, cost_next = self._step(w0, p, lbx, ubx, lam_x0, lam_a0)
        st = self._step.stats()
        status = str(st.get("return_status", ""))
        if not st.get("success", False):  # the step is not taken
            return GNResult(w=np.array(w0, dtype=float), cost=float(cost),
                            constraint_violation=float(viol), step_norm=np.inf, iterations=1,
                            qp_status=status, success=False,
                            solve_time=time.perf_counter() - t0, lam_x=np.zeros(0),
                            lam_a=np.zeros(0), cost_next=np.nan)
        return GNResult(w=vector(w), cost=float(cost), constraint_violation=float(viol),
                        step_norm=float(step), iterations=1, qp_status=status, success=True,
                        solve_time=time.perf_counter() - t0, lam_x=vector(lam_x),
                        lam_a=vector(lam_a), cost_next=float(cost_next))

    def cost(self, w, p) -> float:
        return float(self._cost(w, p))
