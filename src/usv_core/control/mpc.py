"""Path-tracking MPC in CasADi: multiple shooting over the (learned) prediction model (SPEC §5).

Decision variables w = [x_0, u_0, x_1, u_1, ..., u_{N-1}, x_N] (x = [X, Y, psi, u, v, r],
u = [T_l, T_r] in N). Problem, for the reference of `reference.ReferenceHorizon`:

    min   sum_{i=1..N} ( w_ct e_ct,i^2 + w_at e_at,i^2 + w_psi e_psi,i^2 + w_u (u_i - u_ref,i)^2
                         + w_v v_i^2 + w_r r_i^2 ) * (terminal_factor at i = N)
        + sum_{i=0..N-1} ( w_T ||u_i||^2 + w_dT ||u_i - u_{i-1}||^2 )   (u_{-1}: last command)
    s.t.  x_0 = measured state
          x_{i+1} = F_nom(x_i, lam .* u_i; dt) + dt B_d nn(q_i; W)    (eq. 21, 31)
          q_i = [x_i[3:6], lam .* u_i]  (surge, sway, yaw rate; the delivered thrust, or u_i with
                                        rbf.thrust_feature: commanded)
          u_min <= u_i <= u_max                                       (eq. 23, 34)

e_ct / e_at: the position error to reference point i in the path frame (cross / along track);
e_psi = psi_i - psi_t,i + atan(e_ct,i / look_ahead): the heading error to the LOS direction.
lam (effectiveness, eq. 31), the bounds (eq. 34), the reference, the network weights W and the
last command are run-time values (NLP parameters / variable bounds): one build serves every
fault and every step. `with_network=False` builds the traditional MPC (no network terms).

The cost is a sum of squared weighted residuals (`state_residuals`, `input_residuals`), which
the Gauss-Newton solvers exploit. Solvers (`solver`):
* "acados_rti" (default): Gauss-Newton real-time iteration by acados (acados_rti.py: the problem
  written stage-wise, the QP condensed and solved by HPIPM, one compiled C call per step; needs the
  acados prefix scripts/setup.sh installs; built once per machine and configuration, ~3 s);
* "gn_rti": the same iteration in CasADi (gn_rti.py) - one convex QP per control step (`qpsol`,
  default qrqp) from the previous solution and multipliers shifted by one step;
* "gn_rti_compiled": the same with its linearisation and cost compiled to C (compiled.py;
  bit for bit the same results, built once per machine and configuration, ~20 s);
* "gn_sqp": the same iterated to convergence;
* "sqp_rti" / "sqp": CasADi sqpmethod + qrqp with the exact Hessian, one iteration / converged;
* "ipopt".
scripts/benchmark_mpc.py measures them; the README gives the numbers and the choice.
"""
from __future__ import annotations

import dataclasses
import math
import time

import casadi as ca
import numpy as np

from usv_core.control.gn_rti import GaussNewtonRTI
from usv_core.control.model import NU, NX, NominalModel
from usv_core.control.rbf import N_OUTPUTS, RBFNetwork
from usv_core.errors import UsvError
from usv_core.params import check_params, param, section

SOLVERS = ("acados_rti", "gn_rti", "gn_sqp", "sqp_rti", "sqp", "ipopt", "gn_rti_compiled")
QP_SOLVERS = ("qrqp", "osqp", "qpoases", "daqp")


class MPCError(UsvError, ValueError):
    """Invalid MPC configuration or input; the message names it."""


@dataclasses.dataclass(frozen=True)
class MPCWeights:
    """Stage weights (same for every controller mode)."""

    cross_track: float = param(2.0, "Cross-track error weight", unit="1/m^2", lo=0.0, hi=1e6)
    along_track: float = param(0.5, "Along-track error weight", unit="1/m^2", lo=0.0, hi=1e6)
    heading: float = param(20.0, "Heading error to the LOS direction weight", unit="1/rad^2",
                           lo=0.0, hi=1e6)
    surge: float = param(20.0, "Surge speed error weight, (u - u_ref)^2", unit="s^2/m^2", lo=0.0,
                         hi=1e6)
    sway: float = param(0.0, "Sway speed weight, v^2", unit="s^2/m^2", lo=0.0, hi=1e6)
    yaw_rate: float = param(2.0, "Yaw rate weight, r^2", unit="s^2/rad^2", lo=0.0, hi=1e6)
    thrust: float = param(1e-5, "Thrust magnitude weight, ||T||^2", unit="1/N^2", lo=0.0, hi=1e6)
    thrust_rate: float = param(1e-3, "Thrust change per step weight, ||T_i - T_{i-1}||^2",
                               unit="1/N^2", lo=0.0, hi=1e6)
    terminal_factor: float = param(5.0, "Multiplier of the last stage's state terms", lo=0.0,
                                   hi=1e6)

    def validate(self) -> "MPCWeights":
        check_params(self, MPCError)
        return self


