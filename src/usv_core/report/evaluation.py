"""Metrics of one recorded run: `evaluate_run(run) -> dict` (JSON-ready; NaN/None = not applicable).

* Tracking (usv_core.metrics: path_errors, metrics_from_errors = tracking_metrics): RMS and max cross-track error before the fault
  (the whole pre-fault segment, and "settled" from the scenario's settle_time) and after it, the
  yaw deviation from the path after it, the final cross-track error, the speed made good along
  the path after it.
* Collisions (/usv/collision, the plant's hull circle against /map): the number of contact events,
  the first contact (time, position), the minimum hull clearance over the run and after the fault.
* Safety corridor: the planner keeps the hull `hull.radius + hull.safety_margin` from every
  obstacle, so while |cross-track| <= safety_margin the hull cannot touch anything the plan
  avoided. Reported: whether and for how long the vessel was outside that corridor.
* Goal: the first time the vessel is within the plan's goal radius of the goal (S2/S5), and the
  distance to the goal at the end.
* Lag behind the plan's clock (`reference.tracking: time`; 0 with path following): the largest
  lag after the fault (m, the controller status's `lag`).
* Commands at the onset (the `ONSET_WINDOW_S` after the fault, and as a control the same span
  before it): the least and largest command of either thruster, the commands' total variation
  (sum of |T_k+1 - T_k| over both thrusters, N: chatter), and `thrust_reversal_after_fault`, a
  command below 0 N in the window. At cruise both thrusters push forward (~36 N), so a negative
  command there is the MPC reversing a thruster; on a failed thruster (lam = 0) it delivers
  nothing, yet it shows a model that credits that thruster with authority. The same split by
  side: `reversal_faulted_after_fault` on a thruster with a fault, `reversal_healthy_after_fault`
  on one without (with one thruster lost, the other going astern to turn is a healthy reversal).
* Solver: solve-time statistics of /controller/status (ms), fallback steps, commands vs odometry.
* Fault estimator (only when the run has /usv/fault_estimate): detection delay, isolation,
  estimate errors 10 s on, false alarms and their exposure (usv_core.report.estimation).
"""
from __future__ import annotations

import math

import numpy as np

from usv_core.fault_estimation import FaultEstimatorConfig
from usv_core.faults import FaultState, Thruster
from usv_core.metrics import metrics_from_errors
from usv_core.report.estimation import estimator_metrics
from usv_core.report.rundata import RunData

ONSET_WINDOW_S = 10.0   # s after (and before) the fault's onset judged by the command metrics


