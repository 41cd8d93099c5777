"""A recorded run as arrays: `load_run(RUN_DIR) -> RunData` (rosbags, no rclpy).

RUN_DIR is what scripts/run_scenario.sh writes: run.yaml (scenario, controller or planner),
params.yaml (the parameter file of the run), plan.yaml (the /plan_path result, S2/S5) and bag/.
Every time axis is the sim time in seconds taken from the message stamps (not the bag's log
times): the odometry stamp t_k, the command / delivered-thrust / status / collision stamp of the
period [t_k, t_k+1] it belongs to. A stamp recorded more than once (the plant republishes its
first odometry until the first command; the controller answers each copy) keeps its first message.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from usv_core.control.reference import PolylinePath, ReferenceConfig
from usv_core.dynamics import odometry_yaw
from usv_core.faults import FaultKind, FaultState, Thruster, ThrusterFault
from usv_core.maps.occupancy import OccupancyMap
from usv_core.metrics import path_errors
from usv_core.params import load_config, param_fields
from usv_core.recording.errors import RecordingError
from usv_core.recording.reader import BagReader
from usv_core.report.errors import ReportError
from usv_core.vessel import VesselConfig, vessel_with_overrides

TOPICS = ("/usv/odom", "/usv/thrust_cmd", "/usv/thrust_actual", "/usv/fault", "/usv/fault_estimate",
          "/usv/collision", "/controller/status", "/usv/reference_path", "/map")
#: Controller labels as the figures and the summary name them.
CONTROLLER_NAMES = {"traditional": "traditional MPC", "ftc": "MPC + fault-tolerant strategy",
                    "rbf": "RBF-MPC", "rbf_ftc": "RBF-MPC + fault-tolerant strategy"}


def display_name(label: str) -> str:
    """How a run label (the controller mode, usually) is shown."""
    return CONTROLLER_NAMES.get(label, label)


def stamp_s(stamp) -> float:
    """builtin_interfaces/Time -> s."""
    return _stamp_ns(stamp) / 1e9


def _stamp_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _recorded_faults(entries) -> FaultState:
    """The FaultState a recorded FaultStatus announced (as recorded: not validated again)."""
    state = FaultState()
    for f in entries:
        state = state.with_fault(ThrusterFault(Thruster(int(f.thruster)), FaultKind(int(f.kind)),
                                               float(f.effectiveness), float(f.max_thrust)))
    return state


def quaternion_yaw(q) -> float:
    """Yaw (rad) of a quaternion with fields x, y, z, w (scale-invariant: the same formula as the
    nodes' usv_common.geometry.quaternion_to_yaw, so a report sees the yaw the controller saw)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), q.w * q.w + q.x * q.x - q.y * q.y - q.z * q.z)


@dataclasses.dataclass(frozen=True)
class FaultEvent:
    """One recorded /usv/fault announcement."""

    time: float            # s, sim time of the FaultStatus stamp (when the faults take effect)
    state: FaultState      # the faults announced (no fault = healthy)

    def describe(self) -> str:
        return self.state.describe()


@dataclasses.dataclass
class RunData:
    """One run: its files and one array per recorded topic (columns documented per field)."""

    run_dir: Path
    manifest: dict[str, Any]
    params: dict[str, Any]
    plan: dict[str, Any] | None
    odom: np.ndarray         # (n, 7) t (s), x, y (m), yaw (rad), u, v (m/s), r (rad/s)
    cmd: np.ndarray          # (n, 3) t, T_l, T_r (N) commanded (the MPC output)
    actual: np.ndarray       # (n, 3) t, T_l, T_r (N) delivered (after saturation and faults)
    collision: np.ndarray    # (n, 4) t, in_collision (0/1), hull clearance (m), collision_count
    status: np.ndarray       # (n, 7) t, solve_time (s), fallback, ok (0/1), goal_reached (0/1), nn_residual,
                             # lag (m; NaN in a bag recorded before the status had it)
    faults: list[FaultEvent]
    path_xy: np.ndarray | None   # (m, 2) the last /usv/reference_path's positions
    path_t: np.ndarray | None    # (m,) its planned times (s)
    chart: OccupancyMap | None   # the first /map
    references: list = dataclasses.field(default_factory=list)  # (from s, (m, 2) xy) of every
    # /usv/reference_path: the first tracked from the start, later ones (a mission manager's
    # replans, stamped with their switch time) from their stamp
    estimates: list[FaultEvent] = dataclasses.field(default_factory=list)  # /usv/fault_estimate ([]: none)
    _errors: tuple | None = dataclasses.field(default=None, repr=False)

    # --- what the run was ------------------------------------------------------------------------
    @property
    def scenario(self) -> str:
        return str(self.manifest.get("scenario", self.run_dir.name))

    @property
    def fault_source(self) -> str:
        """announced (the controller was told /usv/fault) or estimated (/usv/fault_estimate)."""
        return str(self.manifest.get("fault_source", "announced"))

    @property
    def controller(self) -> str | None:
        c = self.manifest.get("controller")
        return str(c) if c is not None else None

    @property
    def label(self) -> str:
        return self.controller or str(self.manifest.get("planner") or self.run_dir.name)

    def section(self, name: str) -> dict[str, Any]:
        return ((self.params.get(name) or {}).get("ros__parameters")) or {}

    def vessel(self) -> VesselConfig:
        """The run's vessel: the packaged config with its scenario's `vessel` section."""
        return vessel_with_overrides(self.section("vessel"))[1]

    @property
    def fault_onset(self) -> FaultEvent | None:
        """The first FaultStatus with an active fault (None: healthy run)."""
        return next((f for f in self.faults if f.state.faults), None)

    def fixed_reference(self):
        """The controller's straight line or waypoints (its `reference` section), or None when it
        tracked /usv/reference_path."""
        ref = self.section("controller").get("reference") or {}
        known = {f.name for f in param_fields(ReferenceConfig)}
        config = load_config(ReferenceConfig, {k: v for k, v in ref.items() if k in known}, ReportError)
        return None if config.source == "path" else config.fixed_path()

    def reference_path(self):
        """The tracked reference: the controller's straight line or waypoints, else the recorded path."""
        fixed = self.fixed_reference()
        if fixed is not None:
            return fixed
        if self.path_xy is None:
            raise ReportError(f"{self.run_dir}: the controller tracks /usv/reference_path but the bag has none")
        return PolylinePath(self.path_xy)

    def odom_index(self, when):
        """Index of the first odometry sample at or after sim time `when` (s; the last one if
        none); `when` may be an array."""
        i = np.searchsorted(self.odom[:, 0], np.asarray(when) - 1e-9)
        return np.minimum(i, len(self.odom) - 1)

    def path_errors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(cross-track (m), yaw deviation (rad), progress (m)) per odometry sample, computed once,
        each against the reference tracked at its time."""
        if self._errors is None:
            if len(self.references) < 2 or self.fixed_reference() is not None:
                self._errors = path_errors(self.odom[:, 1:3], self.odom[:, 3], self.reference_path())
            else:
                t = self.odom[:, 0]
                starts = [-math.inf] + [f for f, _ in self.references[1:]]
                parts = []
                for j, (_, xy) in enumerate(self.references):
                    end = starts[j + 1] if j + 1 < len(starts) else math.inf
                    sel = (t >= starts[j] - 1e-9) & (t < end - 1e-9)
                    parts.append(path_errors(self.odom[sel, 1:3], self.odom[sel, 3], PolylinePath(xy)))
                self._errors = tuple(np.concatenate([p[k] for p in parts]) for k in range(3))
        return self._errors

    def goal(self) -> tuple[np.ndarray, float] | None:
        """(goal xy (m), goal radius (m)) of the plan, if the run planned: the recorded plan's, else
        the mission's, else the scenario's plan_request (a core-loop run keeps no plan.yaml)."""
        mission = self.section("mission_manager")
        if (not self.plan or "goal" not in self.plan) and "goal" in mission:
            return np.asarray(mission["goal"], float), float(mission.get("goal_radius", 10.0))
        request = self.plan if self.plan and "goal" in self.plan else self.section("plan_request")
        if "goal" not in request:
            return None
        radius = float(request.get("goal_radius") or 0.0) or float(
            self.section("planner").get("default_goal_radius", 10.0))
        return np.asarray(request["goal"], float)[:2], radius


def _read_yaml(path: Path, required: bool) -> dict | None:
    if not path.is_file():
        if required:
            raise ReportError(f"{path.parent}: no {path.name} (not a run directory of scripts/run_scenario.sh)")
        return None
    try:
        return yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ReportError(f"{path}: not valid YAML: {exc}") from None


def _first_per_stamp(rows: list[tuple], width: int) -> np.ndarray:
    """Rows (stamp ns, values...) -> (n, width) array sorted by stamp, first row of each stamp kept."""
    seen: dict[int, tuple] = {}
    for row in rows:
        seen.setdefault(row[0], row)
    out = np.array([(k / 1e9, *seen[k][1:]) for k in sorted(seen)], dtype=float)
    return out.reshape(-1, width)


def load_run(run_dir: str | Path) -> RunData:
    """Read a run directory; ReportError naming the file if it is not one or its bag is unreadable."""
    run_dir = Path(run_dir)
    manifest = _read_yaml(run_dir / "run.yaml", True)
    params = _read_yaml(run_dir / "params.yaml", True)
    plan = _read_yaml(run_dir / "plan.yaml", False)
    rows: dict[str, list] = {t: [] for t in TOPICS}
    faults, estimates, path_xy, path_t, chart, references = [], [], None, None, None, []
    try:
        with BagReader(run_dir / "bag") as bag:
            recorded = bag.topics()
            present = [t for t in TOPICS if t in recorded]
            for topic, _, msg in bag.decoded(present):
                if topic == "/usv/odom":
                    p, tw = msg.pose.pose.position, msg.twist.twist
                    rows[topic].append((_stamp_ns(msg.header.stamp), p.x, p.y,
                                        quaternion_yaw(msg.pose.pose.orientation),
                                        tw.linear.x, tw.linear.y, tw.angular.z))
                elif topic in ("/usv/thrust_cmd", "/usv/thrust_actual"):
                    rows[topic].append((_stamp_ns(msg.header.stamp), msg.left, msg.right))
                elif topic == "/usv/collision":
                    rows[topic].append((_stamp_ns(msg.header.stamp), float(msg.in_collision),
                                        msg.clearance, float(msg.collision_count)))
                elif topic == "/controller/status":
                    rows[topic].append((_stamp_ns(msg.header.stamp), msg.solve_time, float(msg.fallback),
                                        float(msg.ok), float(msg.goal_reached), msg.nn_residual,
                                        float(getattr(msg, "lag", math.nan))))
                elif topic in ("/usv/fault", "/usv/fault_estimate"):
                    (faults if topic == "/usv/fault" else estimates).append(
                        FaultEvent(stamp_s(msg.header.stamp), _recorded_faults(msg.faults)))
                elif topic == "/usv/reference_path" and msg.poses:
                    path_xy = np.array([(ps.pose.position.x, ps.pose.position.y) for ps in msg.poses])
                    path_t = np.array([stamp_s(ps.header.stamp) for ps in msg.poses])
                    references.append((stamp_s(msg.header.stamp), path_xy))
                elif topic == "/map" and chart is None:
                    info = msg.info
                    chart = OccupancyMap.from_grid_values(
                        np.asarray(msg.data, dtype=np.int8), info.width, info.height, info.resolution,
                        (info.origin.position.x, info.origin.position.y,
                         quaternion_yaw(info.origin.orientation)), msg.header.frame_id or "map")
    except RecordingError as exc:
        raise ReportError(f"{run_dir}: {exc}") from None
    return RunData(
        run_dir=run_dir, manifest=manifest, params=params, plan=plan,
        odom=_first_per_stamp(rows["/usv/odom"], 7), cmd=_first_per_stamp(rows["/usv/thrust_cmd"], 3),
        actual=_first_per_stamp(rows["/usv/thrust_actual"], 3),
        collision=_first_per_stamp(rows["/usv/collision"], 4),
        status=_first_per_stamp(rows["/controller/status"], 7),
        faults=faults, path_xy=path_xy, path_t=path_t, chart=chart, references=references,
        estimates=estimates)


def core_run_data(log, spec, mode: str, *, plan: dict | None = None, path_xy=None, path_t=None,
                  chart: OccupancyMap | None = None, run_dir: str | Path = "",
                  fault_source: str = "announced") -> RunData:
    """The RunData of a core-loop run (usv_core.control.closed_loop.ClosedLoopLog of the scenario
    file `spec`, a ScenarioFile) with the arrays a bag of the same run through the graph gives:
    odometry at every step and after the last, the yaw as the odometry's quaternion carries it,
    one command / delivered thrust / collision report / status per period, the /usv/fault
    announcements and the fault estimator's - so evaluate_run computes the same metrics from either."""
    # times as a bag's stamps give them (integer ns / 1e9), not the plant's ns * 1e-9
    t = np.round(np.append(log.t, log.t_end) * 1e9).astype(np.int64) / 1e9
    steps = t[:-1]
    states = np.vstack([log.state, log.final_state])
    yaw = np.array([odometry_yaw(psi) for psi in states[:, 2]])
    odom = np.column_stack([t, states[:, 0], states[:, 1], yaw, states[:, 3:6]])
    cmd = np.column_stack([steps, log.command]) if len(steps) else np.zeros((0, 3))
    actual = np.column_stack([steps, log.delivered]) if len(steps) else np.zeros((0, 3))
    collision = np.array([(tk, float(c.in_collision), c.clearance, float(c.collision_count))
                          for tk, c in zip(steps, log.collisions) if c is not None]).reshape(-1, 4)
    status = np.array([(tk, o.solve_time, float(o.fallback), float(o.ok), float(o.goal_reached),
                        o.nn_residual, o.lag) for tk, o in zip(steps, log.outputs)]).reshape(-1, 7)
    faults = [FaultEvent(ns / 1e9, state) for ns, state in log.announcements]
    references = [(r.switch_ns / 1e9, np.asarray(r.points)) for r in log.references]
    if path_xy is None and log.references:
        path_xy, path_t = np.asarray(log.references[-1].points), np.asarray(log.references[-1].times)
    estimates = [FaultEvent(ns / 1e9, state) for ns, state in log.estimates]
    return RunData(run_dir=Path(run_dir), manifest={"scenario": spec.name, "controller": mode,
                                                    "fault_source": fault_source},
                   params=spec.raw, plan=plan, odom=odom, cmd=cmd, actual=actual, collision=collision,
                   status=status, faults=faults, path_xy=path_xy, path_t=path_t, chart=chart,
                   references=references, estimates=estimates)
