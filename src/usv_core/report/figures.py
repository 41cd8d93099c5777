"""PNG figures of recorded runs like the paper's Figs. 7-15, several runs on the same axes.

`write_figures(runs, out_dir) -> list[Path]` draws, for runs of one scenario (e.g. traditional
vs rbf_ftc):

* trajectory.png   — the vessel's path over the chart (obstacles of /map), the planned path or the
                     reference line, the fault onset and any collision; with an enlarged view
                     around the fault onset (Figs. 7, 8a, 12a, 15);
* yaw.png          — yaw angle (Figs. 8b, 12b);
* displacement.png — x and y displacement (Figs. 8c-d, 12c-d);
* speed.png        — forward speed u and lateral speed v (Figs. 9, 13);
* thrust.png       — left and right delivered thrust (Figs. 10a-b, 14a-b);
* force_moment.png — surge force tau_u = T_l + T_r and yaw moment tau_r = l (T_r - T_l), from the
                     MPC's command (Figs. 10c-d, 14c-d);
* mpc_vs_real.png  — each thruster's MPC output against the delivered ("real") thrust (Fig. 11);
* tracking.png     — cross-track error with the safety corridor, and the hull clearance;
* fault_window.png — cross-track error, yaw deviation and thrust (MPC output and real) around the
                     fault onset, on the time since each run's onset;
* estimate.png     — runs with a fault estimator: lambda_hat(t) and T_max_hat(t) of each faulty
                     thruster (/usv/fault_estimate) against the truth (/usv/fault), the
                     detection time marked;
* plan.png         — planning-only runs (S2, Fig. 7): the planned paths over the chart.

Time axes are sim time (s); a dotted vertical line marks each run's fault onset. Matplotlib's
object API with the Agg canvas (no pyplot, no global state).
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from usv_core.control.reference import StraightLine
from usv_core.report.estimation import estimate_series, truth_series
from usv_core.report.rundata import RunData, display_name

COLOURS = {"traditional": "tab:red", "ftc": "tab:green", "rbf": "tab:orange", "rbf_ftc": "tab:blue"}
OTHER_COLOURS = ("tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")
DPI = 110


def colour(run: RunData, index: int) -> str:
    return COLOURS.get(run.label, OTHER_COLOURS[index % len(OTHER_COLOURS)])


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=DPI)
    return path


def _mark_faults(ax, runs: Sequence[RunData]) -> None:
    for i, run in enumerate(runs):
        onset = run.fault_onset
        if onset is not None:
            ax.axvline(onset.time, color=colour(run, i), linestyle=":", linewidth=1.0)


def _time_series(runs, out: Path, title: str, panels, hlines: dict | None = None,
                 xlabel: str = "t (s, sim time)", mark_faults: bool = True, vline: float | None = None) -> Path:
    """panels: [(y label, [(fn(run) -> (t, y) or None, linestyle, label suffix)])] -> one subplot
    per panel; hlines: {panel index: [y values]} drawn as grey dashed lines (limits, corridors)."""
    fig = Figure(figsize=(9, 2.6 * len(panels) + 0.6))
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for k, (ax, (ylabel, series)) in enumerate(zip(axes, panels)):
        for i, run in enumerate(runs):
            for fn, style, suffix in series:
                data = fn(run)
                if data is None or len(data[0]) == 0:
                    continue
                ax.plot(data[0], data[1], style, color=colour(run, i), linewidth=1.0,
                        label=display_name(run.label) + suffix)
        if mark_faults:
            _mark_faults(ax, runs)
        if vline is not None:
            ax.axvline(vline, color="k", linestyle=":", linewidth=1.0)
        for y in (hlines or {}).get(k, []):
            ax.axhline(y, color="0.4", linestyle="--", linewidth=0.8)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel(xlabel)
    axes[0].set_title(title + "  (dotted: fault onset)")
    fig.tight_layout()
    return _save(fig, out)


def _draw_chart(ax, run: RunData) -> None:
    chart = run.chart
    if chart is None:
        return
    w, h = chart.size_m
    ox, oy = chart.origin[0], chart.origin[1]
    ax.imshow(chart.blocked, origin="lower", extent=(ox, ox + w, oy, oy + h), cmap="Greys",
              vmin=0, vmax=1.6, interpolation="nearest")


def _draw_reference(ax, run: RunData, xlim) -> None:
    path = run.reference_path()
    if isinstance(path, StraightLine):
        s = np.array([xlim[0] - path.origin[0], xlim[1] - path.origin[0]])
        pts, _ = path.point(s)
        ax.plot(pts[:, 0], pts[:, 1], "k--", linewidth=1.0, label="reference line")
    else:
        ax.plot(path.points[:, 0], path.points[:, 1], "k--", linewidth=1.0, label="planned path")


def trajectory_figure(runs: Sequence[RunData], out: Path) -> Path:
    base = runs[0]
    onsets = [(run.fault_onset, run) for run in runs if run.fault_onset is not None]
    fig = Figure(figsize=(13, 6.2) if onsets else (8, 6.2))
    axes = fig.subplots(1, 2 if onsets else 1, squeeze=False)[0]
    xs = np.concatenate([r.odom[:, 1] for r in runs if len(r.odom)] or [np.zeros(1)])
    for k, ax in enumerate(axes):
        _draw_chart(ax, base)
        _draw_reference(ax, base, (xs.min(), xs.max()))
        for i, run in enumerate(runs):
            if len(run.odom) == 0:
                continue
            ax.plot(run.odom[:, 1], run.odom[:, 2], "-", color=colour(run, i), linewidth=1.2,
                    label=display_name(run.label))
            onset = run.fault_onset
            if onset is not None:
                j = run.odom_index(onset.time)
                ax.plot(run.odom[j, 1], run.odom[j, 2], "x", color=colour(run, i), markersize=9,
                        markeredgewidth=2, label=f"fault onset ({onset.describe()})" if k == 0 else None)
            if len(run.collision):
                hit = run.collision[:, 1] > 0.5
                if hit.any():
                    tj = run.collision[hit, 0]
                    idx = run.odom_index(tj)
                    ax.plot(run.odom[idx, 1], run.odom[idx, 2], "o", color=colour(run, i), markersize=5,
                            markerfacecolor="none", label="collision" if k == 0 else None)
        goal = base.goal()
        if goal is not None:
            ax.add_patch(_circle(goal[0], goal[1]))
        if base.chart is not None:
            ax.set_aspect("equal")  # over a chart; a line scenario's metres-off-the-line need stretching
        ax.set_xlabel("x (m, east)")
        ax.set_ylabel("y (m, north)")
        ax.grid(True, alpha=0.3)
    axes[0].set_title(f"{base.scenario}: trajectories" + (" over the chart" if base.chart is not None else ""))
    if base.chart is None:
        axes[0].set_xlim(xs.min() - 5, xs.max() + 5)
    else:
        w, h = base.chart.size_m
        axes[0].set_xlim(base.chart.origin[0], base.chart.origin[0] + w)
        axes[0].set_ylim(base.chart.origin[1], base.chart.origin[1] + h)
    axes[0].legend(loc="best", fontsize=8)
    if onsets:
        onset, run = onsets[0]
        j = run.odom_index(onset.time)
        cx, cy = run.odom[j, 1], run.odom[j, 2]
        # The enlarged view: from just before the onset to 60 s of sim time after it.
        pts = np.vstack([r.odom[(r.odom[:, 0] >= onset.time - 10) & (r.odom[:, 0] <= onset.time + 60), 1:3]
                         for r in runs if len(r.odom)])
        if base.chart is not None:
            half = max(15.0, 0.6 * float(np.max(np.abs(pts - (cx, cy))))) if len(pts) else 30.0
            axes[1].set_xlim(cx - half, cx + half)
            axes[1].set_ylim(cy - half, cy + half)
        elif len(pts):
            pad = max(0.2, 0.15 * float(np.ptp(pts[:, 1])))
            axes[1].set_xlim(float(pts[:, 0].min()), float(pts[:, 0].max()))
            axes[1].set_ylim(float(pts[:, 1].min()) - pad, float(pts[:, 1].max()) + pad)
        axes[1].set_title("enlarged: 10 s before to 60 s after the fault onset")
    fig.tight_layout()
    return _save(fig, out)


def plan_figure(runs: Sequence[RunData], out: Path) -> Path:
    """Planning-only runs (S2, paper Fig. 7): each run's planned path over the chart, start, goal."""
    fig = Figure(figsize=(9, 7))
    ax = fig.subplots()
    _draw_chart(ax, runs[0])
    for i, run in enumerate(runs):
        plan = run.plan or {}
        ax.plot(run.path_xy[:, 0], run.path_xy[:, 1], "-", color=OTHER_COLOURS[i % len(OTHER_COLOURS)],
                linewidth=1.5, label=f"{run.label}: {plan.get('path_length_m', float('nan')):.0f} m, "
                                     f"cost {plan.get('path_cost', float('nan')):.0f}, seed {plan.get('seed')}")
    ax.plot(*runs[0].path_xy[0], "ks", markersize=6, label="start")
    goal = runs[0].goal()
    if goal is not None:
        ax.add_patch(_circle(goal[0], goal[1]))
    if runs[0].chart is not None:
        w, h = runs[0].chart.size_m
        ax.set_xlim(runs[0].chart.origin[0], runs[0].chart.origin[0] + w)
        ax.set_ylim(runs[0].chart.origin[1], runs[0].chart.origin[1] + h)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{runs[0].scenario}: planned path" + ("s" if len(runs) > 1 else "") + " over the chart")
    fig.tight_layout()
    return _save(fig, out)


