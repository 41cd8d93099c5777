"""A scenario file (config/<name>.yaml: one ROS 2 parameter-file section per node, plus a
`scenario` section) read by the core, so the core loop runs the spec the graph runs.

    spec = ScenarioFile.load("config/s3.yaml")
    log = run_core(spec, "rbf_ftc")                    # TrackingController + PlantSimulator + FaultInjector

Each node section is flattened to dotted names (`reference: {cruise_speed: 0.8}` ->
`reference.cruise_speed`) and the names the core's config classes declare are taken from it; the
rest are the node's own settings (timing, min_subscribers, use_sim_time...), which the core loop
has no use for. The controller's mode is the caller's (as `scripts/run_scenario.sh` passes it).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import yaml

from usv_core.control.closed_loop import ClosedLoopLog, run_closed_loop
from usv_core.control.controller import ControllerConfig, TrackingController
from usv_core.errors import ConfigError
from usv_core.fault_schedule import FaultInjectorConfig
from usv_core.params import load_config, param_fields
from usv_core.plant import PlantConfig
from usv_core.vessel import VesselConfig, load_vessel_config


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
    sections: dict[str, dict[str, Any]]   # node -> flattened parameters

    @classmethod
    def load(cls, path: str | Path) -> "ScenarioFile":
        path = Path(path)
        try:
            raw = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise ConfigError(f"scenario file {path}: cannot read it: {exc}") from None
        if not isinstance(raw, dict):
            raise ConfigError(f"scenario file {path}: the top level must be a mapping of node sections")
        sections = {}
        for node, body in raw.items():
            params = (body or {}).get("ros__parameters") if isinstance(body, dict) else None
            if not isinstance(params, dict):
                raise ConfigError(f"scenario file {path}: section '{node}' has no ros__parameters mapping")
            sections[node] = flatten(params)
        return cls(path.stem, path, sections)

    def section(self, node: str) -> dict[str, Any]:
        return dict(self.sections.get(node, {}))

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

    @property
    def duration(self) -> float:
        """The scenario's duration (s of sim time; 0 = from the plan)."""
        return float(self.section("scenario").get("duration", 0.0))


def run_core(spec: ScenarioFile, mode: str, duration: float | None = None, *,
             vessel: VesselConfig | None = None, path=None, controller_overrides: dict | None = None,
             plant_overrides: dict | None = None, fault_overrides: dict | None = None) -> ClosedLoopLog:
    """Run `spec` with the controller `mode` in the core loop for `duration` s (default: the
    scenario's). `path`: the reference of a path-following scenario (a PolylinePath)."""
    vessel = vessel or load_vessel_config()
    config = spec.config(ControllerConfig, "controller", mode=mode, **(controller_overrides or {}))
    plant_config = spec.config(PlantConfig, "plant_simulator", **(plant_overrides or {}))
    faults = spec.config(FaultInjectorConfig, "fault_injector", **(fault_overrides or {}))
    duration = spec.duration if duration is None else float(duration)
    if not duration > 0:
        raise ConfigError(f"scenario {spec.name}: the core loop needs a duration > 0 s, got {duration}")
    controller = TrackingController(vessel, config)
    if config.reference.source == "line":
        controller.set_path(config.reference.line())
    elif path is None:
        raise ConfigError(f"scenario {spec.name}: the controller follows a path; give the core loop one")
    else:
        controller.set_path(path)
    plant = plant_config.simulator(vessel)
    return run_closed_loop(controller, plant, duration, plant_config.control_period,
                           faults.injector(vessel.thrusters))
