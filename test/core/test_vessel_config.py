"""Vessel configuration: the packaged file loads, bad values are refused naming the key."""
import copy

import pytest
import yaml

from usv_core.errors import ConfigError
from usv_core.vessel import DEFAULT_VESSEL_CONFIG, load_vessel_config, vessel_config_from_dict


@pytest.fixture
def raw():
    return yaml.safe_load(DEFAULT_VESSEL_CONFIG.read_text())


def test_packaged_config_has_table2_rows():
    cfg = load_vessel_config()
    assert cfg.real_plant.m11 == 153.65 and cfg.nominal_model.m11 == 141.85
    assert cfg.real_plant.Xu == -40.3 and cfg.nominal_model.Xu == -45.6
    assert (cfg.thrusters.min_thrust, cfg.thrusters.max_thrust, cfg.thrusters.arm) == (-50.0, 100.0, 0.5)
    assert cfg.planning.v_max == 1.0 and cfg.planning.w_max == 0.3


@pytest.mark.parametrize("section,key,value,fragment", [
    ("real_plant", "m11", 0.0, "real_plant.m11 must be > 0"),
    ("nominal_model", "m33", -1.0, "nominal_model.m33 must be > 0"),
    ("real_plant", "Xu", 5.0, "real_plant.Xu must be <= 0"),
    ("thrusters", "arm", 0.0, "thrusters.arm"),
    ("thrusters", "min_thrust", 200.0, "min_thrust"),
    ("hull", "radius", -1.0, "hull.radius"),
    ("planning", "a_min", 0.1, "planning.a_min"),
    ("planning", "v_max", float("nan"), "planning.v_max' must be finite"),
    ("planning", "w_max", "fast", "planning.w_max' must be a number"),
])
def test_bad_value_is_refused_naming_the_key(raw, section, key, value, fragment):
    bad = copy.deepcopy(raw)
    bad[section][key] = value
    with pytest.raises(ConfigError, match=fragment.replace(".", r"\.").replace("'", "'")):
        vessel_config_from_dict(bad)


def test_missing_key_and_section(raw):
    bad = copy.deepcopy(raw)
    del bad["hull"]["radius"]
    with pytest.raises(ConfigError, match=r"'hull\.radius' is missing"):
        vessel_config_from_dict(bad)
    bad = copy.deepcopy(raw)
    del bad["planning"]
    with pytest.raises(ConfigError, match="section 'planning'"):
        vessel_config_from_dict(bad)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_vessel_config(tmp_path / "nope.yaml")


def test_a_scenarios_vessel_section_overrides_the_packaged_vessel():
    from usv_core.vessel import vessel_with_overrides
    base = load_vessel_config()
    raw, vessel = vessel_with_overrides({"hull.safety_margin": 0.5})
    assert vessel.hull.safety_margin == 0.5 and raw["hull"]["safety_margin"] == 0.5
    assert vessel.hull.radius == base.hull.radius and vessel.thrusters == base.thrusters
    assert vessel_with_overrides({"hull": {"safety_margin": 1.0}})[1].hull.safety_margin == 1.0
    assert vessel_with_overrides({})[1] == base
    with pytest.raises(ConfigError, match=r"vessel\.hull\.margin: the vessel config has no such key"):
        vessel_with_overrides({"hull.margin": 1.0})
    with pytest.raises(ConfigError, match=r"vessel\.keel\.depth"):
        vessel_with_overrides({"keel.depth": 1.0})
    with pytest.raises(ConfigError, match="safety_margin must be >= 0"):
        vessel_with_overrides({"hull.safety_margin": -1.0})