def _circle(centre, radius):
    from matplotlib.patches import Circle
    return Circle((float(centre[0]), float(centre[1])), float(radius), fill=False, color="tab:green",
                  linewidth=1.5, label="goal region")


def write_figures(runs: Sequence[RunData], out_dir: str | Path, arm: float,
                  corridor: float | None = None) -> list[Path]:
    """All figures of the module docstring for `runs` (one scenario) into out_dir; their paths.

    `arm` (m): the thrusters' lateral arm l of tau_r = l (T_r - T_l); `corridor` (m): the safety
    corridor's half-width drawn on the cross-track panel (None: not drawn).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    planned = [r for r in runs if not len(r.odom) and r.path_xy is not None]
    runs = [r for r in runs if len(r.odom)]
    if not runs:
        return [plan_figure(planned, out / "plan.png")] if planned else []
    o = lambda col: (lambda r: (r.odom[:, 0], r.odom[:, col]))  # noqa: E731
    cmd = lambda col: (lambda r: (r.cmd[:, 0], r.cmd[:, col]) if len(r.cmd) else None)  # noqa: E731
    act = lambda col: (lambda r: (r.actual[:, 0], r.actual[:, col]) if len(r.actual) else None)  # noqa: E731
    surge = lambda r: (r.cmd[:, 0], r.cmd[:, 1] + r.cmd[:, 2]) if len(r.cmd) else None  # noqa: E731
    moment = lambda r: (r.cmd[:, 0], arm * (r.cmd[:, 2] - r.cmd[:, 1])) if len(r.cmd) else None  # noqa: E731
    files = [trajectory_figure(runs, out / "trajectory.png")]
    files.append(_time_series(runs, out / "yaw.png", "Yaw angle",
                              [("yaw psi (rad)", [(lambda r: (r.odom[:, 0], np.unwrap(r.odom[:, 3])), "-", "")])]))
    files.append(_time_series(runs, out / "displacement.png", "Displacement",
                              [("x (m)", [(o(1), "-", "")]), ("y (m)", [(o(2), "-", "")])]))
    files.append(_time_series(runs, out / "speed.png", "Speed",
                              [("forward speed u (m/s)", [(o(4), "-", "")]),
                               ("lateral speed v (m/s)", [(o(5), "-", "")])]))
    files.append(_time_series(runs, out / "thrust.png", "Delivered thrust",
                              [("left thrust T_l (N)", [(act(1), "-", "")]),
                               ("right thrust T_r (N)", [(act(2), "-", "")])]))
    files.append(_time_series(runs, out / "force_moment.png", "MPC output: surge force and yaw moment",
                              [("surge force tau_u (N)", [(surge, "-", "")]),
                               ("yaw moment tau_r (N m)", [(moment, "-", "")])]))
    files.append(_time_series(runs, out / "mpc_vs_real.png", "MPC output (solid) vs real thrust (dashed)",
                              [("left T_l (N)", [(cmd(1), "-", ": MPC output"), (act(1), "--", ": real")]),
                               ("right T_r (N)", [(cmd(2), "-", ": MPC output"), (act(2), "--", ": real")])]))
    files.append(_tracking_figure(runs, out / "tracking.png", corridor))
    if any(r.fault_onset is not None for r in runs):
        files.append(_fault_window_figure(runs, out / "fault_window.png", corridor))
    if any(r.estimates for r in runs):
        files.append(estimate_figure([r for r in runs if r.estimates], out / "estimate.png"))
    return files


def estimate_figure(runs: Sequence[RunData], out: Path, zoom: tuple[float, float] = (-2.0, 12.0)) -> Path:
    """lambda_hat and T_max_hat of every thruster that is faulty in truth or in an estimate, each
    run's estimate (solid) against the truth (black dashed), a run's detection time dotted; the
    whole run on the left, `zoom` s around the first run's fault onset on the right."""
    names = ("left", "right")
    faulty = [i for i in (0, 1) if any(estimate_series(r, i)[3].any() or np.any(truth_series(r, i)[1] < 1.0)
                                       or np.isfinite(truth_series(r, i)[2]).any() for r in runs)] or [0, 1]
    onset = next((r.fault_onset.time for r in runs if r.fault_onset is not None), None)
    fig = Figure(figsize=(13, 2.4 * 2 * len(faulty) + 0.6))
    axes = fig.subplots(2 * len(faulty), 2, sharex="col", squeeze=False, gridspec_kw={"width_ratios": [2, 1]})
    for k, i in enumerate(faulty):
        for col in (0, 1):
            ax_lam, ax_cap = axes[2 * k, col], axes[2 * k + 1, col]
            t, lam, cap = truth_series(runs[0], i)
            ax_lam.plot(t, lam, "k--", linewidth=1.2, drawstyle="steps-post", label="truth")
            ax_cap.plot(t, cap, "k--", linewidth=1.2, drawstyle="steps-post", label="truth")
            for j, run in enumerate(runs):
                te, lam_hat, cap_hat, detected = estimate_series(run, i)
                label = display_name(run.label) + " estimate"
                ax_lam.plot(te, lam_hat, "-", color=colour(run, j), linewidth=1.2, drawstyle="steps-post", label=label)
                ax_cap.plot(te, cap_hat, ".-", color=colour(run, j), linewidth=1.2, markersize=3,
                            drawstyle="steps-post", label=label)
                start = run.fault_onset.time if run.fault_onset is not None else -np.inf
                first = te[detected & (te >= start - 1e-9)]
                for ax in (ax_lam, ax_cap):
                    if len(first):
                        ax.axvline(first[0], color=colour(run, j), linestyle=":", linewidth=1.0)
            ax_lam.set_ylim(-0.05, 1.1)
            if col == 0:
                ax_lam.set_ylabel(f"{names[i]} lambda")
                ax_cap.set_ylabel(f"{names[i]} T_max (N)")
            elif onset is not None:
                ax_lam.set_xlim(onset + zoom[0], onset + zoom[1])
            for ax in (ax_lam, ax_cap):
                ax.grid(True, alpha=0.3)
            if col == 0:
                ax_lam.legend(loc="lower left", fontsize=8)
    for col, text in enumerate(("t (s, sim time)", "t (s), around the fault onset")):
        axes[-1, col].set_xlabel(text)
    axes[0, 0].set_title("Fault estimate against the truth  (dotted: detection; T_max blank: no cap)")
    fig.tight_layout()
    return _save(fig, out)


