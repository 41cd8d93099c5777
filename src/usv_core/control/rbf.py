"""RBF neural network that learns the nominal model's error online (SPEC §5; paper eq. 21-27).

Features q = [u, v, r, T_l, T_r] (m/s, m/s, rad/s, N, N; the thrusts as delivered, lam .* T,
which the controller and the MPC pass in under the fault-tolerant strategy, or as commanded with
`thrust_feature: commanded`). Each feature is normalised to
z = (q - mid) / half_range over the operating box `feature_low .. feature_high`, and

    h_j(q) = exp(-||z - c_j||^2 / (2 sigma_j^2)),   j = 1..m        (eq. 25, Gaussian units)
    nn(q)  = W^T [h(q); 1]                                          (eq. 26-27, with a bias row)

The output corrects the velocity states only (B_d selects u, v, r). It is expressed as an
acceleration error (m/s^2, m/s^2, rad/s^2): the prediction model is

    x_{k+1} = F_nom(x_k, lam .* u_k) + dt * B_d nn(q_k),   q_k = [nu_k, lam .* u_k]

and the training target of a measured transition (x_k, u_k) -> x_{k+1} over dt seconds is

    y_k = B_d^+ (x_{k+1} - F_nom(x_k, lam .* u_k)) / dt             (eq. 24)

(lam = [1, 1] unless the fault-tolerant strategy knows of a proportional fault).

which is SPEC §5's form divided by dt (so the same network serves any MPC step).

Training rules (`rule`):
* "rls" (default): recursive least squares with exponential forgetting factor `forgetting`
  (memory ~ 1 / (1 - forgetting) transitions, so it tracks a changed plant) and the step scaled
  by `learning_rate` (1 = plain RLS). The covariance trace is capped at `max_covariance_trace`
  to prevent wind-up when the excitation is poor.
* "gradient": one normalised gradient step per transition on the mean squared error over the
  buffer of recent transitions, W <- W + eta * mean_k phi_k e_k^T / (1 + ||phi_k||^2) (eta =
  `learning_rate`); the bounded buffer is its forgetting.

Either way the last `buffer_size` transitions are kept (bounded deque) with the a-priori error of
each (its prediction error before training on it): `residual()` is the RMS of those errors
multiplied by dt, i.e. the RMS one-step velocity prediction error (m/s, rad/s).
Centres default to a scrambled Halton design over the normalised box, seeded by `seed`.
"""
from __future__ import annotations

import collections
import dataclasses
import math

import casadi as ca
import numpy as np

from usv_core.errors import UsvError
from usv_core.params import check_params, param

N_FEATURES = 5
N_OUTPUTS = 3
FEATURE_NAMES = ("u", "v", "r", "T_l", "T_r")
THRUST_FEATURES = ("delivered", "commanded")
RULES = ("rls", "gradient")


class RBFError(UsvError, ValueError):
    """An invalid network configuration or training sample; the message names it."""


