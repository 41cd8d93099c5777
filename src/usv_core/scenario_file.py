"""A scenario file (config/<name>.yaml: one ROS 2 parameter-file section per node, plus a
`scenario` section) read by the core, so the core loop runs the spec the graph runs.

    spec = ScenarioFile.load("config/s3.yaml")
    log = run_core(spec, "rbf_ftc")                    # TrackingController + PlantSimulator + FaultInjector
    log = run_core(spec, "rbf_ftc", fault_source="estimated")   # + FaultEstimator feeding the controller

Each node section is flattened to dotted names (`reference: {cruise_speed: 0.8}` ->
`reference.cruise_speed`) and the names the core's config classes declare are taken from it; the
rest are the node's own settings (timing, wait_for_subscriber, use_sim_time...), which the core loop
has no use for. The controller's mode is the caller's (as `scripts/run_scenario.sh` passes it).
"""
from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any

import yaml

from usv_core.control.closed_loop import ClosedLoopLog, run_closed_loop
from usv_core.control.controller import ControllerConfig, TrackingController
from usv_core.control.reference import PolylinePath
from usv_core.errors import ConfigError
from usv_core.fault_estimation import FaultEstimator, FaultEstimatorConfig
from usv_core.fault_schedule import FaultInjectorConfig
from usv_core.mission_manager import LoopMission, MissionConfig, MissionManager, MissionReference
from usv_core.params import load_config, param_fields
from usv_core.plant import PlantConfig
from usv_core.scenario_plan import ScenarioPlanner, plan_request_of
from usv_core.vessel import VesselConfig, vessel_with_overrides


