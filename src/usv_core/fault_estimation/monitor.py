"""Detection, fault-kind decision and estimation for one thruster (steps 3-4 of the fault estimator;
usv_core.fault_estimation).

Each transition gives the thruster's commanded thrust T (N, the healthy saturation applied, as
the plant applies it) and the thrust it delivered as the calibrated residual says, y = T - deficit,
with the residual's noise level sigma (N). The thruster's model is one of

    healthy          y = T
    proportional     y = lam T                      (paper eq. 28; 0 <= lam <= 1)
    limiting         y = clip(T, -T_max, T_max)     (paper eq. 32; 0 < T_max < healthy maximum)

Detection (Page's two-sided CUSUM on the innovation eps = y - model(T), the delivered thrust
minus what the current model predicts, before this sample refits it):

    g_deficit = max(0, g_deficit - eps - nu),   g_surplus = max(0, g_surplus + eps - nu)

with the drift nu = max(cusum_drift, noise_factor sigma): the smallest change worth detecting
(half the smallest deficit in Page's rule, here bounded below by the residual's noise, so a
calibration that leaves the disturbance in raises it). A statistic above the threshold h is a
change; the change time is the sample after the statistic last left zero (the CUSUM's own
change-time estimate), and a new segment of samples starts there. The deficit alarm detects a
fault; the surplus alarm a fault that was cleared or weakened.

Decision and estimation (on the segment's samples, the last `window` s of them; the generalised
likelihood ratio of each hypothesis with its parameter at its least-squares value, as in
Willsky and Jones's GLR for jumps of unknown size):

    proportional:  lam = sum(y T) / sum(T^2)                  (clipped to [0, 1])
    limiting:      T_max minimising sum (y - clip(T, T_max))^2 (exact: over the sorted commands)

each scored by its sum of squared residuals in units of sigma^2. At a change the segment is a
fault only if the best fault model beats `healthy` by `significance` and explains a mean
deficit of at least nu. A steady command cannot tell the kinds apart (both fit the first samples
exactly), so a new fault is read as proportional unless limiting fits better by `kind_margin`:
the controller, told lam_hat, raises the command, and a cap shows within a step or two as a
delivered thrust that does not follow it. (Read as a cap first instead, a proportional fault
shows as a deficit below the cap just as fast; in closed-loop trials the two orders gave the
same mean tracking cost, the proportional one the smaller worst case: docs/fault_estimation.md.)
Within a segment the kind switches only when the other kind is better by `kind_margin`
(hysteresis). The confidence is the Akaike weight of the decided model among healthy,
proportional and limiting (healthy segments: 1 minus the CUSUM statistics' share of h).

Observability. A cap shows only while the command exceeds it. T_max is estimated from the
samples where the fitted cap binds; when none of the segment's samples binds any more (the
controller now keeps the command below the estimate) the estimate is held and reported as not
observable; likewise a limiting fault that has been cleared cannot be seen while the commands
stay under the cap.
"""
from __future__ import annotations

import collections
import dataclasses
import math

import numpy as np

from usv_core.faults import FaultKind

#: The smallest cap reported as a limiting fault (N); a fitted cap below it reads as lam = 0.
MIN_CAP = 0.5


@dataclasses.dataclass(frozen=True)
class ThrusterModel:
    kind: FaultKind = FaultKind.NONE
    value: float = math.nan     # lam (PROPORTIONAL) or T_max in N (LIMITING)

    def delivered(self, thrust):
        if self.kind is FaultKind.PROPORTIONAL:
            return self.value * thrust
        if self.kind is FaultKind.LIMITING:
            return np.clip(thrust, -self.value, self.value)
        return thrust


@dataclasses.dataclass(frozen=True)
class Fit:
    model: ThrusterModel
    ssr: float                  # N^2, sum of squared residuals over the samples
    std: float = math.nan       # the parameter's standard deviation (lam, or N)
    binding: int = 0            # LIMITING: samples where the cap binds


def fit_healthy(T: np.ndarray, y: np.ndarray) -> Fit:
    return Fit(ThrusterModel(), float(np.sum((y - T) ** 2)))


def fit_proportional(T: np.ndarray, y: np.ndarray, sigma: float) -> Fit:
    energy = float(T @ T)
    lam = float(np.clip((y @ T) / energy, 0.0, 1.0)) if energy > 0 else 1.0
    std = sigma / math.sqrt(energy) if energy > 0 else math.inf
    return Fit(ThrusterModel(FaultKind.PROPORTIONAL, lam), float(np.sum((y - lam * T) ** 2)), std)