def _f(value) -> float | None:
    """JSON-friendly float: None for NaN / missing."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _speed_after(t, progress, t_fault) -> float | None:
    """The speed made good along the path from the fault to the end of the run (m/s)."""
    if t_fault is None:
        return None
    i = int(np.searchsorted(t, t_fault - 1e-9))
    if i >= len(t) - 1:
        return None
    return (progress[-1] - progress[i]) / (t[-1] - t[i])


def evaluate_run(run: RunData, vessel=None) -> dict:
    """The module docstring's metrics of `run`."""
    vessel = vessel or run.vessel()
    odom = run.odom
    out: dict = {"run": str(run.run_dir), "scenario": run.scenario, "controller": run.controller,
                 "label": run.label}
    if len(odom) == 0:
        out["odometry_samples"] = 0
        return out
    t, xy, yaw = odom[:, 0], odom[:, 1:3], odom[:, 3]
    onset = run.fault_onset
    t_fault = onset.time if onset else None
    path = run.reference_path()
    settle = float(run.section("scenario").get("settle_time", 0.0))
    ct, dev, progress = run.path_errors()
    whole = metrics_from_errors(t, yaw, ct, dev, t_fault)
    settled = metrics_from_errors(t, yaw, ct, dev, t_fault, before_start=settle)
    fault_xy = xy[run.odom_index(t_fault)] if onset else None
    out.update({
        "sim_time_s": _f(t[-1] - t[0]), "first_sample_s": _f(t[0]), "odometry_samples": int(len(t)),
        "fault": onset.describe() if onset else "none",
        "fault_time_s": _f(t_fault),
        "fault_x_m": _f(fault_xy[0]) if onset else None,
        "fault_y_m": _f(fault_xy[1]) if onset else None,
        "settle_time_s": settle,
        "rms_ct_before_m": _f(whole.rms_ct_before), "max_ct_before_m": _f(whole.max_ct_before),
        "rms_ct_before_settled_m": _f(settled.rms_ct_before),
        "max_ct_before_settled_m": _f(settled.max_ct_before),
        "rms_ct_after_m": _f(whole.rms_ct_after), "max_ct_after_m": _f(whole.max_ct_after),
        "rms_yaw_after_rad": _f(whole.rms_yaw_after), "max_yaw_after_rad": _f(whole.max_yaw_after),
        "yaw_change_after_rad": _f(whole.yaw_deviation_after), "final_ct_m": _f(whole.final_ct),
        "path_length_m": _f(path.length), "final_progress_m": _f(progress[-1]),
        "speed_after_mps": _f(_speed_after(t, progress, t_fault)),
    })
    # Safety corridor |e_ct| <= safety_margin (after the settle time: S3/S4 start off the line).
    corridor = float(vessel.hull.safety_margin)
    judged = t >= settle
    outside = judged & (np.abs(ct) > corridor)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    out.update({"corridor_half_width_m": corridor, "left_corridor": bool(outside.any()),
                "time_outside_corridor_s": _f(outside.sum() * dt),
                "first_corridor_exit_s": _f(t[outside][0]) if outside.any() else None})
    out.update(_collision_metrics(run, t_fault))
    out.update(_goal_metrics(run, t, xy))
    out["max_lag_after_fault_m"] = _max_lag_after(run.status, t_fault, t[-1])
    out.update(onset_command_metrics(run.cmd, t_fault, onset.state if onset else None))
    out.update(_solver_metrics(run))
    warmup = float(run.section("fault_estimator").get("warmup", FaultEstimatorConfig().warmup))
    out.update(estimator_metrics(run, warmup))
    return out


def _max_lag_after(status: np.ndarray, t_fault, t_last: float) -> float | None:
    """The largest status lag (m) of the periods from the fault on (the last odometry sample, at
    t_last, has no period: a graph's controller may answer it all the same); None without a fault
    or a recorded lag."""
    if t_fault is None or len(status) == 0:
        return None
    lag = status[(status[:, 0] >= t_fault) & (status[:, 0] < t_last), 6]
    lag = lag[np.isfinite(lag)]
    return _f(lag.max()) if len(lag) else None


def _collision_metrics(run: RunData, t_fault) -> dict:
    col = run.collision
    if len(col) == 0:
        return {"collision_checked": False, "collisions": None, "min_clearance_m": None,
                "min_clearance_after_fault_m": None, "first_collision_s": None}
    t, hit, clearance, count = col[:, 0], col[:, 1] > 0.5, col[:, 2], col[:, 3]
    first = float(t[hit][0]) if hit.any() else None
    after = t >= t_fault if t_fault is not None else np.zeros(len(t), bool)
    res = {"collision_checked": True, "collision_check_from_s": _f(t[0]),
           "collisions": int(count.max()), "in_collision_steps": int(hit.sum()),
           "min_clearance_m": _f(clearance.min()),
           "min_clearance_after_fault_m": _f(clearance[after].min()) if after.any() else None,
           "first_collision_s": _f(first), "first_collision_xy_m": None}
    if first is not None and len(run.odom):
        res["first_collision_xy_m"] = [_f(v) for v in run.odom[run.odom_index(first), 1:3]]
    return res


def _goal_metrics(run: RunData, t, xy) -> dict:
    goal = run.goal()
    if goal is None:
        return {"goal_xy_m": None, "goal_radius_m": None, "goal_reached": None, "time_to_goal_s": None,
                "final_goal_distance_m": None}
    centre, radius = goal
    d = np.hypot(xy[:, 0] - centre[0], xy[:, 1] - centre[1])
    inside = d <= radius
    return {"goal_xy_m": centre.tolist(), "goal_radius_m": radius, "goal_reached": bool(inside.any()),
            "time_to_goal_s": _f(t[inside][0] - t[0]) if inside.any() else None,
            "final_goal_distance_m": _f(d[-1])}