def flatten(values: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """{'a': {'b': 1}} -> {'a.b': 1}."""
    out = {}
    for key, value in values.items():
        if isinstance(value, dict):
            out.update(flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


@dataclasses.dataclass(frozen=True)
class ScenarioFile:
    name: str
    path: Path
    raw: dict[str, Any]                   # the file as parsed (node -> {ros__parameters: {...}})

    @classmethod
    def load(cls, path: str | Path) -> "ScenarioFile":
        path = Path(path)
        try:
            raw = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise ConfigError(f"scenario file {path}: cannot read it: {exc}") from None
        if not isinstance(raw, dict):
            raise ConfigError(f"scenario file {path}: the top level must be a mapping of node sections")
        for node, body in raw.items():
            params = (body or {}).get("ros__parameters") if isinstance(body, dict) else None
            if not isinstance(params, dict):
                raise ConfigError(f"scenario file {path}: section '{node}' has no ros__parameters mapping")
        return cls(path.stem, path, raw)

    def section(self, node: str) -> dict[str, Any]:
        """The flattened parameters of `node` ({} when the file has no such section)."""
        return flatten(((self.raw.get(node) or {}).get("ros__parameters")) or {})

    def with_values(self, values: dict[str, Any]) -> "ScenarioFile":
        """A copy with `values` {'<section>.<dotted parameter>': value} set (sections made as needed)."""
        raw = copy.deepcopy(self.raw)
        for name, value in values.items():
            node, _, param_name = name.partition(".")
            if not param_name:
                raise ConfigError(f"'{name}' is not <section>.<parameter>")
            target = raw.setdefault(node, {}).setdefault("ros__parameters", {})
            *parents, leaf = param_name.split(".")
            for key in parents:
                target = target.setdefault(key, {})
            target[leaf] = list(value) if isinstance(value, tuple) else value
        return dataclasses.replace(self, raw=raw)

    def write(self, path: Path) -> Path:
        """Write as a ROS 2 parameter file (what `--params-file` and run_scenario.sh take)."""
        path.write_text(yaml.safe_dump(self.raw, sort_keys=False))
        return path

    def config(self, cls, node: str, **overrides):
        """The config `cls` from the names of `node`'s section it declares, plus `overrides`
        (dotted names); ConfigError naming a bad value."""
        known = {p.name for p in param_fields(cls)}
        values = {k: v for k, v in self.section(node).items() if k in known}
        values.update(overrides)
        try:
            return load_config(cls, values, ConfigError)
        except ConfigError as exc:
            raise ConfigError(f"scenario {self.name}, section {node}: {exc}") from None
        except ValueError as exc:  # a config's own error class (MPCError, RBFError...)
            raise ConfigError(f"scenario {self.name}, section {node}: {exc}") from None

    def vessel(self) -> VesselConfig:
        """The vessel of the scenario: the packaged config with the file's `vessel` section
        (overrides such as `hull.safety_margin`; run_scenario.sh gives the nodes the same file)."""
        return vessel_with_overrides(self.section("vessel"))[1]

    @property
    def duration(self) -> float:
        """The scenario's duration (s of sim time; 0 = from the plan)."""
        return float(self.section("scenario").get("duration", 0.0))


#: Where the controller's faults come from: the injector's /usv/fault, or the fault estimator.
FAULT_SOURCES = ("announced", "estimated")


def run_core(spec: ScenarioFile, mode: str | None = None, duration: float | None = None, *,
             vessel: VesselConfig | None = None, path=None, occupancy=None,
             fault_source: str = "announced") -> ClosedLoopLog:
    """Run `spec` in the core loop with the controller `mode` (default: the file's) for `duration`
    s (default: the scenario's; 0 there = from the plan, as scripts/run_scenario.sh computes it).

    A path-following scenario plans in the process (usv_core.scenario_plan, the `planner` and
    `map_loader` sections): with a `mission_manager` section the mission manager runs in the
    loop (the first plan, replanning), else its `plan_request` is planned once and tracked; the
    plant checks the hull against that chart. `path` (a PolylinePath) and `occupancy` replace
    them. The log's `references` are the tracked paths with their switch times. `fault_source`:
    announced (the controller is told the injector's faults) or estimated (by a FaultEstimator
    with the file's `fault_estimator` section)."""
    if fault_source not in FAULT_SOURCES:
        raise ConfigError(f"fault_source must be one of {list(FAULT_SOURCES)}, got {fault_source!r}")
    vessel = vessel or spec.vessel()
    config = spec.config(ControllerConfig, "controller", **({"mode": mode} if mode else {}))
    plant_config = spec.config(PlantConfig, "plant_simulator")
    faults = spec.config(FaultInjectorConfig, "fault_injector")
    duration = spec.duration if duration is None else float(duration)
    controller = TrackingController(vessel, config)
    mission, references = None, []
    planner = ScenarioPlanner(spec, vessel) if "map_loader" in spec.raw or "planner" in spec.raw else None
    if config.reference.source != "path":
        controller.set_path(config.reference.fixed_path())
    elif path is not None:
        controller.set_path(path)
    elif "mission_manager" in spec.raw and planner is not None:
        mission = LoopMission(MissionManager(spec.config(MissionConfig, "mission_manager"), vessel), planner)
    elif "plan_request" in spec.raw and planner is not None:
        plan = planner(plan_request_of(spec))
        if not plan.ok:
            raise ConfigError(f"scenario {spec.name}: its plan_request failed: {plan.status}: {plan.message}")
        references = [MissionReference(0, plan.points, plan.times, "plan_request")]
        controller.set_path(PolylinePath.timed(plan.points, references[0].times))
        if duration == 0.0:
            margin = float(spec.section("scenario").get("duration_margin", 60.0))
            duration = round(plan.path_length / config.reference.cruise_speed + margin, 1)
    else:
        raise ConfigError(f"scenario {spec.name}: the controller follows a path; the file needs a "
                          "mission_manager or plan_request section (and map_loader / planner), or give one")
    if not duration > 0:
        raise ConfigError(f"scenario {spec.name}: the core loop needs a duration > 0 s, got {duration}")
    if occupancy is None and planner is not None and "map_loader" in spec.raw:
        occupancy = planner.chart
    plant = plant_config.simulator(vessel, occupancy=occupancy)
    estimator = None
    if fault_source == "estimated":
        estimator = FaultEstimator(vessel, spec.config(FaultEstimatorConfig, "fault_estimator"))
    log = run_closed_loop(controller, plant, duration, plant_config.control_period,
                          faults.injector(vessel.thrusters), mission=mission, estimator=estimator)
    log.references = log.references or references
    return log