def fit_limiting(T: np.ndarray, y: np.ndarray, sigma: float, max_thrust: float) -> Fit | None:
    """The cap c minimising sum (y - clip(T, -c, c))^2, or None if no cap binds on these samples.

    Exact: with the samples sorted by |T|, the samples [m, n) bind and c is their mean delivered
    thrust, kept between |T|_(m-1) and |T|_(m); every split m is scored at once."""
    order = np.argsort(np.abs(T), kind="stable")
    a = np.abs(T)[order]
    z = (np.sign(T) * y)[order]              # delivered in the command's direction
    n = len(a)
    free = np.concatenate(([0.0], np.cumsum((z - a) ** 2)))[:n]     # samples [0, m) below the cap
    s1 = np.concatenate(([0.0], np.cumsum(z)))
    s2 = np.concatenate(([0.0], np.cumsum(z * z)))
    k = n - np.arange(n)                                             # binding samples of split m
    tail1, tail2 = s1[n] - s1[:n], s2[n] - s2[:n]
    lower = np.maximum(np.concatenate(([0.0], a[:-1])), MIN_CAP)
    c = np.minimum(np.maximum(tail1 / k, lower), a)
    ssr = free + tail2 - 2.0 * c * tail1 + k * c * c
    valid = (c < a) & (c < max_thrust)
    if not valid.any():
        return None
    m = int(np.argmin(np.where(valid, ssr, np.inf)))
    return Fit(ThrusterModel(FaultKind.LIMITING, float(c[m])), float(max(ssr[m], 0.0)),
               sigma / math.sqrt(k[m]), int(k[m]))


def akaike_weights(scores: dict) -> dict:
    """{name: weight} from {name: (ssr / sigma^2, parameters)} (AIC = score + 2 k)."""
    aic = {name: s + 2.0 * k for name, (s, k) in scores.items()}
    best = min(aic.values())
    w = {name: math.exp(-0.5 * (a - best)) for name, a in aic.items()}
    total = sum(w.values())
    return {name: v / total for name, v in w.items()}


@dataclasses.dataclass(frozen=True)
class MonitorStep:
    """One thruster after one transition (the status message's per-thruster part)."""

    commanded: float            # N
    delivered: float            # N, as the calibrated residual says
    innovation: float           # N, delivered - the model's prediction (before this sample)
    drift: float                # N, the CUSUM's nu
    threshold: float            # N, the CUSUM's h
    cusum_deficit: float        # N
    cusum_surplus: float        # N
    model: ThrusterModel        # the decision after this transition
    confidence: float           # 0..1
    effectiveness_std: float    # of lam (PROPORTIONAL; nan otherwise)
    max_thrust_std: float       # N (LIMITING; nan otherwise)
    binding: int                # LIMITING: segment samples where the cap binds
    max_thrust_observable: bool  # LIMITING: the cap binds on the segment's recent samples
    onset: float                # s, the current segment's change time (nan when healthy)
    samples: int                # in the current segment (0 when healthy)
    change: str                 # "" or what changed at this transition (for the log)