def onset_command_metrics(cmd: np.ndarray, t_fault, faults: FaultState | None = None) -> dict:
    """The module docstring's onset command metrics of `cmd` ((n, 3): t s, T_l, T_r N; None = not
    applicable: no fault, or no command in the window); `faults`, the onset's, splits the reversal
    by side (without it the split is None)."""
    res = dict.fromkeys(("min_cmd_before_fault_n", "min_cmd_after_fault_n", "max_cmd_after_fault_n",
                         "cmd_variation_after_fault_n", "thrust_reversal_after_fault",
                         "reversal_faulted_after_fault", "reversal_healthy_after_fault"))
    if t_fault is None or len(cmd) == 0:
        return res
    t, thrust = cmd[:, 0], cmd[:, 1:3]
    before = thrust[(t >= t_fault - ONSET_WINDOW_S) & (t < t_fault)]
    after = thrust[(t >= t_fault) & (t < t_fault + ONSET_WINDOW_S)]
    if len(before):
        res["min_cmd_before_fault_n"] = _f(before.min())
    if len(after):
        res.update({"min_cmd_after_fault_n": _f(after.min()), "max_cmd_after_fault_n": _f(after.max()),
                    "cmd_variation_after_fault_n": _f(np.abs(np.diff(after, axis=0)).sum()),
                    "thrust_reversal_after_fault": bool(after.min() < 0.0)})
        if faults is not None:
            faulted = np.array([faults[side] is not None for side in Thruster])
            reversed_ = after.min(axis=0) < 0.0
            res["reversal_faulted_after_fault"] = bool((reversed_ & faulted).any())
            res["reversal_healthy_after_fault"] = bool((reversed_ & ~faulted).any())
    return res


def _solver_metrics(run: RunData) -> dict:
    st = run.status
    odom_stamps = np.round(run.odom[:, 0], 6).tolist()
    cmd_list = np.round(run.cmd[:, 0], 6).tolist() if len(run.cmd) else []
    cmd_stamps = set(cmd_list)
    delivered = {round(float(r[0]), 6): r[1:] for r in run.actual}
    # An odometry stamp without a recorded command (the last sample has no period: the run ended
    # there): zero delivered thrust recorded for that period = the plant's command timeout (or a
    # rejected command); thrust delivered = the command reached the plant and only the recorder
    # missed it; nothing recorded for the period = the recorder missed its messages (a plant
    # timeout would be in the plant's log).
    missing = [s for s in odom_stamps[:-1] if s not in cmd_stamps]
    zero = sum(1 for s in missing if s in delivered and not np.any(delivered[s] != 0.0))
    # The commands of the run's periods: a graph's controller may also answer the last odometry,
    # whose command no step applies (the core loop has none for it).
    periods = set(odom_stamps[:-1])
    res = {"commands": sum(1 for s in cmd_list if s in periods),
           "odometry_without_command": len(missing),
           "zero_thrust_steps_without_command": int(zero), "commands_missing_from_bag": len(missing) - int(zero),
           "stamps_without_command_s": [float(s) for s in missing[:20]]}
    if len(st) == 0:
        return {**res, "solve_time_mean_ms": None, "solve_time_p50_ms": None, "solve_time_p95_ms": None,
                "solve_time_p99_ms": None, "solve_time_max_ms": None, "fallback_steps": None,
                "not_ok_steps": None}
    ms = st[:, 1] * 1e3
    return {**res, "solve_time_mean_ms": _f(ms.mean()), "solve_time_p50_ms": _f(np.percentile(ms, 50)),
            "solve_time_p95_ms": _f(np.percentile(ms, 95)), "solve_time_p99_ms": _f(np.percentile(ms, 99)),
            "solve_time_max_ms": _f(ms.max()), "fallback_steps": int((st[:, 2] != 0).sum()),
            "not_ok_steps": int((st[:, 3] < 0.5).sum())}
