"""Metrics of the fault estimator in one run: the recorded /usv/fault_estimate (RunData.estimates)
against the truth (/usv/fault, RunData.faults) - present only when the run has estimates.

Each announcement acts from its stamp on (the FaultStatus convention), so "the estimate at t" is
the last announcement stamped at or before t, and so is the truth; times below are these
effective times (a decision made at t acts from t + the estimator's announce delay).

* est_reference_s: when the first true fault became observable: its onset for a proportional
  fault, for a limiting fault the first command above the cap after the onset (None: the cap
  never bound, so there was nothing to detect);
* est_detection_s / est_detection_delay_s: the first time at or after the onset when the
  estimate names a fault, and its delay after the reference;
* est_isolation_correct: the estimate at detection names exactly the faulty thruster;
* est_kind_10s, est_lambda_error_10s, est_tmax_error_10s: the faulty thruster's estimate 10 s
  after the reference: its kind, |lam_hat - lam| (a healthy estimate counts as lam_hat = 1; None
  when the estimate is limiting) or |T_max_hat - T_max| (None unless the estimate is limiting);
* est_false_alarms, est_first_false_alarm_s: announcements of a fault on a thruster whose truth
  at that time is healthy; est_healthy_time_s: the sim time after the estimator's warm-up during
  which the truth was healthy (the exposure of that count);
* est_recovery_delay_s: when the truth clears the fault later, how long until the estimate
  clears it (None: it never did, or the fault was not cleared).
"""
from __future__ import annotations

import math

import numpy as np

from usv_core.faults import FaultKind, FaultState
from usv_core.report.rundata import FaultEvent, RunData

EVALUATION_DELAY = 10.0   # s after the reference at which the estimate's error is measured


def state_at(events: list[FaultEvent], t: float) -> FaultState:
    """The faults in force at t: the last event stamped at or before t (healthy before any)."""
    state = FaultState()
    for e in events:
        if e.time <= t + 1e-9:
            state = e.state
    return state


def estimator_metrics(run: RunData, warmup: float) -> dict:
    """The module docstring's metrics ({} when the run has no estimates)."""
    if not run.estimates or len(run.odom) == 0:
        return {}
    t = run.odom[:, 0]
    out = {"fault_source": run.fault_source, **_false_alarms(run, t, warmup)}
    onset = run.fault_onset
    keys = ("est_reference_s", "est_detection_s", "est_detection_delay_s", "est_isolation_correct",
            "est_kind_10s", "est_lambda_error_10s", "est_tmax_error_10s", "est_recovery_delay_s")
    out.update(dict.fromkeys(keys))
    if onset is None:
        return out
    fault = onset.state.faults[0]
    i = int(fault.thruster)
    reference = onset.time
    if fault.kind is FaultKind.LIMITING:
        after = run.cmd[run.cmd[:, 0] >= onset.time - 1e-9]
        binds = after[np.abs(after[:, 1 + i]) > fault.max_thrust + 1e-9]
        reference = float(binds[0, 0]) if len(binds) else None
    out["est_reference_s"] = reference
    times = [onset.time] + [e.time for e in run.estimates if e.time > onset.time]
    detection = next((tt for tt in times if state_at(run.estimates, tt).faults), None)
    if detection is not None and detection <= t[-1]:
        out["est_detection_s"] = detection
        named = {int(f.thruster) for f in state_at(run.estimates, detection).faults}
        out["est_isolation_correct"] = named == {i}
        if reference is not None:
            out["est_detection_delay_s"] = max(0.0, detection - reference)
    if reference is not None and reference + EVALUATION_DELAY <= t[-1]:
        estimate = state_at(run.estimates, reference + EVALUATION_DELAY)[fault.thruster]
        kind = estimate.kind if estimate is not None else FaultKind.NONE
        out["est_kind_10s"] = kind.name.lower()
        if fault.kind is FaultKind.PROPORTIONAL and kind is not FaultKind.LIMITING:
            lam_hat = estimate.effectiveness if estimate is not None else 1.0
            out["est_lambda_error_10s"] = abs(lam_hat - fault.effectiveness)
        if fault.kind is FaultKind.LIMITING and kind is FaultKind.LIMITING:
            out["est_tmax_error_10s"] = abs(estimate.max_thrust - fault.max_thrust)
    cleared = next((e.time for e in run.faults if e.time > onset.time and e.state[fault.thruster] is None), None)
    if cleared is not None:
        times = [cleared] + [e.time for e in run.estimates if e.time > cleared]
        back = next((tt for tt in times if state_at(run.estimates, tt)[fault.thruster] is None), None)
        out["est_recovery_delay_s"] = back - cleared if back is not None and back <= t[-1] else None
    return out


def _false_alarms(run: RunData, t: np.ndarray, warmup: float) -> dict:
    alarms, first, previous = 0, None, FaultState()
    for e in run.estimates:
        truth = state_at(run.faults, e.time)
        for f in e.state.faults:
            if previous[f.thruster] is None and truth[f.thruster] is None:
                alarms += 1
                first = e.time if first is None else first
        previous = e.state
    healthy = np.array([not state_at(run.faults, tt).faults for tt in t[:-1]]) & (t[:-1] >= t[0] + warmup)
    exposure = float(np.sum(np.diff(t)[healthy])) if len(t) > 1 else 0.0
    return {"est_false_alarms": alarms, "est_first_false_alarm_s": first, "est_healthy_time_s": exposure}


def estimate_series(run: RunData, thruster: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t, lam_hat, T_max_hat, detected) of one thruster at every odometry sample, from the
    announcements: lam_hat 1 and T_max_hat NaN unless the estimate says otherwise."""
    t = run.odom[:, 0]
    lam = np.ones(len(t))
    cap = np.full(len(t), math.nan)
    for e in sorted(run.estimates, key=lambda ev: ev.time):
        f = e.state[thruster]
        on = t >= e.time - 1e-9
        lam[on] = f.effectiveness if f and f.kind is FaultKind.PROPORTIONAL else 1.0
        cap[on] = f.max_thrust if f and f.kind is FaultKind.LIMITING else math.nan
    return t, lam, cap, (lam < 1.0) | np.isfinite(cap)


def truth_series(run: RunData, thruster: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, lam, T_max) of the true fault of one thruster at every odometry sample."""
    t = run.odom[:, 0]
    lam, cap = np.ones(len(t)), np.full(len(t), math.nan)
    for i, tt in enumerate(t):
        f = state_at(run.faults, tt)[thruster]
        if f is not None:
            lam[i] = f.effectiveness if f.kind is FaultKind.PROPORTIONAL else 1.0
            cap[i] = f.max_thrust if f.kind is FaultKind.LIMITING else math.nan
    return t, lam, cap