class ThrusterMonitor:
    """The CUSUM, the segment and the decision of one thruster (module docstring)."""

    def __init__(self, config, max_thrust: float):
        self.config = config
        self.max_thrust = float(max_thrust)
        self.reset()

    def reset(self) -> None:
        self.model = ThrusterModel()
        self.g_deficit = self.g_surplus = 0.0
        self._left_zero = [None, None]       # time of the first sample after each statistic was 0
        self._history = collections.deque()  # recent (t, T, y), `window` s: a segment's start
        self.segment: collections.deque | None = None  # (t, T, y) since the change; None while healthy
        self.onset = math.nan
        self._fit = None
        self._confidence = 1.0
        self._threshold_now = self.config.cusum_threshold

    @property
    def healthy(self) -> bool:
        return self.model.kind is FaultKind.NONE

    @property
    def suspecting(self) -> bool:
        """A change is building up: either statistic past half its threshold."""
        return max(self.g_deficit, self.g_surplus) > 0.5 * self._threshold_now

    def step(self, t: float, commanded: float, delivered: float, sigma: float, detecting: bool) -> MonitorStep:
        c = self.config
        nu = max(c.cusum_drift, c.noise_factor * sigma)
        h = max(c.cusum_threshold, 2.0 * c.noise_factor * sigma)
        self._threshold_now = h
        eps = delivered - float(self.model.delivered(commanded))
        sample = (t, commanded, delivered)
        self._history.append(sample)
        while self._history and self._history[0][0] < t - c.window:
            self._history.popleft()
        if self.segment is not None:
            self.segment.append(sample)
            while self.segment[0][0] < t - c.window:
                self.segment.popleft()
        change = ""
        if detecting:
            change = self._cusum(t, eps, nu, h, sigma)
            if not change and self.segment is not None:
                self._refit(sigma)
        fit = self._fit
        binding_now = bool(fit is not None and fit.model.kind is FaultKind.LIMITING and fit.binding > 0
                           and self._binds_recently(fit.model.value))
        if self.healthy:
            self._confidence = 1.0 - min(1.0, max(self.g_deficit, self.g_surplus) / h)
        return MonitorStep(
            commanded=commanded, delivered=delivered, innovation=eps, drift=nu, threshold=h,
            cusum_deficit=self.g_deficit, cusum_surplus=self.g_surplus, model=self.model,
            confidence=self._confidence,
            effectiveness_std=fit.std if fit is not None and self.model.kind is FaultKind.PROPORTIONAL else math.nan,
            max_thrust_std=fit.std if fit is not None and self.model.kind is FaultKind.LIMITING else math.nan,
            binding=fit.binding if fit is not None and self.model.kind is FaultKind.LIMITING else 0,
            max_thrust_observable=binding_now, onset=self.onset,
            samples=len(self.segment) if self.segment is not None else 0, change=change)

    # --- step 3: detection -------------------------------------------------------------------------
    def _cusum(self, t: float, eps: float, nu: float, h: float, sigma: float) -> str:
        for i, value in enumerate((-eps - nu, eps - nu)):
            g = (self.g_deficit, self.g_surplus)[i] + value
            if g <= 0.0:
                g, self._left_zero[i] = 0.0, None
            elif self._left_zero[i] is None:
                self._left_zero[i] = t
            if i == 0:
                self.g_deficit = g
            else:
                self.g_surplus = g
        for i, g in enumerate((self.g_deficit, self.g_surplus)):
            if g > h:
                return self._start_segment(self._left_zero[i], sigma, ("deficit", "surplus")[i])
        return ""

    def _start_segment(self, onset: float, sigma: float, direction: str) -> str:
        """A change at `onset`: decide on the samples since then; the statistics restart."""
        self.g_deficit = self.g_surplus = 0.0
        self._left_zero = [None, None]
        samples = [s for s in self._history if s[0] >= onset]
        _, T, y = (np.array(v) for v in zip(*samples))
        before = self.model
        fits = self._fits(T, y, sigma)
        healthy, fault = fits["healthy"], min((fits[k] for k in ("proportional", "limiting") if fits[k]),
                                              key=lambda f: f.ssr)
        # A new fault: proportional unless limiting fits better by the margin (module docstring).
        prefer = fits["proportional"]
        if fits["limiting"] is not None and fits["limiting"].ssr < prefer.ssr - self.config.kind_margin * sigma ** 2:
            prefer = fits["limiting"]
        explained = float(np.mean(np.abs(T - prefer.model.delivered(T))))
        is_fault = (healthy.ssr - fault.ssr > self.config.significance * sigma ** 2
                    and explained >= max(self.config.cusum_drift, self.config.noise_factor * sigma))
        if is_fault:
            self.segment, self.onset = collections.deque(samples), float(onset)
            self._set(prefer, fits, sigma)
        else:
            self.segment, self.onset, self._fit = None, math.nan, None
            self.model = ThrusterModel()
        return (f"{direction} change from t = {onset:.2f} s: {_describe(before)} -> {_describe(self.model)}"
                if self.model != before else "")

    # --- step 4: decision and estimation on the segment ----------------------------------------------
    def _fits(self, T, y, sigma) -> dict:
        return {"healthy": fit_healthy(T, y), "proportional": fit_proportional(T, y, sigma),
                "limiting": fit_limiting(T, y, sigma, self.max_thrust)}

    def _refit(self, sigma: float) -> None:
        _, T, y = (np.array(v) for v in zip(*self.segment))
        fits = self._fits(T, y, sigma)
        current = self.model.kind
        if fits["limiting"] is None and current is FaultKind.LIMITING:
            # No sample binds any more: the cap is held from the last samples where it did.
            held = Fit(self.model, float(np.sum((y - self.model.delivered(T)) ** 2)), self._fit.std, 0)
            fits["limiting"] = held
        own = fits["proportional"] if current is FaultKind.PROPORTIONAL else fits["limiting"]
        other = fits["limiting"] if current is FaultKind.PROPORTIONAL else fits["proportional"]
        chosen = own
        if other is not None and other.ssr < own.ssr - self.config.kind_margin * sigma ** 2:
            chosen = other
        self._set(chosen, fits, sigma)

    def _set(self, chosen: Fit, fits: dict, sigma: float) -> None:
        s2 = sigma ** 2
        scores = {"healthy": (fits["healthy"].ssr / s2, 0), "proportional": (fits["proportional"].ssr / s2, 1)}
        if fits["limiting"] is not None:
            scores["limiting"] = (fits["limiting"].ssr / s2, 1)
        name = "proportional" if chosen.model.kind is FaultKind.PROPORTIONAL else "limiting"
        self._confidence = akaike_weights(scores).get(name, 0.0)
        self._fit = chosen
        self.model = chosen.model

    def _binds_recently(self, cap: float) -> bool:
        """Did a command exceed the cap within the last second of the segment?"""
        if not self.segment:
            return False
        t_last = self.segment[-1][0]
        for t, T, _ in reversed(self.segment):
            if t < t_last - 1.0:
                return False
            if abs(T) > cap:
                return True
        return False


def _describe(model: ThrusterModel) -> str:
    if model.kind is FaultKind.PROPORTIONAL:
        return f"proportional lambda = {model.value:.3f}"
    if model.kind is FaultKind.LIMITING:
        return f"limiting T_max = {model.value:.1f} N"
    return "healthy"
