"""Fault schedule parsing and triggers."""
from __future__ import annotations

import math

import pytest

from usv_core.errors import ConfigError
from usv_core.fault_schedule import FaultInjector, parse_schedule
from usv_core.faults import FaultKind, Thruster, ThrusterFault
from usv_core.vessel import load_vessel_config

THRUSTERS = load_vessel_config().thrusters


def test_parses_the_paper_scenarios():
    s3, s4, clear = parse_schedule(["right proportional 0.5 x>=75", "RIGHT Limiting 50 x >= 100",
                                    "left none distance>=12.5"], THRUSTERS)
    assert s3.fault == ThrusterFault(Thruster.RIGHT, FaultKind.PROPORTIONAL, effectiveness=0.5)
    assert (s3.trigger.variable, s3.trigger.operator, s3.trigger.threshold) == ("x", ">=", 75.0)
    assert s4.fault == ThrusterFault(Thruster.RIGHT, FaultKind.LIMITING, max_thrust=50.0)
    assert clear.fault.kind is FaultKind.NONE and clear.trigger.variable == "distance"


@pytest.mark.parametrize("text, match", [
    ("right proportional 1.5 x>=75", "effectiveness"),
    ("right proportional -0.1 t>=1", "effectiveness"),
    ("right proportional nan t>=1", "effectiveness"),
    ("right limiting 0 x>=1", "max_thrust"),
    ("right limiting 100 x>=1", "max_thrust"),
    ("right limiting inf x>=1", "max_thrust"),
    ("middle proportional 0.5 x>=1", "unknown thruster"),
    ("right stuck 0.5 x>=1", "unknown fault kind"),
    ("right proportional x>=1", "needs a value"),
    ("right none 0.5 x>=1", "takes no value"),
    ("right proportional 0.5 z>=1", "unknown trigger variable"),
    ("right proportional 0.5 t<=1", "'t' triggers take '>='"),
    ("right proportional 0.5 distance>=-3", "threshold must be >= 0"),
    ("right proportional 0.5 when x is 75", "cannot parse"),
    ("", "cannot parse"),
])
def test_bad_entries_name_the_problem_and_the_entry(text, match):
    with pytest.raises(ConfigError, match=match) as info:
        parse_schedule(["right proportional 0.5 x>=1", text], THRUSTERS)
    assert "schedule[1]" in str(info.value)


def test_a_position_trigger_fires_once_at_the_first_sample_past_it():
    inj = FaultInjector(parse_schedule(["right proportional 0.5 x>=75"], THRUSTERS))
    fired_at = []
    for k in range(2000):
        x = 0.08 * k  # 0.8 m/s sampled at 10 Hz, then back and forth past the line
        if k > 1200:
            x = 80.0 - 0.08 * (k - 1200) * (1 if k % 2 else -1)
        if inj.on_odometry(0.1 * k, x, 5.0):
            fired_at.append((k, x))
    assert len(fired_at) == 1
    k, x = fired_at[0]
    assert x >= 75.0 and 0.08 * (k - 1) < 75.0
    assert inj.state.right.effectiveness == 0.5 and inj.state.left is None


def test_time_distance_and_decreasing_triggers():
    inj = FaultInjector(parse_schedule(["left limiting 40 t>=2", "right proportional 0.2 distance>=10",
                                        "left none y<=-3"], THRUSTERS))
    events = {}
    for k in range(200):
        t = 0.1 * k
        # 3 m/s along x, then heading south after 5 s
        x, y = (3.0 * t, 0.0) if t <= 5.0 else (15.0, -3.0 * (t - 5.0))
        for e in inj.on_odometry(t, x, y):
            events[e.text] = (t, x, y, inj.distance)
    t, *_ = events["left limiting 40 t>=2"]
    assert t == pytest.approx(2.0)
    t, _, _, dist = events["right proportional 0.2 distance>=10"]
    assert dist >= 10.0 and dist - 0.3 < 10.0 + 1e-9
    t, _, y, _ = events["left none y<=-3"]
    assert y <= -3.0 and t == pytest.approx(6.0)
    assert inj.state.left is None and inj.state.right.effectiveness == 0.2
    assert all(inj.fired)


def test_manual_changes_and_clearing():
    inj = FaultInjector()
    f = ThrusterFault(Thruster.LEFT, FaultKind.PROPORTIONAL, effectiveness=0.7)
    assert inj.set_fault(f) and not inj.set_fault(f)  # no change the second time
    assert inj.set_fault(ThrusterFault(Thruster.LEFT, FaultKind.NONE))
    assert inj.state.faults == []
    inj.set_fault(f)
    assert inj.clear_all() and not inj.clear_all()


def test_non_finite_odometry_is_refused():
    with pytest.raises(ConfigError, match="finite"):
        FaultInjector().on_odometry(0.0, math.nan, 0.0)