@dataclasses.dataclass(frozen=True)
class MPCConfig:
    horizon: int = param(20, "Prediction horizon N", unit="steps", lo=1, hi=200)
    dt: float = param(0.1, "Prediction step", unit="s", lo=1e-3, hi=5.0)
    look_ahead: float = param(5.0, "LOS look-ahead distance of the heading term", unit="m",
                              lo=0.1, hi=1e3)
    solver: str = param("acados_rti", "NLP solver (acados_rti, gn_rti: one Gauss-Newton QP per step)",
                        choices=SOLVERS)
    qpsol: str = param("qrqp", "QP solver of the CasADi Gauss-Newton solvers", choices=QP_SOLVERS)
    max_iter: int = param(20, "SQP iterations of gn_sqp / sqp (x5 for ipopt)", lo=1, hi=1000)
    tol: float = param(1e-6, "Convergence tolerance of the converging solvers", lo=1e-12, hi=1.0)
    abs_eps: float = param(1e-3, "Smoothing of |.| in the drag terms", unit="m/s, rad/s",
                           lo=1e-9, hi=1.0)
    weights: MPCWeights = section(MPCWeights)

    def validate(self) -> "MPCConfig":
        check_params(self, MPCError)
        return self


def state_residuals(x, ref, weights: MPCWeights, look_ahead: float):
    """Weighted state residuals of one stage (their squares sum to the stage's state cost).

    x = [X, Y, psi, u, v, r]; ref = [X_r, Y_r, psi_t, u_r, ...] (psi_t unwrapped near psi).
    """
    c, s = ca.cos(ref[2]), ca.sin(ref[2])
    dx, dy = x[0] - ref[0], x[1] - ref[1]
    e_at = c * dx + s * dy           # along-track error (m)
    e_ct = -s * dx + c * dy          # cross-track error (m), positive = left of the path
    e_psi = x[2] - ref[2] + ca.atan(e_ct / look_ahead)  # heading error to the LOS direction (rad)
    w = weights
    return ca.vertcat(math.sqrt(w.cross_track) * e_ct, math.sqrt(w.along_track) * e_at,
                      math.sqrt(w.heading) * e_psi, math.sqrt(w.surge) * (x[3] - ref[3]),
                      math.sqrt(w.sway) * x[4], math.sqrt(w.yaw_rate) * x[5])


def input_residuals(u, u_last, weights: MPCWeights):
    """Weighted input residuals of one stage: thrust magnitude and thrust change (N)."""
    return ca.vertcat(math.sqrt(weights.thrust) * u, math.sqrt(weights.thrust_rate) * (u - u_last))


@dataclasses.dataclass(frozen=True)
class MPCSolution:
    """One solve. `ok` is the explicit check of the solver status and of the result's finiteness."""

    ok: bool
    status: str               # the solver's own return status
    thrust: np.ndarray        # (2,) N, u_0
    inputs: np.ndarray        # (N, 2) N, u_0..u_{N-1}
    states: np.ndarray        # (N+1, 6) predicted states
    cost: float
    solve_time: float         # s, wall clock of the solver call
    iterations: int


