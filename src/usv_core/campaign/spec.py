"""Campaign specs (config/campaigns/<name>.yaml): a base scenario, the factors and their levels or
distributions, the replicates, the master seed and the metrics; expanded deterministically into
runs of a paired design.

    campaign:
      description: "..."
      base: s3                     # config/<base>.yaml or a path to a scenario file
      execution: core              # core (one process, no DDS) | graph (the scenario script)
      duration: 200.0              # s of sim time per run (default: the scenario's)
      replicates: 100              # per cell
      master_seed: 20261216
      paired: controller           # the factor whose levels share every other factor of a replicate
      metrics: [rms_ct_after_m, max_ct_after_m, collisions, min_clearance_m]
      factors:
        controller: [traditional, ftc, rbf, rbf_ftc]
        fault_source: [announced, estimated]            # the controller's faults: told, or estimated
        fault: ["proportional 0.5", "limiting 30"]      # '<kind> <value>' | none
        side: [left, right]
        onset: {variable: x, uniform: [50.0, 120.0]}    # the fault's trigger: '<variable> >= U'
        disturbance_phase: {uniform: [0.0, 125.66]}      # s (plant_simulator.disturbance_phase)
        controller.reference.cruise_speed: [0.6, 0.8]   # any <section>.<parameter> of the base
        vessel.hull.safety_margin: [0.5, 1.0, 2.0]      # the base's vessel section (vessel config keys)
        variant:                                        # named sets of <section>.<parameter> values
          plain: {}
          dithered: {controller.rbf.dither: 2.0, controller.rbf.dither_common: 2.0}   # N

A factor is a list of levels (crossed into cells: every combination is a cell; `variant`'s levels
are its set names, each run getting its set's parameters, so several parameters can vary together
as one paired factor), or a
distribution drawn once per replicate: {uniform: [lo, hi]} or {choice: [...]}; `onset` also takes
{variable: t|x|y|distance, levels: [...]} and the plan rules {rule: min_clearance|tightest_turn,
lead: D} (path scenarios; the trigger is the travelled distance of the plan's point minus D m; D a
number or {uniform: [lo, hi]} drawn per replicate), and `side` the rule {rule: toward_obstacle}
(the side of the nearest obstacle at that point): usv_core.campaign.onset.

Expansion: cell c (the level factors other than `paired`, in the order written) and replicate r
get the seed SeedSequence([master_seed, c, r]); the replicate's random factors are drawn from it
in the order written, and every level of the paired factor runs with them - so the controllers of
one replicate see the same fault, onset and disturbance. Every run records its seed.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from usv_core.control.controller import MODES
from usv_core.errors import ConfigError, UsvError
from usv_core.fault_schedule import TRIGGER_VARIABLES, parse_entry
from usv_core.scenario_file import FAULT_SOURCES
from usv_core.vessel import ThrusterParams, load_vessel_config, vessel_with_overrides

EXECUTIONS = ("core", "graph")
ONSET_RULES = ("min_clearance", "tightest_turn")
SIDE_RULES = ("toward_obstacle",)
SIDES = ("left", "right")
#: Factors with a meaning of their own, and the scenario parameter each one sets.
NAMED_FACTORS = {
    "controller": "controller.mode",
    "fault_source": "the controller's fault input (/usv/fault or /usv/fault_estimate)",
    "fault": "fault_injector.schedule",
    "side": "fault_injector.schedule",
    "onset": "fault_injector.schedule",
    "disturbance_phase": "plant_simulator.disturbance_phase",
    "disturbance_scale": "plant_simulator.disturbance_scale",
    "planner_seed": "plan_request.seed",
    "map_seed": "map_loader.map_url",
    "variant": "the <section>.<parameter> values of the named set",
}
_SPEC_KEYS = {"description", "base", "execution", "duration", "replicates", "master_seed", "paired",
              "metrics", "factors", "check_runs"}


class CampaignError(UsvError, ValueError):
    """A malformed campaign spec; the message names the field."""


@dataclasses.dataclass(frozen=True)
class Factor:
    """One factor: `levels` (crossed into cells) or a per-replicate draw (`uniform`, `choice`),
    or for `onset` a trigger `variable` / a plan `rule`."""

    name: str
    levels: tuple = ()
    uniform: tuple[float, float] | None = None
    choice: tuple = ()
    variable: str = ""          # onset: t | x | y | distance
    rule: str = ""              # onset: min_clearance | tightest_turn; side: toward_obstacle
    lead: float = 0.0           # onset rule: m before the plan's point
    lead_uniform: tuple[float, float] | None = None   # onset rule: the lead drawn per replicate
    sets: dict | None = None    # variant: set name -> {<section>.<parameter>: value}

    @property
    def crossed(self) -> bool:
        return bool(self.levels)

    def draw(self, rng: np.random.Generator):
        """This replicate's value of a random factor."""
        if self.uniform is not None:
            return float(rng.uniform(*self.uniform))
        return self.choice[int(rng.integers(len(self.choice)))]


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One run of a campaign: its identity, seed and factor values."""

    run_id: str
    cell: int
    replicate: int
    seed: int
    values: dict[str, Any]      # factor name -> value (onset: the trigger threshold, or the rule)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class CampaignSpec:
    name: str
    description: str
    base: Path
    execution: str
    duration: float | None
    replicates: int
    master_seed: int
    paired: str
    metrics: tuple[str, ...]
    factors: tuple[Factor, ...]
    check_runs: int             # runs of the built-in core-versus-graph check

    def factor(self, name: str) -> Factor | None:
        return next((f for f in self.factors if f.name == name), None)

    def cells(self) -> list[dict[str, Any]]:
        """Every combination of the crossed factors other than the paired one, in spec order."""
        cells: list[dict[str, Any]] = [{}]
        for f in self.factors:
            if f.crossed and f.name != self.paired:
                cells = [{**c, f.name: level} for c in cells for level in f.levels]
        return cells

    def expand(self) -> list[RunSpec]:
        """Every run, deterministically (see the module docstring)."""
        paired = self.factor(self.paired)
        runs = []
        for c, cell in enumerate(self.cells()):
            for r in range(self.replicates):
                seed = int(np.random.SeedSequence([self.master_seed, c, r]).generate_state(1)[0])
                rng = np.random.default_rng(seed)
                drawn = {}
                for f in self.factors:
                    if not f.crossed and (f.uniform is not None or f.choice):
                        drawn[f.name] = f.draw(rng)
                    elif f.rule and f.lead_uniform is not None:
                        drawn[f"{f.name}_lead"] = float(rng.uniform(*f.lead_uniform))
                fixed = {f.name: f.rule for f in self.factors if f.rule}
                fixed.update({"onset_variable": f.variable for f in self.factors
                              if f.name == "onset" and f.variable})
                fixed.update({f"{f.name}_lead": f.lead for f in self.factors
                              if f.name == "onset" and f.rule and f.lead_uniform is None})
                for level in (paired.levels if paired is not None else (None,)):
                    values = {**cell, **drawn, **fixed}
                    if level is not None:
                        values[self.paired] = level
                    for f in self.factors:
                        if f.sets is not None:
                            values.update(f.sets[values[f.name]])
                    run_id = f"c{c:03d}-r{r:04d}" + (f"-{level}" if level is not None else "")
                    runs.append(RunSpec(run_id, c, r, seed, values))
        return runs


def _require(ok: bool, field: str, message: str) -> None:
    if not ok:
        raise CampaignError(f"{field}: {message}")


def _number(value, field: str) -> float:
    _require(isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value),
             field, f"must be a finite number, got {value!r}")
    return float(value)


def _factor(name: str, raw, thrusters: ThrusterParams) -> Factor:
    field = f"factors.{name}"
    if name == "variant":
        return _variant(raw, field, thrusters)
    if isinstance(raw, list):
        _require(len(raw) > 0, field, "the level list is empty")
        levels = tuple(raw)
        _check_levels(name, levels, field, thrusters)
        return Factor(name, levels=levels)
    _require(isinstance(raw, dict), field, f"must be a list of levels or a mapping, got {raw!r}")
    allowed = {"uniform", "choice"} | ({"variable", "levels", "rule", "lead"} if name == "onset" else set()) \
        | ({"rule"} if name == "side" else set())
    unknown = sorted(set(raw) - allowed)
    _require(not unknown, field, f"unknown key(s) {unknown} (known: {sorted(allowed)})")
    if name == "side" and "rule" in raw:
        _require(raw["rule"] in SIDE_RULES, f"{field}.rule", f"must be one of {list(SIDE_RULES)}, got {raw['rule']!r}")
        return Factor(name, rule=raw["rule"])
    if name == "onset":
        if "rule" in raw:
            _require(raw["rule"] in ONSET_RULES, f"{field}.rule", f"must be one of {list(ONSET_RULES)}, "
                     f"got {raw['rule']!r}")
            lead = raw.get("lead", 0.0)
            if isinstance(lead, dict):
                _require(set(lead) == {"uniform"} and isinstance(lead["uniform"], list) and len(lead["uniform"]) == 2,
                         f"{field}.lead", f"must be a number or {{uniform: [lo, hi]}}, got {lead!r}")
                lo, hi = (_number(v, f"{field}.lead.uniform") for v in lead["uniform"])
                _require(0 <= lo <= hi, f"{field}.lead.uniform", f"must be 0 <= lo <= hi m, got [{lo}, {hi}]")
                return Factor(name, rule=raw["rule"], lead_uniform=(lo, hi))
            lead = _number(lead, f"{field}.lead")
            _require(lead >= 0, f"{field}.lead", f"must be >= 0 m, got {lead}")
            return Factor(name, rule=raw["rule"], lead=lead)
        variable = raw.get("variable")
        _require(variable in TRIGGER_VARIABLES, f"{field}.variable",
                 f"must be one of {list(TRIGGER_VARIABLES)}, got {variable!r}")
        if "levels" in raw:
            _require(isinstance(raw["levels"], list) and raw["levels"], f"{field}.levels",
                     "must be a non-empty list")
            levels = tuple(_number(v, f"{field}.levels") for v in raw["levels"])
            return Factor(name, levels=levels, variable=variable)
    if "uniform" in raw:
        bounds = raw["uniform"]
        _require(isinstance(bounds, list) and len(bounds) == 2, f"{field}.uniform",
                 f"must be [lo, hi], got {bounds!r}")
        lo, hi = (_number(v, f"{field}.uniform") for v in bounds)
        _require(lo <= hi, f"{field}.uniform", f"lo must be <= hi, got [{lo}, {hi}]")
        return Factor(name, uniform=(lo, hi), variable=raw.get("variable", ""))
    if "choice" in raw:
        _require(isinstance(raw["choice"], list) and raw["choice"], f"{field}.choice",
                 "must be a non-empty list")
        _check_levels(name, tuple(raw["choice"]), f"{field}.choice", thrusters)
        return Factor(name, choice=tuple(raw["choice"]), variable=raw.get("variable", ""))
    raise CampaignError(f"{field}: needs levels (a list), uniform: [lo, hi] or choice: [...]")


def _variant(raw, field: str, thrusters: ThrusterParams) -> Factor:
    _require(isinstance(raw, dict) and raw, field, f"must map set names to parameter values, got {raw!r}")
    sets = {}
    for set_name, values in raw.items():
        where = f"{field}.{set_name}"
        _require(isinstance(set_name, str) and set_name.replace("_", "").isalnum(), where,
                 "a set name is letters, digits and _ (it goes into the run ids)")
        values = {} if values is None else values
        _require(isinstance(values, dict), where, f"must map <section>.<parameter> to a value, got {values!r}")
        for pname, value in values.items():
            _require(isinstance(pname, str) and _is_parameter_name(pname), f"{where}.{pname}",
                     "not a <section>.<parameter> of the base scenario")
            _check_levels(pname, (value,), f"{where}.{pname}", thrusters)
        sets[set_name] = dict(values)
    return Factor("variant", levels=tuple(sets), sets=sets)


def _check_levels(name: str, levels: tuple, field: str, thrusters: ThrusterParams) -> None:
    for i, level in enumerate(levels):
        where = f"{field}[{i}]"
        if name == "controller":
            _require(level in MODES, where, f"must be one of {list(MODES)}, got {level!r}")
        elif name == "fault_source":
            _require(level in FAULT_SOURCES, where, f"must be one of {list(FAULT_SOURCES)}, got {level!r}")
        elif name == "side":
            _require(level in SIDES, where, f"must be one of {list(SIDES)}, got {level!r}")
        elif name == "fault":
            _require(isinstance(level, str), where, f"must be '<kind> <value>' or 'none', got {level!r}")
            if level.strip() != "none":
                try:
                    parse_entry(f"left {level} t>=0", thrusters)
                except ConfigError as exc:
                    raise CampaignError(f"{where}: {str(exc).split(': ', 1)[-1]}") from None
        elif name in ("disturbance_phase", "disturbance_scale"):
            value = _number(level, where)
            _require(name == "disturbance_phase" or value >= 0, where, f"must be >= 0, got {value}")
        elif name in ("planner_seed", "map_seed"):
            _require(isinstance(level, int) and not isinstance(level, bool) and level >= 0, where,
                     f"must be an integer >= 0, got {level!r}")
        elif name.startswith("vessel."):           # the scenario's vessel section: a vessel key
            try:
                vessel_with_overrides({name.partition(".")[2]: level})
            except ConfigError as exc:
                raise CampaignError(f"{where}: {exc}") from None


def load_spec(path: str | Path, root: Path | None = None) -> CampaignSpec:
    """Read and validate a campaign spec; CampaignError naming the field of the first problem."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise CampaignError(f"{path}: cannot read the campaign spec: {exc}") from None
    _require(isinstance(raw, dict) and isinstance(raw.get("campaign"), dict), "campaign",
             f"{path} must have a top-level 'campaign' mapping")
    return spec_from_dict(raw["campaign"], path.stem, root or path.resolve().parents[2])