@dataclasses.dataclass(frozen=True)
class RBFConfig:
    num_centres: int = param(24, "Hidden Gaussian units m", lo=1, hi=1000)
    width: float = param(3.0, "Gaussian width sigma (normalised feature units; box half-width = 1)",
                         lo=1e-3, hi=1e3)
    feature_low: tuple[float, ...] = param(
        (-0.2, -0.4, -0.4, -50.0, -50.0), "Operating box low corner [u, v, r, T_l, T_r]",
        unit="m/s, m/s, rad/s, N, N", length=N_FEATURES)
    feature_high: tuple[float, ...] = param(
        (1.2, 0.4, 0.4, 100.0, 100.0), "Operating box high corner [u, v, r, T_l, T_r]",
        unit="m/s, m/s, rad/s, N, N", length=N_FEATURES)
    centres: tuple[float, ...] = param(
        (), "Explicit centres, m x 5 normalised values flattened row by row (empty = seeded "
        "Halton design)")
    seed: int = param(1, "Seed of the Halton centre design", lo=0, hi=2 ** 31 - 1)
    rule: str = param("rls", "Training rule", choices=RULES)
    learning_rate: float = param(1.0, "RLS step scale / gradient step eta", lo=1e-6, hi=10.0)
    forgetting: float = param(0.995, "RLS forgetting factor", lo=0.5, hi=1.0)
    initial_covariance: float = param(1e3, "RLS initial covariance P0 = p0 I", lo=1e-6, hi=1e9)
    max_covariance_trace: float = param(1e5, "RLS covariance trace cap (anti wind-up)", lo=1e-6,
                                        hi=1e12)
    buffer_size: int = param(200, "Recent transitions kept (residual; the gradient rule's batch)",
                             lo=1, hi=100000)
    train: bool = param(True, "Train the network online")
    max_transition_dt: float = param(1.0, "Longest gap between two control steps used as a "
                                     "training transition", unit="s", lo=1e-3, hi=100.0)
    bias_drift: float = param(0.0, "Disturbance state: added to the bias weight's RLS covariance "
                              "at every transition, so the bias row is estimated as a random walk (the "
                              "slowly varying disturbance) beside the units' weights (0 = a constant "
                              "bias)", lo=0.0, hi=1e6)
    dither: float = param(0.0, "Excitation for the network's training: standard deviation of a "
                          "seeded white dither d added to the differential thrust (T_l - d, T_r + d) "
                          "of every command (0 = none)", unit="N", lo=0.0, hi=50.0)
    dither_common: float = param(0.0, "Excitation for the network's training: standard deviation of "
                                 "a seeded white dither c added to both thrusts (T_l + c, T_r + c), "
                                 "the surge force (0 = none)", unit="N", lo=0.0, hi=50.0)
    dither_seed: int = param(0, "Seed of the dither sequence", lo=0, hi=2 ** 31 - 1)
    thrust_feature: str = param("delivered", "The network's thrust features under the fault-tolerant "
                                "strategy, in training and in the prediction model alike: delivered = "
                                "lam .* command (what the thrusters produce), commanded = the command "
                                "sent (the same without a proportional fault)", choices=THRUST_FEATURES)

    def validate(self) -> "RBFConfig":
        check_params(self, RBFError)
        if not all(h > lo for lo, h in zip(self.feature_low, self.feature_high)):
            raise RBFError(f"rbf.feature_high must exceed rbf.feature_low in every feature, "
                           f"got low {list(self.feature_low)} high {list(self.feature_high)}")
        if self.centres and len(self.centres) != N_FEATURES * self.num_centres:
            raise RBFError(f"rbf.centres must hold num_centres x {N_FEATURES} = "
                           f"{N_FEATURES * self.num_centres} numbers, got {len(self.centres)}")
        if self.rule == "gradient" and not self.learning_rate < 2.0:
            raise RBFError(f"rbf.learning_rate must be < 2 for the normalised gradient rule "
                           f"(stability), got {self.learning_rate}")
        if not self.max_covariance_trace >= self.initial_covariance:
            raise RBFError("rbf.initial_covariance must be <= rbf.max_covariance_trace")
        return self


def halton_centres(num: int, seed: int) -> np.ndarray:
    """`num` centres in the normalised box [-1, 1]^5 from a scrambled Halton sequence."""
    from scipy.stats import qmc
    return 2.0 * qmc.Halton(d=N_FEATURES, scramble=True, seed=seed).random(num) - 1.0