class TrackingMPC:
    """The MPC of the module docstring; build once, then `solve(...)` every control step."""

    #: Largest shooting gap (max |g|) at the linearisation point accepted as a usable solution.
    MAX_CONSTRAINT_VIOLATION = 1.0
    #: N: inputs beyond their bounds by more than this make a solve a failure.
    BOUND_TOLERANCE = 1e-6

    def __init__(self, model: NominalModel, config: MPCConfig = MPCConfig(),
                 network: RBFNetwork | None = None):
        self.config = config.validate()
        self.model = model
        self.network = network
        self.with_network = network is not None
        n = config.horizon
        self._nw = NX * (n + 1) + NU * n
        self._acados = None
        self._gn = self._solver = None
        if config.solver == "acados_rti":
            from usv_core.control.acados_rti import AcadosError, AcadosRTI
            from usv_core.control.compiled import CompileError
            try:
                self._acados = AcadosRTI(model, config, network)
            except (AcadosError, CompileError) as exc:
                raise MPCError(str(exc)) from exc
        else:
            self._build(model, network)
        self._w0 = None
        self._lam_g0 = None
        self._lam_x0 = None
        #: positions of u_0..u_{N-1} in w, stage by stage (the bounds' rows)
        self._u_rows = np.array([i * (NX + NU) + NX + j for i in range(n) for j in range(NU)])

    # --- problem construction --------------------------------------------------------------
    def _build(self, model: NominalModel, network: RBFNetwork | None) -> None:
        cfg, wts = self.config, self.config.weights
        n, dt = cfg.horizon, cfg.dt
        w = ca.MX.sym("w", self._nw)
        xs = [w[i * (NX + NU): i * (NX + NU) + NX] for i in range(n + 1)]
        us = [w[i * (NX + NU) + NX: i * (NX + NU) + NX + NU] for i in range(n)]
        x0 = ca.MX.sym("x0", NX)
        ref = ca.MX.sym("ref", 5, n)     # rows: X_r, Y_r, psi_t (unwrapped), u_r, spare (0)
        lam = ca.MX.sym("lam", NU)
        u_prev = ca.MX.sym("u_prev", NU)
        params = [x0, ca.vec(ref), lam, u_prev]
        if network is not None:
            weights = ca.MX.sym("W", network.num_weights, N_OUTPUTS)
            params.append(ca.vec(weights))
            q = ca.SX.sym("q", 5)
            Wsx = ca.SX.sym("W", network.num_weights, N_OUTPUTS)
            nn_fun = ca.Function("nn", [q, Wsx], [network.symbolic(q, Wsx)])
        p = ca.vertcat(*params)
        self._np = p.shape[0]

        # Stage functions in SX (fast to evaluate and differentiate), called at every stage.
        xk = ca.SX.sym("x", NX)
        uk = ca.SX.sym("u", NU)
        lk = ca.SX.sym("lam", NU)
        step = model.step(xk, uk, lk, dt)
        if network is not None:
            Wk = ca.SX.sym("W", network.num_weights, N_OUTPUTS)
            # The network's thrust features are by default the delivered thrust lam .* u: the plant
            # input the network learned its corrections against (eq. 31 makes u_f the model's input).
            qk = ca.vertcat(xk[3], xk[4], xk[5], network.thrust_features(uk, lk))
            step = step + ca.vertcat(0, 0, 0, dt * nn_fun(qk, Wk))
            step_fun = ca.Function("F", [xk, uk, lk, Wk], [step])
        else:
            step_fun = ca.Function("F", [xk, uk, lk], [step])

        rk = ca.SX.sym("r", 5)
        fac = ca.SX.sym("fac")  # sqrt of the stage's weight factor (terminal_factor at i = N)
        stage_fun = ca.Function("l_res", [xk, rk, fac],
                                [fac * state_residuals(xk, rk, wts, cfg.look_ahead)])
        ul = ca.SX.sym("u_last", NU)
        input_fun = ca.Function("u_res", [uk, ul], [input_residuals(uk, ul, wts)])

        g = [xs[0] - x0]
        res = []
        u_last = u_prev
        for i in range(n):
            if network is not None:
                x_next = step_fun(xs[i], us[i], lam, weights)
            else:
                x_next = step_fun(xs[i], us[i], lam)
            g.append(xs[i + 1] - x_next)
            factor = math.sqrt(wts.terminal_factor) if i == n - 1 else 1.0
            res.append(stage_fun(xs[i + 1], ref[:, i], factor))
            res.append(input_fun(us[i], u_last))
            u_last = us[i]
        g = ca.vertcat(*g)
        res = ca.vertcat(*res)
        cost = ca.sumsqr(res)
        self._ng = g.shape[0]
        if cfg.solver.startswith("gn_"):
            rti = cfg.solver in ("gn_rti", "gn_rti_compiled")
            self._gn = GaussNewtonRTI(w, p, res, g, qpsol=cfg.qpsol,
                                      max_iter=1 if rti else cfg.max_iter, tol=cfg.tol,
                                      compile=cfg.solver == "gn_rti_compiled")
            self._solver = None
        else:
            self._gn = None
            self._solver = self._make_solver({"x": w, "p": p, "f": cost, "g": g})

    def _make_solver(self, nlp):
        cfg = self.config
        if cfg.solver == "ipopt":
            opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                    "ipopt.max_iter": cfg.max_iter * 5, "ipopt.tol": cfg.tol,
                    "ipopt.warm_start_init_point": "yes"}
            return ca.nlpsol("mpc", "ipopt", nlp, opts)
        opts = {"qpsol": "qrqp", "print_time": False, "print_header": False,
                "print_iteration": False, "print_status": False, "error_on_fail": False,
                "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False,
                                  "error_on_fail": False},
                "hessian_approximation": "exact",
                "max_iter": 1 if cfg.solver == "sqp_rti" else cfg.max_iter,
                "tol_pr": cfg.tol, "tol_du": cfg.tol, "min_step_size": 1e-12}
        return ca.nlpsol("mpc", "sqpmethod", nlp, opts)

    # --- one control step ------------------------------------------------------------------
    def reset(self) -> None:
        """Drop the warm start (the next solve starts from a constant-state guess)."""
        self._w0 = self._lam_g0 = self._lam_x0 = None
        if self._acados is not None:
            self._acados.warm = False

    def solve(self, state, ref_xy, ref_tangent, ref_speed, lam, lower, upper, u_prev,
              weights: np.ndarray | None = None) -> MPCSolution:
        """Solve for the measured `state`; reference arrays have N rows; lam, lower, upper, u_prev (2,)."""
        cfg = self.config
        n = cfg.horizon
        state = np.array(state, dtype=float).reshape(NX)
        ref = np.zeros((5, n))
        ref[0:2] = np.asarray(ref_xy, float).reshape(n, 2).T
        ref[2] = np.asarray(ref_tangent, float).reshape(n)
        psi_guess = self._psi_guess()
        if psi_guess is not None and math.isfinite(state[2]):
            # Keep the yaw continuous with the warm start (odometry wraps it to [-pi, pi)).
            unwrapped = psi_guess + (state[2] - psi_guess + math.pi) % (2 * math.pi) - math.pi
            ref[2] += unwrapped - state[2]
            state[2] = unwrapped
        ref[3] = np.asarray(ref_speed, float).reshape(n)
        lower, upper = np.asarray(lower, float), np.asarray(upper, float)
        u_prev = np.clip(np.asarray(u_prev, float), lower, upper)
        p = [state, ref.flatten(order="F"), np.asarray(lam, float), u_prev]
        if self.with_network:
            if weights is None:
                raise MPCError("this MPC has a network: solve() needs its weights")
            weights = np.asarray(weights, float).reshape(-1)
            p.append(weights)
        p = np.concatenate(p)
        if not np.isfinite(p).all():
            raise MPCError("MPC input is not finite (state, reference, lam, bounds or weights)")

        if self._acados is not None:
            states, inputs, cost, g_viol, status, ok, solve_time = self._acados_step(
                state, u_prev, ref, lam, lower, upper, weights)
            return self._checked(states, inputs, cost, g_viol, status, ok, solve_time, 1, lower, upper)
        lbx = np.full(self._nw, -np.inf)
        ubx = np.full(self._nw, np.inf)
        lbx[self._u_rows], ubx[self._u_rows] = np.tile(lower, n), np.tile(upper, n)
        w0 = self._initial_guess(state, u_prev, lower, upper)
        lam_x0, lam_g0 = self._shifted_multipliers()
        if self._gn is not None:
            res = self._gn.solve(w0, p, lbx, ubx, lam_x0, lam_g0)
            w_opt, solve_time, iters = res.w, res.solve_time, res.iterations
            status = res.qp_status
            cost = res.cost_next  # the cost of the applied plan, at the new iterate
            ok = res.success
            g_viol = res.constraint_violation
            if ok:
                self._lam_x0, self._lam_g0 = res.lam_x, res.lam_a
        else:
            args = {"x0": w0, "p": p, "lbx": lbx, "ubx": ubx, "lbg": 0.0, "ubg": 0.0}
            if lam_x0 is not None:
                args["lam_g0"] = lam_g0
                args["lam_x0"] = lam_x0
            t0 = time.perf_counter()
            sol = self._solver(**args)
            solve_time = time.perf_counter() - t0
            stats = self._solver.stats()
            status = str(stats.get("return_status", "unknown"))
            iters = int(stats.get("iter_count", 0))
            w_opt = np.asarray(sol["x"]).reshape(-1)
            cost = float(sol["f"])
            ok = self._status_ok(stats)
            g_viol = float(np.max(np.abs(np.asarray(sol["g"]))))
            if ok:
                self._lam_g0 = np.asarray(sol["lam_g"]).reshape(-1)
                self._lam_x0 = np.asarray(sol["lam_x"]).reshape(-1)
        states, inputs = self._unpack(w_opt)
        solution = self._checked(states, inputs, cost, g_viol, status, ok, solve_time, iters,
                                 lower, upper)
        if solution.ok:
            self._w0 = w_opt
        return solution

    def _checked(self, states, inputs, cost, g_viol, status, ok, solve_time, iters, lower,
                 upper) -> MPCSolution:
        """The solution with its explicit checks (finite, the shooting gap, the bounds); a failed
        one drops the warm start."""
        ok = bool(ok and math.isfinite(cost) and np.isfinite(states).all()
                  and np.isfinite(inputs).all())
        # The shooting gaps of the linearisation point: an RTI iterate is not converged, but a
        # large gap means the linearisation is not to be trusted.
        if ok and not g_viol < self.MAX_CONSTRAINT_VIOLATION:
            ok = False
            status = f"{status} (shooting gap {g_viol:.3g})"
        # A "successful" QP on an ill-conditioned problem (e.g. a position of 1e100 m) can return
        # inputs far outside their bounds: such a solution is a failure, never a command.
        if ok and not ((inputs >= lower - self.BOUND_TOLERANCE).all()
                       and (inputs <= upper + self.BOUND_TOLERANCE).all()):
            ok = False
            status = f"{status} (inputs outside their bounds)"
        if ok:
            np.clip(inputs, lower, upper, out=inputs)  # the solver's last-digit excursions
        else:
            self.reset()
        return MPCSolution(ok=ok, status=status, thrust=inputs[0].copy(), inputs=inputs,
                           states=states, cost=cost, solve_time=solve_time, iterations=iters)

    @property
    def warm_started(self) -> bool:
        """Whether the next solve starts from the last solution (shifted)."""
        return self._psi_guess() is not None

    def _psi_guess(self) -> float | None:
        """The warm start's yaw at stage 1 (None: no warm start)."""
        if self._acados is not None:
            return float(self._acados.z[1, 2]) if self._acados.warm else None
        return None if self._w0 is None else float(self._w0[NX + NU + 2])

    def _acados_step(self, state, u_prev, ref, lam, lower, upper, weights):
        """One acados real-time iteration (acados_rti.py's stage layout: z_i = [x_i, u_{i-1}],
        p_i = [ref_{i-1}, lam, W]) from its previous solution shifted by one step."""
        rti = self._acados
        rti.shift(state, u_prev, lower, upper)
        params = rti.params
        params[1:, :4] = ref[:4].T
        params[0, :4] = ref[:4, 0]
        params[:, 4:6] = lam
        if self.with_network:
            params[:, 6:] = weights
        t0 = time.perf_counter()
        code, cost, gap = rti.step(lower, upper)
        solve_time = time.perf_counter() - t0
        return (rti.z[:, :NX].copy(), rti.u.copy(), cost, gap,
                rti.status_name(code), code == 0, solve_time)

    def _status_ok(self, stats) -> bool:
        if stats.get("success", False):
            return True
        status = stats.get("return_status", "")
        # One SQP iteration is the real-time iteration's design, not a failure.
        return self.config.solver == "sqp_rti" and status.lower() == "maximum_iterations_exceeded"

    def _shifted_multipliers(self):
        """The previous solution's multipliers shifted by one stage (None: no warm start).

        Bounds (lam_x) have w's layout; the constraints are [x_0 - x_meas, gap_1 .. gap_N]: the
        new initial-state multiplier is the old gap_1's (the costate one stage on)."""
        if self._lam_x0 is None or self._lam_g0 is None or len(self._lam_x0) != self._nw:
            return None, None
        n = self.config.horizon
        lx = self._lam_x0
        blocks = lx[: n * (NX + NU)].reshape(n, NX + NU)
        lam_x = np.concatenate([blocks[1:].reshape(-1), blocks[-1], lx[n * (NX + NU):]])
        lg = self._lam_g0
        lam_g = np.concatenate([lg[NX:], lg[-NX:]])
        return lam_x, lam_g

    def _initial_guess(self, state, u_prev, lower, upper) -> np.ndarray:
        """The previous solution shifted by one step, with x_0 = the measured state."""
        n = self.config.horizon
        if self._w0 is None:
            w0 = np.tile(np.concatenate([state, u_prev]), n + 1)[: self._nw]
            return w0
        states, inputs = self._unpack(self._w0)
        states = np.vstack([states[1:], states[-1:]])
        inputs = np.vstack([inputs[1:], inputs[-1:]])
        states[0] = state
        inputs = np.clip(inputs, lower, upper)
        return self._pack(states, inputs)

    def _unpack(self, w):
        n = self.config.horizon
        blocks = w[: n * (NX + NU)].reshape(n, NX + NU)
        states = np.vstack([blocks[:, :NX], w[n * (NX + NU):].reshape(1, NX)])
        return states, blocks[:, NX:].copy()

    def _pack(self, states, inputs):
        n = self.config.horizon
        return np.concatenate([np.hstack([states[:n], inputs]).reshape(-1), states[n]])