def spec_from_dict(c: dict, name: str, root: Path) -> CampaignSpec:
    """The validated spec of a parsed `campaign` mapping; `root` is the repository (config/ in it)."""
    unknown = sorted(set(c) - _SPEC_KEYS)
    _require(not unknown, "campaign", f"unknown field(s) {unknown} (known: {sorted(_SPEC_KEYS)})")
    base = c.get("base")
    _require(isinstance(base, str) and base, "base", f"must name a scenario file, got {base!r}")
    base_path = Path(base) if base.endswith((".yaml", ".yml")) else root / "config" / f"{base}.yaml"
    _require(base_path.is_file(), "base", f"no scenario file {base_path}")
    execution = c.get("execution", "core")
    _require(execution in EXECUTIONS, "execution", f"must be one of {list(EXECUTIONS)}, got {execution!r}")
    duration = c.get("duration")
    if duration is not None:
        duration = _number(duration, "duration")
        _require(duration > 0, "duration", f"must be > 0 s, got {duration}")
    replicates = c.get("replicates", 1)
    _require(isinstance(replicates, int) and not isinstance(replicates, bool) and replicates >= 1,
             "replicates", f"must be an integer >= 1, got {replicates!r}")
    seed = c.get("master_seed")
    _require(isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0, "master_seed",
             f"must be an integer >= 0 (every run's seed derives from it), got {seed!r}")
    raw_factors = c.get("factors") or {}
    _require(isinstance(raw_factors, dict) and raw_factors, "factors", "must be a non-empty mapping")
    thrusters = load_vessel_config().thrusters
    factors = []
    for fname, fraw in raw_factors.items():
        _require(fname in NAMED_FACTORS or _is_parameter_name(fname), f"factors.{fname}",
                 f"unknown factor; known: {sorted(NAMED_FACTORS)} or <section>.<parameter> of the "
                 "base scenario")
        factors.append(_factor(fname, fraw, thrusters))
    variant = next((f for f in factors if f.sets is not None), None)
    if variant is not None:
        named = {NAMED_FACTORS[f.name] for f in factors if f.name in NAMED_FACTORS and f.name != "variant"}
        both = sorted({p for values in variant.sets.values() for p in values} & ({f.name for f in factors} | named))
        _require(not both, "factors.variant", f"sets parameters that other factors set: {both}")
    paired = c.get("paired", "controller")
    pf = next((f for f in factors if f.name == paired), None)
    _require(pf is None or pf.crossed, "paired", f"the paired factor '{paired}' must have levels")
    names = {f.name for f in factors}
    _require(not ({"side", "onset"} & names) or "fault" in names, "factors",
             "side and onset describe the fault: give the fault factor too")
    side_rule = next((f for f in factors if f.name == "side" and f.rule), None)
    onset_rule = next((f for f in factors if f.name == "onset" and f.rule), None)
    _require(side_rule is None or onset_rule is not None, "factors.side",
             f"the side rule {side_rule.rule if side_rule else ''} needs an onset rule (a point on the plan)")
    if "fault" in names:
        _require("onset" in names, "factors.onset", "a fault needs its onset (trigger)")
        _require("side" in names, "factors.side", "a fault needs its side (left | right)")
    metrics = c.get("metrics") or []
    _require(isinstance(metrics, list) and metrics and all(isinstance(m, str) for m in metrics),
             "metrics", "must be a non-empty list of metric names")
    check_runs = c.get("check_runs", 0)
    _require(isinstance(check_runs, int) and check_runs >= 0, "check_runs",
             f"must be an integer >= 0, got {check_runs!r}")
    return CampaignSpec(name=name, description=str(c.get("description", "")), base=base_path,
                        execution=execution, duration=duration, replicates=replicates,
                        master_seed=seed, paired=paired, metrics=tuple(metrics),
                        factors=tuple(factors), check_runs=check_runs)


def _is_parameter_name(name: str) -> bool:
    section, _, rest = name.partition(".")
    return bool(section) and bool(rest)