class RBFNetwork:
    """Gaussian RBF network with online training; see the module docstring."""

    def __init__(self, config: RBFConfig = RBFConfig()):
        self.config = config.validate()
        m = config.num_centres
        lo, hi = np.asarray(config.feature_low, float), np.asarray(config.feature_high, float)
        self._mid, self._half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        self.centres = (np.asarray(config.centres, float).reshape(m, N_FEATURES) if config.centres
                        else halton_centres(m, config.seed))
        self.widths = np.full(m, config.width)
        self._inv_2s2 = 1.0 / (2.0 * self.widths ** 2)
        self.buffer: collections.deque = collections.deque(maxlen=config.buffer_size)
        self.reset()

    @property
    def num_weights(self) -> int:
        """Rows of W: the m hidden units plus the bias."""
        return self.config.num_centres + 1

    def reset(self) -> None:
        """Forget everything: zero weights (nn = 0, the nominal model), fresh covariance."""
        self.W = np.zeros((self.num_weights, N_OUTPUTS))
        self.P = self.config.initial_covariance * np.eye(self.num_weights)
        self.buffer.clear()
        self._errors = np.zeros((self.config.buffer_size, N_OUTPUTS))  # the buffer's err * dt, oldest first
        self.updates = 0

    # --- evaluation ---------------------------------------------------------------------------
    def regressor(self, q) -> np.ndarray:
        """phi(q) = [h_1..h_m, 1] for one feature vector q (5,) or a batch (k, 5)."""
        z = (np.asarray(q, float) - self._mid) / self._half
        d = z[..., None, :] - self.centres
        h = np.exp(-(d * d).sum(-1) * self._inv_2s2)
        phi = np.ones(h.shape[:-1] + (h.shape[-1] + 1,))
        phi[..., :-1] = h
        return phi

    def thrust_features(self, command, lam):
        """The thrust features of `command` (N) under effectiveness `lam`, per `thrust_feature`:
        lam .* command (delivered) or the command itself; numpy arrays or CasADi symbols alike."""
        return lam * command if self.config.thrust_feature == "delivered" else command

    def predict(self, q) -> np.ndarray:
        """nn(q) (m/s^2, m/s^2, rad/s^2) for q (5,) or (k, 5)."""
        return self.regressor(q) @ self.W

    def jacobian(self, q) -> np.ndarray:
        """d nn / d q (3 x 5: rows u', v', r' in m/s^2, rad/s^2; columns the features) at one q."""
        z = (np.asarray(q, float).reshape(N_FEATURES) - self._mid) / self._half
        h = self.regressor(q)[:-1]
        dh_dz = -(h * 2.0 * self._inv_2s2)[:, None] * (z - self.centres)   # (m, 5)
        return self.W[:-1].T @ dh_dz / self._half

    def symbolic(self, q, weights):
        """nn(q) as a CasADi expression; `weights` is a symbolic (m+1) x 3 matrix (the MPC's parameter)."""
        z = (q - ca.DM(self._mid)) / ca.DM(self._half)
        cols = []
        for j in range(self.config.num_centres):
            diff = z - ca.DM(self.centres[j])
            cols.append(ca.exp(-ca.dot(diff, diff) * float(self._inv_2s2[j])))
        phi = ca.vertcat(*cols, 1.0)
        return ca.mtimes(weights.T, phi)

    # --- online training (the feedback-state training dataset) --------------------------------
    def train(self, q, target, dt: float) -> np.ndarray:
        """Add one measured transition (features q, target y in m/s^2 over dt s) and update W.

        Returns the a-priori error y - nn(q) (before this update). Raises RBFError on a
        non-finite sample (the network is left untouched).
        """
        q = np.asarray(q, float).reshape(N_FEATURES)
        y = np.asarray(target, float).reshape(N_OUTPUTS)
        if not (np.isfinite(q).all() and np.isfinite(y).all() and math.isfinite(dt) and dt > 0):
            raise RBFError(f"training sample must be finite with dt > 0: q={q.tolist()}, "
                           f"y={y.tolist()}, dt={dt}")
        phi = self.regressor(q)
        err = y - phi @ self.W
        self.buffer.append((q, y, phi, err * dt))
        n = len(self.buffer)
        if n == self.config.buffer_size:
            self._errors[:-1] = self._errors[1:]  # the deque dropped its oldest entry
        self._errors[n - 1] = err * dt
        if self.config.rule == "rls":
            self._rls_update(phi, err)
        else:
            self._gradient_update()
        self.updates += 1
        return err

    def _rls_update(self, phi: np.ndarray, err: np.ndarray) -> None:
        cfg = self.config
        p_phi = self.P @ phi
        gain = p_phi / (cfg.forgetting + phi @ p_phi)
        self.W += cfg.learning_rate * (gain[:, None] * err)       # outer products by broadcasting
        P = self.P - gain[:, None] * p_phi
        P = 0.5 * (P + P.T)
        if P.trace() / cfg.forgetting <= cfg.max_covariance_trace:
            P /= cfg.forgetting
        P[-1, -1] += cfg.bias_drift
        self.P = P

    def _gradient_update(self) -> None:
        phis = np.array([b[2] for b in self.buffer])
        ys = np.array([b[1] for b in self.buffer])
        errs = ys - phis @ self.W
        norm = 1.0 + (phis ** 2).sum(1, keepdims=True)
        self.W += self.config.learning_rate * (phis / norm).T @ errs / len(phis)

    def residual(self) -> float:
        """RMS a-priori one-step velocity prediction error over the buffer (m/s, rad/s); 0 if empty."""
        if not self.buffer:
            return 0.0
        e = self._errors[:len(self.buffer)].ravel()
        return math.sqrt(e @ e / e.size)

    def weights_flat(self) -> np.ndarray:
        """W flattened column-major (CasADi's layout) for the MPC parameter vector."""
        return self.W.flatten(order="F")

