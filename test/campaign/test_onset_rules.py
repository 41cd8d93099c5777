"""Fault onsets placed on the plan (usv_core.campaign.onset) of the S5 harbour scenario: the rules
name the right pose (checked against brute force), give a `distance>=D` trigger D = the pose's
distance along the plan minus the lead, and the side rule picks the nearest obstacle's side."""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from conftest import REPO
from usv_core.campaign.execute import scenario_of
from usv_core.campaign.onset import base_plan, obstacle_side, onset_distance, travelled
from usv_core.campaign.spec import CampaignError, spec_from_dict
from usv_core.scenario_file import ScenarioFile
from usv_core.vessel import load_vessel_config

S5 = REPO / "config" / "s5.yaml"


@pytest.fixture(scope="module")
def s5_plan():
    return base_plan(ScenarioFile.load(S5), load_vessel_config())


def test_min_clearance_names_the_closest_pose(s5_plan):
    plan, chart = s5_plan
    d, i = onset_distance("min_clearance", 25.0, plan, chart)
    pts = np.asarray(plan.points)
    blocked = chart.cell_centers(*np.argwhere(chart.blocked)[:, ::-1].T)
    near = [np.min(np.hypot(*(blocked - p).T)) for p in pts[::5]]     # brute force on every 5th pose
    assert np.hypot(*(blocked - pts[i]).T).min() <= min(near) + chart.resolution
    assert d == pytest.approx(travelled(plan)[i] - 25.0)


def test_tightest_turn_names_a_pose_of_the_largest_curvature(s5_plan):
    plan, chart = s5_plan
    d, i = onset_distance("tightest_turn", 0.0, plan, chart)
    v, w = np.asarray(plan.speeds), np.asarray(plan.yaw_rates)
    moving = v > 0.05
    kappa = np.abs(w[moving]) / v[moving]
    assert abs(w[i]) / v[i] == pytest.approx(kappa.max(), abs=1e-6)
    assert d == pytest.approx(travelled(plan)[i])
    assert onset_distance("tightest_turn", 1e6, plan, chart)[0] == 0.0    # a lead longer than the way there


def test_the_side_rule_picks_the_nearest_obstacles_side(s5_plan):
    plan, chart = s5_plan
    _, i = onset_distance("min_clearance", 0.0, plan, chart)
    side = obstacle_side(plan, chart, i)
    pts = np.asarray(plan.points)
    blocked = chart.cell_centers(*np.argwhere(chart.blocked)[:, ::-1].T)
    nearest = blocked[np.argmin(np.hypot(*(blocked - pts[i]).T))] - pts[i]
    heading = math.atan2(*(pts[i + 1] - pts[i])[::-1])
    assert side == ("left" if math.cos(heading) * nearest[1] - math.sin(heading) * nearest[0] > 0 else "right")


def test_a_campaign_run_gets_the_rules_distance_trigger(s5_plan):
    plan, chart = s5_plan
    c = yaml.safe_load((REPO / "config" / "campaigns" / "smoke_s3.yaml").read_text())["campaign"]
    c = copy.deepcopy(c)
    c.update(base="s5", duration=10.0, replicates=3)
    c["factors"].update(fault=["proportional 0.25"], side={"rule": "toward_obstacle"},
                        onset={"rule": "tightest_turn", "lead": {"uniform": [10.0, 40.0]}})
    spec = spec_from_dict(c, "t", REPO)
    runs = spec.expand()
    leads = {r.values["onset_lead"] for r in runs}
    assert len(leads) == 3 and all(10.0 <= x <= 40.0 for x in leads)
    run = runs[0]
    d, i = onset_distance("tightest_turn", run.values["onset_lead"], plan, chart)
    entry = scenario_of(spec, run).section("fault_injector")["schedule"]
    assert entry == [f"{obstacle_side(plan, chart, i)} proportional 0.25 distance>={d!r}"]


def test_a_side_rule_needs_an_onset_rule():
    c = yaml.safe_load((REPO / "config" / "campaigns" / "smoke_s3.yaml").read_text())["campaign"]
    c["factors"]["side"] = {"rule": "toward_obstacle"}
    with pytest.raises(CampaignError, match="factors.side"):
        spec_from_dict(c, "t", REPO)
