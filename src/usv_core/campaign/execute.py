"""One campaign run, executed either way, measured the same way:

* `core`: the base scenario with the run's factor values, in the core loop (usv_core.scenario_file:
  TrackingController + PlantSimulator + FaultInjector, and the FaultEstimator for the factor
  fault_source = estimated; one process, no DDS);
* `graph`: the same scenario file written into the run's directory and run by
  scripts/run_scenario.sh (the nodes as `ros2 run` processes, the lock-step loop's three in one, on a
  ROS_DOMAIN_ID of the run's own, recorded to MCAP); the bag is read by the report code.

Either way the metrics are usv_core.report.evaluation.evaluate_run's, of a RunData built from the
core loop's log or read from the bag - the same function on the same arrays.
"""
from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any

from usv_core.campaign.onset import base_plan, obstacle_side, onset_distance
from usv_core.campaign.spec import SIDE_RULES, CampaignError, CampaignSpec, RunSpec
from usv_core.report.evaluation import evaluate_run
from usv_core.report.rundata import core_run_data, load_run
from usv_core.scenario_file import ScenarioFile, run_core

#: Metrics that measure the computer rather than the vessel (they differ between two runs of one spec).
WALL_CLOCK_METRICS = ("run", "solve_time_mean_ms", "solve_time_p50_ms", "solve_time_p95_ms",
                      "solve_time_p99_ms", "solve_time_max_ms")


def run_values(run: RunSpec, placed: tuple[float, str] | None = None) -> dict[str, Any]:
    """The scenario parameters ('<section>.<parameter>': value) the run's factors set. `placed`:
    (trigger distance m, side) of an onset placed on the plan by a rule (usv_core.campaign.onset)."""
    v = run.values
    out: dict[str, Any] = {}
    if "controller" in v:
        out["controller.mode"] = v["controller"]
    if "fault" in v:
        fault = str(v["fault"]).strip()
        if fault == "none":
            out["fault_injector.schedule"] = []
        elif isinstance(v["onset"], str) or v.get("side") in SIDE_RULES:
            if placed is None:
                raise CampaignError(f"run {run.run_id}: onset rule '{v['onset']}' needs the plan of a "
                                    "path scenario")
            distance, side = placed
            out["fault_injector.schedule"] = [f"{side} {fault} distance>={distance!r}"]
        else:
            out["fault_injector.schedule"] = [f"{v['side']} {fault} {run.values['onset_variable']}>="
                                              f"{float(v['onset'])!r}"]
    for name in ("disturbance_phase", "disturbance_scale"):
        if name in v:
            out[f"plant_simulator.{name}"] = float(v[name])
    if "planner_seed" in v:
        out["plan_request.seed"] = int(v["planner_seed"])
    if "map_seed" in v:
        out["map_loader.map_url"] = f"benchmark:{int(v['map_seed'])}"
    for name, value in v.items():
        if "." in name:
            out[name] = value
    return out


def fault_source_of(run: RunSpec) -> str:
    """announced (the controller is told /usv/fault) unless the run's fault_source says estimated."""
    return str(run.values.get("fault_source", "announced"))


def scenario_of(spec: CampaignSpec, run: RunSpec) -> ScenarioFile:
    """The base scenario with the run's factor values; an onset rule placed on the plan of the
    scenario with the other values (usv_core.campaign.onset)."""
    base = ScenarioFile.load(spec.base)
    v = run.values
    if "fault" in v and str(v["fault"]).strip() != "none" and isinstance(v.get("onset"), str):
        unplaced = base.with_values({k: val for k, val in run_values(run, (0.0, "left")).items()
                                     if k != "fault_injector.schedule"})
        plan, chart = base_plan(unplaced, unplaced.vessel())
        distance, pose = onset_distance(v["onset"], float(v["onset_lead"]), plan, chart)
        side = obstacle_side(plan, chart, pose) if v["side"] in SIDE_RULES else v["side"]
        return base.with_values(run_values(run, (distance, side)))
    return base.with_values(run_values(run))


def execute_core(spec: CampaignSpec, run: RunSpec) -> dict[str, Any]:
    """Run in the core loop; the metrics of evaluate_run."""
    scenario = scenario_of(spec, run)
    vessel = scenario.vessel()
    source = fault_source_of(run)
    log = run_core(scenario, duration=spec.duration, vessel=vessel, fault_source=source)
    mode = scenario.section("controller").get("mode", "")
    return evaluate_run(core_run_data(log, scenario, mode, fault_source=source), vessel)


def execute_graph(spec: CampaignSpec, run: RunSpec, run_dir: Path, root: Path,
                  timeout: float = 7200.0) -> dict[str, Any]:
    """Run through scripts/run_scenario.sh into `run_dir` (must not exist); the bag's metrics.
    `root`: the repository whose scripts run it."""
    scenario = scenario_of(spec, run)
    spec_dir = run_dir.parent / f"{run_dir.name}.scenario"   # <name>.yaml: the run keeps the base's name
    spec_dir.mkdir(parents=True, exist_ok=True)
    params = scenario.write(spec_dir / f"{scenario.name}.yaml")
    mode = scenario.section("controller").get("mode", "rbf_ftc")
    cmd = [str(root / "scripts" / "run_scenario.sh"), str(params), mode, "--out", str(run_dir), "--no-metrics",
           "--fault-source", fault_source_of(run)]
    if spec.duration is not None:
        cmd += ["--duration", repr(float(spec.duration))]
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("ROS_DOMAIN_ID", None)   # a domain of its own (domain_coordinator), never the caller's
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise CampaignError(f"run {run.run_id}: run_scenario.sh exited {proc.returncode}: "
                            f"{(proc.stderr or proc.stdout)[-1500:]}")
    return evaluate_run(load_run(run_dir))