def _fault_window_figure(runs: Sequence[RunData], out: Path, corridor: float | None,
                         before: float = 30.0, after: float = 150.0) -> Path:
    """Cross-track error, yaw deviation and both thrusters from `before` s before each run's fault
    onset to `after` s after it, on a common axis of time since the onset (the runs reach the
    fault's trigger at different times)."""
    def window(run, values):
        onset = run.fault_onset
        if onset is None or len(values) == 0:
            return None
        tau = values[:, 0] - onset.time
        keep = (tau >= -before) & (tau <= after)
        return tau[keep], keep

    def from_errors(column):  # 0: cross-track, 1: yaw deviation (RunData.path_errors)
        def fn(run):
            w = window(run, run.odom)
            return None if w is None else (w[0], run.path_errors()[column][w[1]])
        return fn

    def thrust(name, col):
        def fn(run):
            arr = getattr(run, name)
            w = window(run, arr)
            return None if w is None else (w[0], arr[w[1], col])
        return fn

    panels = [("cross-track error (m)", [(from_errors(0), "-", "")]),
              ("yaw deviation from the path (rad)", [(from_errors(1), "-", "")]),
              ("left T_l (N)", [(thrust("cmd", 1), "-", ": MPC output"), (thrust("actual", 1), "--", ": real")]),
              ("right T_r (N)", [(thrust("cmd", 2), "-", ": MPC output"), (thrust("actual", 2), "--", ": real")])]
    return _time_series(runs, out, "Around the fault onset", panels, hlines={0: [-corridor, corridor]}
                        if corridor else None, xlabel="t - t_fault (s)", mark_faults=False, vline=0.0)


def _tracking_figure(runs: Sequence[RunData], out: Path, corridor: float | None) -> Path:
    def ct(run):
        return run.odom[:, 0], run.path_errors()[0]
    panels = [("cross-track error (m)", [(ct, "-", "")])]
    if any(len(r.collision) for r in runs):
        panels.append(("hull clearance (m)", [(lambda r: (r.collision[:, 0], r.collision[:, 2])
                                               if len(r.collision) else None, "-", "")]))
    return _time_series(runs, out, "Tracking error and clearance", panels,
                        hlines={0: [-corridor, corridor]} if corridor else None)
