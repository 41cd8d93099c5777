"""Vessel configuration: hydrodynamics (paper Table 2), thrusters, hull, planning bounds.

`load_vessel_config()` reads the packaged `config/vessel.yaml` (or a user file) into frozen
dataclasses and validates every number, raising ConfigError naming the offending key.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Mapping

import yaml

from usv_core.errors import ConfigError

DEFAULT_VESSEL_CONFIG = Path(__file__).with_name("config") / "vessel.yaml"


@dataclasses.dataclass(frozen=True)
class HydroParams:
    """3-DOF surge/sway/yaw model coefficients (SPEC §4, eq. 13-17)."""

    m11: float  # kg
    m22: float  # kg
    m33: float  # kg m^2
    Xu: float   # kg/s (negative)
    Xuu: float  # kg/m (negative)
    Yv: float
    Yvv: float
    Nr: float
    Nrr: float

    def validate(self, where: str) -> None:
        for name in ("m11", "m22", "m33"):
            _require(getattr(self, name) > 0, f"{where}.{name} must be > 0, got {getattr(self, name)}")
        for name in ("Xu", "Xuu", "Yv", "Yvv", "Nr", "Nrr"):
            _require(getattr(self, name) <= 0,
                     f"{where}.{name} must be <= 0 (damping), got {getattr(self, name)}")


@dataclasses.dataclass(frozen=True)
class ThrusterParams:
    """Two fixed thrusters; tau_u = T_l + T_r, tau_r = arm (T_r - T_l)."""

    arm: float         # m
    min_thrust: float  # N
    max_thrust: float  # N

    def validate(self) -> None:
        _require(self.arm > 0, f"thrusters.arm must be > 0, got {self.arm}")
        _require(self.min_thrust < self.max_thrust,
                 f"thrusters.min_thrust ({self.min_thrust}) must be < max_thrust ({self.max_thrust})")
        _require(self.max_thrust > 0, f"thrusters.max_thrust must be > 0, got {self.max_thrust}")


@dataclasses.dataclass(frozen=True)
class HullParams:
    radius: float         # m
    safety_margin: float  # m

    def validate(self) -> None:
        _require(self.radius > 0, f"hull.radius must be > 0, got {self.radius}")
        _require(self.safety_margin >= 0, f"hull.safety_margin must be >= 0, got {self.safety_margin}")


@dataclasses.dataclass(frozen=True)
class PlanningLimits:
    """Bounds of the planning model (SPEC §2)."""

    v_max: float      # m/s
    w_max: float      # rad/s
    a_min: float      # m/s^2
    a_max: float      # m/s^2
    alpha_min: float  # rad/s^2
    alpha_max: float  # rad/s^2

    def validate(self) -> None:
        _require(self.v_max > 0, f"planning.v_max must be > 0, got {self.v_max}")
        _require(self.w_max > 0, f"planning.w_max must be > 0, got {self.w_max}")
        _require(self.a_min < 0 < self.a_max,
                 f"planning.a_min < 0 < planning.a_max required, got [{self.a_min}, {self.a_max}]")
        _require(self.alpha_min < 0 < self.alpha_max,
                 f"planning.alpha_min < 0 < planning.alpha_max required, "
                 f"got [{self.alpha_min}, {self.alpha_max}]")


@dataclasses.dataclass(frozen=True)
class VesselConfig:
    real_plant: HydroParams
    nominal_model: HydroParams
    thrusters: ThrusterParams
    hull: HullParams
    planning: PlanningLimits

    def validate(self) -> "VesselConfig":
        self.real_plant.validate("real_plant")
        self.nominal_model.validate("nominal_model")
        self.thrusters.validate()
        self.hull.validate()
        self.planning.validate()
        return self


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise ConfigError(message)


def _section(cls, raw: Mapping[str, Any], name: str):
    block = raw.get(name)
    if not isinstance(block, Mapping):
        raise ConfigError(f"vessel config: section '{name}' is missing or not a mapping")
    values = {}
    for field in dataclasses.fields(cls):
        if field.name not in block:
            raise ConfigError(f"vessel config: key '{name}.{field.name}' is missing")
        value = block[field.name]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"vessel config: '{name}.{field.name}' must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"vessel config: '{name}.{field.name}' must be finite, got {value!r}")
        values[field.name] = float(value)
    return cls(**values)


def vessel_config_from_dict(raw: Mapping[str, Any]) -> VesselConfig:
    """Build and validate a VesselConfig from a parsed YAML mapping."""
    if not isinstance(raw, Mapping):
        raise ConfigError("vessel config: top level must be a mapping")
    return VesselConfig(
        real_plant=_section(HydroParams, raw, "real_plant"),
        nominal_model=_section(HydroParams, raw, "nominal_model"),
        thrusters=_section(ThrusterParams, raw, "thrusters"),
        hull=_section(HullParams, raw, "hull"),
        planning=_section(PlanningLimits, raw, "planning"),
    ).validate()


def _read(path: str | Path | None) -> dict:
    path = Path(path) if path else DEFAULT_VESSEL_CONFIG
    try:
        return yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"vessel config: file not found: {path}") from None
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"vessel config: cannot read {path}: {exc}") from None


def load_vessel_config(path: str | Path | None = None) -> VesselConfig:
    """Load the vessel YAML (the packaged default when `path` is None or empty)."""
    return vessel_config_from_dict(_read(path))


def vessel_with_overrides(overrides: Mapping[str, Any]) -> tuple[dict, VesselConfig]:
    """The packaged vessel YAML with `overrides` ({'hull.safety_margin': 1.0, ...} or
    {'hull': {'safety_margin': 1.0}}: a scenario's `vessel` section) set: (the mapping, to write
    as a file for the nodes, and its validated config). A key the vessel file does not have is a
    ConfigError naming it."""
    raw = _read(None)
    flat = {}
    for name, value in overrides.items():
        if isinstance(value, Mapping):
            flat.update({f"{name}.{k}": v for k, v in value.items()})
        else:
            flat[name] = value
    for name, value in flat.items():
        section, _, key = str(name).partition(".")
        if not isinstance(raw.get(section), Mapping) or key not in raw[section]:
            raise ConfigError(f"vessel.{name}: the vessel config has no such key (sections: "
                              f"{', '.join(k for k, v in raw.items() if isinstance(v, Mapping))})")
        raw[section][key] = value
    return raw, vessel_config_from_dict(raw)
