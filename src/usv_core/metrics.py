"""Path-tracking metrics of a run (S3-S5): cross-track and yaw errors before / after a fault.

Input: sample times t (s), positions xy (m), yaws (rad) and the reference path (a
`usv_core.control.reference` StraightLine or PolylinePath). Cross-track error e_ct is the signed
distance to the path (positive = left of it); the yaw deviation is yaw minus the path tangent at
the projection, wrapped to [-pi, pi).

Windows: "before" = [before_start, t_fault), "after" = [t_fault, end]. `before_start` lets a
report skip the initial approach to the path (S3/S4 start 5 m off the line); the default 0 keeps
the whole pre-fault segment. Without a fault the "after" window is empty (NaN metrics).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_core.control.reference import wrap_angle


def path_errors(xy, yaw, path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cross-track e_ct (m), yaw deviation (rad), progress s (m)) per sample, projecting in order."""
    xy = np.asarray(xy, float).reshape(-1, 2)
    yaw = np.asarray(yaw, float).reshape(-1)
    ct, dev, s = np.empty(len(xy)), np.empty(len(xy)), np.empty(len(xy))
    hint = None
    for i, p in enumerate(xy):
        proj = path.project(p, hint)
        hint = proj.s
        ct[i], dev[i], s[i] = proj.cross_track, wrap_angle(yaw[i] - proj.tangent), proj.s
    return ct, dev, s


def rms(values) -> float:
    v = np.asarray(values, float)
    return float(np.sqrt(np.mean(v ** 2))) if v.size else math.nan


def max_abs(values) -> float:
    v = np.asarray(values, float)
    return float(np.max(np.abs(v))) if v.size else math.nan


@dataclasses.dataclass(frozen=True)
class TrackingMetrics:
    samples: int
    duration: float              # s
    fault_time: float            # s (NaN: no fault)
    before_start: float          # s, start of the "before" window
    rms_ct_before: float         # m
    max_ct_before: float         # m
    rms_ct_after: float          # m
    max_ct_after: float          # m
    rms_yaw_after: float         # rad, RMS yaw deviation from the path tangent after the fault
    max_yaw_after: float         # rad
    yaw_deviation_after: float   # rad, max |yaw(t) - yaw(t_fault)| after the fault (course change)
    final_ct: float              # m, |e_ct| at the last sample

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def tracking_metrics(t, xy, yaw, path, fault_time: float | None = None,
                     before_start: float = 0.0) -> TrackingMetrics:
    """The metrics of the module docstring for one run."""
    t = np.asarray(t, float).reshape(-1)
    yaw = np.asarray(yaw, float).reshape(-1)
    if t.size == 0:
        raise ValueError("tracking_metrics: no samples")
    if not (len(t) == len(yaw) == len(np.asarray(xy).reshape(-1, 2))):
        raise ValueError("tracking_metrics: t, xy and yaw must have the same number of samples")
    ct, dev, _ = path_errors(xy, yaw, path)
    return metrics_from_errors(t, yaw, ct, dev, fault_time, before_start)


def metrics_from_errors(t, yaw, ct, dev, fault_time: float | None = None,
                        before_start: float = 0.0) -> TrackingMetrics:
    """tracking_metrics from already computed path_errors (cross-track ct, yaw deviation dev)."""
    t = np.asarray(t, float).reshape(-1)
    yaw, ct, dev = (np.asarray(a, float).reshape(-1) for a in (yaw, ct, dev))
    if not (len(t) == len(yaw) == len(ct) == len(dev)) or t.size == 0:
        raise ValueError("metrics_from_errors: t, yaw, ct and dev must be non-empty and of one length")
    tf = math.inf if fault_time is None or not math.isfinite(fault_time) else float(fault_time)
    before = (t >= before_start) & (t < tf)
    after = t >= tf
    yaw_change = wrap_angle(yaw[after] - yaw[after][0]) if after.any() else np.empty(0)
    return TrackingMetrics(
        samples=int(t.size), duration=float(t[-1] - t[0]),
        fault_time=float(fault_time) if fault_time is not None else math.nan,
        before_start=float(before_start),
        rms_ct_before=rms(ct[before]), max_ct_before=max_abs(ct[before]),
        rms_ct_after=rms(ct[after]), max_ct_after=max_abs(ct[after]),
        rms_yaw_after=rms(dev[after]), max_yaw_after=max_abs(dev[after]),
        yaw_deviation_after=max_abs(yaw_change), final_ct=float(abs(ct[-1])))
