"""Campaigns: the spec refuses what is malformed before any run, naming the field; the expansion
is deterministic and paired; the store survives a kill -9 and the campaign resumes running only
what is missing; exports; the core-versus-graph check; the statistics."""
from __future__ import annotations

import copy
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from conftest import REPO
from usv_core.campaign import runner
from usv_core.campaign.spec import CampaignError, load_spec, spec_from_dict
from usv_core.campaign.stats import discordant, mean_interval, paired_ratio, proportion
from usv_core.campaign.store import ResultStore

SMOKE = REPO / "config" / "campaigns" / "smoke_s3.yaml"


def smoke_dict() -> dict:
    return yaml.safe_load(SMOKE.read_text())["campaign"]


def spec_with(**changes):
    c = smoke_dict()
    for key, value in changes.items():
        if key.startswith("factors."):
            name = key.split(".", 1)[1]
            if value is None:
                c["factors"].pop(name)
            else:
                c["factors"][name] = value
        else:
            c[key] = value
    return spec_from_dict(c, "t", REPO)


@pytest.mark.parametrize("changes, field", [
    ({"factors.speed_of_light": [1, 2]}, "factors.speed_of_light: unknown factor"),
    ({"factors.controller": []}, "factors.controller: the level list is empty"),
    ({"replicates": -3}, "replicates"),
    ({"replicates": 0}, "replicates"),
    ({"factors.fault": ["proportional 1.5"]}, "factors.fault[0]"),
    ({"factors.fault": ["limiting 150"]}, "factors.fault[0]"),
    ({"factors.fault": ["exploding 3"]}, "factors.fault[0]"),
    ({"factors.controller": ["pid"]}, "factors.controller[0]"),
    ({"factors.fault_source": ["guessed"]}, "factors.fault_source[0]"),
    ({"factors.side": ["port"]}, "factors.side[0]"),
    ({"factors.onset": {"variable": "z", "uniform": [1, 2]}}, "factors.onset.variable"),
    ({"factors.onset": {"variable": "t", "uniform": [5, 1]}}, "factors.onset.uniform"),
    ({"factors.onset": None}, "factors.onset"),
    ({"factors.disturbance_phase": {"normal": [0, 1]}}, "factors.disturbance_phase"),
    ({"factors.vessel.hull.safety_margin": [1.0, -0.5]}, "factors.vessel.hull.safety_margin[1]: hull.safety_margin must be >= 0"),
    ({"factors.vessel.hull.keel": [1.0]}, "factors.vessel.hull.keel[0]: vessel.hull.keel: the vessel config has no"),
    ({"factors.variant": {}}, "factors.variant: must map set names"),
    ({"factors.variant": {"a b": {}}}, "factors.variant.a b: a set name"),
    ({"factors.variant": {"x": {"dither": 2.0}}}, "factors.variant.x.dither: not a <section>.<parameter>"),
    ({"factors.variant": {"x": {"vessel.hull.safety_margin": -1.0}}},
     "factors.variant.x.vessel.hull.safety_margin[0]: hull.safety_margin must be >= 0"),
    ({"factors.variant": {"x": {"controller.mpc.horizon": 10}}, "factors.controller.mpc.horizon": [20]},
     "factors.variant: sets parameters that other factors set"),
    ({"factors.variant": {"x": {"controller.mode": "rbf"}}}, "factors.variant: sets parameters that other factors set"),
    ({"factors.variant": {"x": {"plant_simulator.disturbance_phase": 1.0}}},
     "factors.variant: sets parameters that other factors set"),
    ({"execution": "cloud"}, "execution"),
    ({"master_seed": None}, "master_seed"),
    ({"duration": -1.0}, "duration"),
    ({"metrics": []}, "metrics"),
    ({"base": "s99"}, "base"),
    ({"wibble": 1}, "campaign: unknown field"),
])
def test_a_malformed_spec_is_refused_naming_the_field(changes, field):
    with pytest.raises(CampaignError) as info:
        spec_with(**changes)
    assert field in str(info.value)


def test_the_runner_refuses_a_malformed_spec_before_any_run(tmp_path):
    bad = smoke_dict()
    bad["factors"]["fault"] = ["proportional 2"]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"campaign": bad}))
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "run_campaign.py"), str(path), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "factors.fault[0]" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_first_k_runs_the_first_k_replicates_of_every_cell_with_their_run_ids():
    spec = load_spec(SMOKE, REPO)
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "run_campaign.py"), str(SMOKE), "--first", "1",
                           "--dry-run"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    cells = len(spec.cells())
    assert f"{cells * 2} runs ({cells} cells x 1 replicates x 2 controller)" in proc.stdout
    first = next(r for r in spec.expand() if r.replicate == 0)
    assert f"{first.run_id} seed {first.seed}:" in proc.stdout
    refused = subprocess.run([sys.executable, str(REPO / "scripts" / "run_campaign.py"), str(SMOKE), "--first", "0",
                              "--dry-run"], capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2 and "--first must be at least 1" in refused.stderr


def test_the_expansion_is_deterministic_and_paired():
    spec = load_spec(SMOKE, REPO)
    runs, again = spec.expand(), load_spec(SMOKE, REPO).expand()
    assert [r.as_dict() for r in runs] == [r.as_dict() for r in again]
    assert len(runs) == len(spec.cells()) * spec.replicates * 2 == 16
    assert len({r.run_id for r in runs}) == len(runs)
    by_replicate = {}
    for r in runs:
        by_replicate.setdefault((r.cell, r.replicate), []).append(r)
    for pair in by_replicate.values():
        assert sorted(r.values["controller"] for r in pair) == ["rbf_ftc", "traditional"]
        shared = [{k: v for k, v in r.values.items() if k != "controller"} for r in pair]
        assert shared[0] == shared[1] and pair[0].seed == pair[1].seed       # every other factor shared
    seeds = {(r.cell, r.replicate): r.seed for r in runs}
    assert len(set(seeds.values())) == len(seeds)                             # one seed per replicate
    onsets = [r.values["onset"] for r in runs]
    assert all(15.0 <= o <= 25.0 for o in onsets) and len(set(onsets)) == len(by_replicate)
    other = copy.deepcopy(smoke_dict())
    other["master_seed"] = 8
    assert spec_from_dict(other, "x", REPO).expand()[0].values["onset"] != runs[0].values["onset"]


def test_runs_are_submitted_replicate_by_replicate_across_the_cells():
    spec = load_spec(SMOKE, REPO)
    runs = spec.expand()
    order = runner.submission_order(runs)
    assert sorted(r.run_id for r in order) == sorted(r.run_id for r in runs)
    cells, pairs = len(spec.cells()), len(runs) // (len(spec.cells()) * spec.replicates)
    first = order[:cells * pairs]                      # a campaign stopped here ...
    assert {r.cell for r in first} == set(range(cells)) and {r.replicate for r in first} == {0}
    for a, b in zip(order[::pairs], order[1::pairs]):  # ... and the pairs stay together
        assert (a.cell, a.replicate) == (b.cell, b.replicate)


def test_fault_source_estimated_runs_the_estimator_and_its_metrics_are_collected():
    """A core run with fault_source estimated: the controller's faults come from the estimator,
    and evaluate_run adds the estimator's metrics (absent from an announced run)."""
    from usv_core.campaign.execute import execute_core
    spec = spec_with(**{"factors.controller": ["rbf_ftc"], "factors.fault_source": ["announced", "estimated"],
                        "paired": "fault_source", "duration": 50.0,
                        "factors.onset": {"variable": "t", "levels": [30.0]}})
    runs = {r.values["fault_source"]: r for r in spec.expand() if r.cell == 1 and r.replicate == 0}
    assert runs["estimated"].values["fault"] == "proportional 0.5" and runs["estimated"].values["side"] == "right"
    announced, estimated = (execute_core(spec, runs[k]) for k in ("announced", "estimated"))
    assert not any(k.startswith("est_") for k in announced)
    assert estimated["fault_source"] == "estimated" and estimated["est_false_alarms"] == 0
    assert estimated["est_isolation_correct"] is True and 0.0 < estimated["est_detection_delay_s"] <= 1.0
    assert estimated["est_kind_10s"] == "proportional" and estimated["est_lambda_error_10s"] <= 0.01
    assert estimated["rms_ct_after_m"] <= 1.2 * announced["rms_ct_after_m"]


def _rows(db) -> list[str]:
    """The stored run ids ([] while the store is being created)."""
    try:
        with sqlite3.connect(db) as con:
            return [r[0] for r in con.execute("SELECT run_id FROM runs")]
    except sqlite3.OperationalError:
        return []


def _smoke_command(out) -> tuple[list[str], dict]:
    cmd = [sys.executable, str(REPO / "scripts" / "run_campaign.py"), str(SMOKE), "--out", str(out),
           "--num-cpus", "2"]
    return cmd, dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


def _start_smoke(out, stderr=subprocess.STDOUT, sigint_ignored=False):
    """The smoke campaign in a session of its own (so its Ray instance can be killed with it);
    `sigint_ignored`: started as a shell starts a background job, with SIGINT ignored."""
    cmd, env = _smoke_command(out)
    ignore = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if sigint_ignored else None
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=stderr, text=True,
                            start_new_session=True, preexec_fn=ignore), out / "results.sqlite"


def _wait_for_rows(proc, db, n: int, timeout: float = 300.0) -> None:
    """Until the store holds n runs; fails if the campaign ended first."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None and len(_rows(db)) < n:
        time.sleep(0.2)
    assert proc.poll() is None, "the campaign ended before it could be stopped"


@pytest.mark.slow
def test_a_campaign_killed_with_kill9_resumes_running_only_what_is_missing(tmp_path):
    out = tmp_path / "camp"
    cmd, env = _smoke_command(out)
    first, db = _start_smoke(out)
    try:
        _wait_for_rows(first, db, 3)
        os.kill(first.pid, signal.SIGKILL)
        first.wait(timeout=30)
    finally:
        try:
            os.killpg(first.pid, signal.SIGKILL)   # the local Ray instance it started
        except ProcessLookupError:
            pass
    stored = set(_rows(db))
    assert 3 <= len(stored) < 16
    second = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600, start_new_session=True)
    if second.returncode != 0:
        with ResultStore(db) as store:
            errors = [(r["run_id"], r["error"]) for r in store.rows() if r["status"] != "ok"]
        pytest.fail(f"resumed campaign exited {second.returncode}; failed runs {errors}; "
                    f"{second.stderr[-1500:]}")
    assert f"({len(stored)} already stored)" in second.stderr
    assert f"{16 - len(stored)}/{16 - len(stored)} done" in second.stderr
    final = _rows(db)
    assert len(final) == len(set(final)) == 16
    with ResultStore(db) as store:
        rows = store.rows()
    assert all(r["status"] == "ok" and r["metrics"]["rms_ct_after_m"] > 0 for r in rows)
    assert all(r["git_commit"] and r["host"] and r["wall_time_s"] > 0 for r in rows)
    import pyarrow.parquet as pq
    assert pq.read_table(out / "results.parquet").num_rows == 16
    assert len((out / "results.csv").read_text().splitlines()) == 17
    report = subprocess.run([sys.executable, str(REPO / "scripts" / "campaign_report.py"), str(out)],
                            capture_output=True, text=True, timeout=300)
    assert report.returncode == 0, report.stderr
    md = (out / "report.md").read_text()
    assert "all cells" in md and "rms_ct_after_m" in md and (out / "rms_ct_after_m.png").stat().st_size > 5000


@pytest.mark.slow
@pytest.mark.parametrize("target", ["group", "driver", "background"])
def test_ctrl_c_stops_a_campaign_promptly_and_keeps_what_it_stored(tmp_path, target):
    """SIGINT to the whole foreground group (Ctrl-C) or to the driver alone (kill -INT PID), also
    to a driver started in a script's background (which a shell starts with SIGINT ignored)."""
    proc, db = _start_smoke(tmp_path / "camp", stderr=subprocess.PIPE, sigint_ignored=target == "background")
    try:
        _wait_for_rows(proc, db, 1)
        (os.killpg if target == "group" else os.kill)(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert proc.returncode == 130, err[-1500:]
    assert "interrupted with" in err and "run the same command again to resume" in err
    with ResultStore(db) as store:
        rows = store.rows()
    assert 1 <= len(rows) < 16 and all(r["status"] == "ok" for r in rows), [r["error"] for r in rows]


@pytest.mark.slow
def test_the_built_in_check_finds_the_core_and_graph_runs_equal(tmp_path):
    """`--check`: a run both ways (the core loop; the recorded graph of run_scenario.sh) gives the
    same commands to 1e-9 N and the same metrics, the step counts included."""
    from usv_core.campaign.check import check_core_vs_graph
    spec = load_spec(REPO / "config" / "campaigns" / "smoke_s3.yaml", REPO)
    report = check_core_vs_graph(spec, spec.expand(), 1, REPO, tmp_path / "check")
    (run,) = report.runs
    assert run.steps == 400 and run.max_command_difference <= 1e-9, report.markdown()
    assert report.equal, report.markdown()


def test_a_failing_run_is_stored_as_failed_with_its_error(tmp_path, monkeypatch):
    """A run that raises (twice: Ray retries once) is recorded as failed, never dropped."""
    from usv_core.campaign import runner
    spec = load_spec(SMOKE, REPO)
    runs = spec.expand()[:2]

    def boom(spec, run, root, work_dir):
        raise RuntimeError(f"no such vessel for {run.run_id}")
    monkeypatch.setattr(runner, "execute", boom)
    with ResultStore(tmp_path / "r.sqlite", spec.metrics) as store:
        counts = runner.run_campaign(spec, store, REPO, tmp_path, num_cpus=1, runs=runs)
        rows = store.rows()
    assert counts == {"failed": 2}
    assert all("no such vessel" in r["error"] for r in rows)


def test_paired_ratio_and_its_interval():
    rng = np.random.default_rng(3)
    b = rng.uniform(1.0, 2.0, 200)
    a = 0.5 * b * rng.uniform(0.95, 1.05, 200)           # a is about half of b, pair by pair
    iv, median = paired_ratio(a, b, seed=1)
    assert iv.n == 200 and iv.estimate == pytest.approx(0.5, abs=0.01) and median == pytest.approx(0.5, abs=0.01)
    assert iv.low < iv.estimate < iv.high and iv.high - iv.low < 0.02
    unpaired = rng.permutation(b)
    iv2, _ = paired_ratio(0.5 * unpaired * rng.uniform(0.95, 1.05, 200), b, seed=1)
    assert iv2.high - iv2.low > iv.high - iv.low          # pairing is what makes the interval tight
    none, _ = paired_ratio([None, math.nan], [1.0, 2.0])
    assert none.n == 0 and math.isnan(none.estimate)


def test_wilson_interval():
    iv = proportion(0, 100)
    assert iv.estimate == 0 and iv.low == 0 and iv.high == pytest.approx(0.037, abs=0.001)
    iv = proportion(50, 100)
    assert iv.low == pytest.approx(0.404, abs=0.001) and iv.high == pytest.approx(0.596, abs=0.001)


def test_discordant_counts_and_the_exact_mcnemar_test():
    d = discordant([(False, True)] * 10 + [(True, True)] * 3 + [(False, False)] * 7)
    assert (d.only_a, d.only_b, d.both, d.neither) == (0, 10, 3, 7)
    assert d.p_value == pytest.approx(2 * 0.5 ** 10)
    assert discordant([(True, False)] * 100).p_value == pytest.approx(1.6e-30, rel=0.02)
    assert discordant([(True, False), (False, True)]).p_value == 1.0
    assert discordant([(True, True), (False, False)]).p_value == 1.0   # no discordant pair


def test_mean_interval_covers_the_mean_and_narrows_with_n():
    rng = np.random.default_rng(5)
    small, large = mean_interval(rng.normal(2.0, 1.0, 20), seed=1), mean_interval(rng.normal(2.0, 1.0, 500), seed=1)
    for iv in (small, large):
        assert iv.low < iv.estimate < iv.high and iv.low < 2.0 < iv.high
    assert large.high - large.low < 0.5 * (small.high - small.low)
    assert mean_interval([None, math.nan]).n == 0


def test_an_interim_report_of_the_first_k_replicates_has_balanced_cells(tmp_path):
    """campaign_report --first K reads only replicates < K of every cell, whatever else is stored."""
    spec = load_spec(SMOKE, REPO)
    with ResultStore(tmp_path / "results.sqlite", spec.metrics) as store:
        store.set_campaign(spec.name, {"path": str(SMOKE), "text": SMOKE.read_text()})
        for run in spec.expand():
            if run.cell == 0 or run.replicate == 0:       # cell 0 ran ahead of the others
                store.record(run.as_dict(), "ok", {m: 1.0 + run.replicate for m in spec.metrics},
                             wall_time=1.0, git_commit="x", host="h", execution="core")
    report = subprocess.run([sys.executable, str(REPO / "scripts" / "campaign_report.py"), str(tmp_path),
                             "--first", "1"], capture_output=True, text=True, timeout=300)
    assert report.returncode == 0, report.stderr
    md = (tmp_path / "report.md").read_text()
    assert "Only replicates 0-0 of every cell (--first 1)." in md
    assert "(2)" not in md and "(1)" in md             # n = 1 in every cell, cell 0's second replicate left out
    for metric in spec.metrics:                         # box plots and the paired ratios' figure
        assert (tmp_path / f"{metric}.png").is_file() and (tmp_path / f"ratios_{metric}.png").is_file()
        assert f"![ratios_{metric}](ratios_{metric}.png)" in md
    refused = subprocess.run([sys.executable, str(REPO / "scripts" / "campaign_report.py"), str(tmp_path),
                              "--first", "0"], capture_output=True, text=True, timeout=300)
    assert refused.returncode == 2 and "--first must be >= 1" in refused.stderr


def test_pool_by_pools_the_ratios_over_the_cells_of_each_level(tmp_path):
    """--pool-by side adds a pooled ratio per side; an unknown or the paired factor is refused."""
    spec = load_spec(SMOKE, REPO)
    with ResultStore(tmp_path / "results.sqlite", spec.metrics) as store:
        store.set_campaign(spec.name, {"path": str(SMOKE), "text": SMOKE.read_text()})
        for run in spec.expand():  # rbf_ftc: 2x traditional's on the left, 4x on the right
            v = run.values
            value = 1.0 if v["controller"] == "traditional" else (2.0 if v["side"] == "left" else 4.0)
            store.record(run.as_dict(), "ok", {m: value for m in spec.metrics},
                         wall_time=1.0, git_commit="x", host="h", execution="core")
    script = [sys.executable, str(REPO / "scripts" / "campaign_report.py"), str(tmp_path)]
    report = subprocess.run(script + ["--pool-by", "side"], capture_output=True, text=True, timeout=300)
    assert report.returncode == 0, report.stderr
    md = (tmp_path / "report.md").read_text()
    assert "| **side left** | rms_ct_after_m | **2** (4); 2 |" in md
    assert "| **side right** | rms_ct_after_m | **4** (4); 4 |" in md
    assert "| **all cells** | rms_ct_after_m | **3 [" in md  # ratio of the means, 24 / 8
    for bad in ("controller", "planet"):
        refused = subprocess.run(script + ["--pool-by", bad], capture_output=True, text=True, timeout=300)
        assert refused.returncode == 2 and f"--pool-by {bad}: not a crossed factor" in refused.stderr


def test_proportions_are_pooled_and_their_paired_discordant_counts_reported(tmp_path):
    """traditional collides in every left-side run, rbf_ftc only in cell 0's replicate 0."""
    spec = load_spec(SMOKE, REPO)
    with ResultStore(tmp_path / "results.sqlite", spec.metrics) as store:
        store.set_campaign(spec.name, {"path": str(SMOKE), "text": SMOKE.read_text()})
        for run in spec.expand():
            v = run.values
            hit = v["side"] == "left" and (v["controller"] == "traditional" or (run.cell, run.replicate) == (0, 0))
            store.record(run.as_dict(), "ok", {**{m: 1.0 for m in spec.metrics}, "collisions": int(hit),
                                               "reversal_healthy_after_fault": hit},
                         wall_time=1.0, git_commit="x", host="h", execution="core")
    report = subprocess.run([sys.executable, str(REPO / "scripts" / "campaign_report.py"), str(tmp_path)],
                            capture_output=True, text=True, timeout=300)
    assert report.returncode == 0, report.stderr
    md = (tmp_path / "report.md").read_text()
    assert "| **all cells** | traditional | 0.5 [" in md and "| **all cells** | rbf_ftc | 0.125 [" in md
    assert "| P(collision) | rbf_ftc | 0 | 3 | 1 | 4 | 0.25 |" in md
    assert "| P(reversal on a healthy thruster) | rbf_ftc | 0 | 3 | 1 | 4 | 0.25 |" in md
    assert "P(reversal on a faulted thruster)" not in md      # no run judged it


def test_a_variant_varies_its_parameters_together_as_one_paired_factor():
    """variant: each run gets its set's parameters; the sets of a replicate share every other
    factor (the seed, the fault, the onset, the phase); run ids name the set."""
    from usv_core.campaign.execute import scenario_of
    dithered = {"controller.rbf.dither": 2.0, "controller.rbf.dither_common": 2.0}
    spec = spec_with(paired="variant", **{"factors.variant": {"plain": {}, "dithered": dithered}})
    runs = spec.expand()
    assert spec.factor("variant").levels == ("plain", "dithered") and len(runs) == 2 * len(spec.cells()) * spec.replicates
    for plain, dith in zip(runs[::2], runs[1::2]):
        assert plain.run_id.endswith("-plain") and dith.run_id.endswith("-dithered")
        assert plain.seed == dith.seed and plain.values["onset"] == dith.values["onset"]
        assert {k: v for k, v in dith.values.items() if k not in dithered} == {**plain.values, "variant": "dithered"}
    controller = scenario_of(spec, runs[1]).section("controller")
    assert (controller["rbf.dither"], controller["rbf.dither_common"]) == (2.0, 2.0)
    assert "rbf.dither" not in scenario_of(spec, runs[0]).section("controller")


def test_a_vessel_factor_reaches_the_core_run_and_its_metrics():
    """vessel.hull.safety_margin: the run's scenario gets a vessel section; the core loop and the
    metrics use that vessel (the corridor is the margin)."""
    from usv_core.campaign.execute import scenario_of
    spec = spec_with(**{"factors.vessel.hull.safety_margin": [0.5, 1.5]})
    runs = spec.expand()
    margins = {r.values["vessel.hull.safety_margin"] for r in runs}
    assert margins == {0.5, 1.5}
    run = next(r for r in runs if r.values["vessel.hull.safety_margin"] == 0.5)
    scenario = scenario_of(spec, run)
    assert scenario.vessel().hull.safety_margin == 0.5
    assert scenario.section("vessel") == {"hull.safety_margin": 0.5}


def test_onset_slopes_names_a_run_the_spec_does_not_have():
    """The diagnostic refuses an unknown run id before it runs anything (exit 2, the id named)."""
    out = subprocess.run([sys.executable, str(REPO / "scripts" / "onset_slopes.py"),
                          str(REPO / "config" / "campaigns" / "s5_onset_features.yaml"), "c999-r0000-nothing"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and "no run ['c999-r0000-nothing'] in s5_onset_features" in out.stderr


def test_cruise_speed_prints_the_model_slopes_and_refuses_bad_overrides():
    """The cruise diagnostic: per window the speed, and the thrust per m/s of the real plant, the
    nominal model and (RBF modes) the network-corrected model; a --set without '=' or naming no
    parameter is refused before anything runs."""
    script, s3 = str(REPO / "scripts" / "cruise_speed.py"), str(REPO / "config" / "s3.yaml")
    for bad, text in (("controller.mpc.weights.thrust", "is not SECTION.PARAM=VALUE"),
                      ("controller.mpc.weight.thrust=0", "'controller.mpc.weight.thrust': not a parameter")):
        out = subprocess.run([sys.executable, script, s3, "rbf_ftc", "--set", bad], capture_output=True, text=True,
                             timeout=300)
        assert out.returncode == 2 and text in out.stderr, out.stderr
    for mode, network in (("traditional", False), ("rbf_ftc", True)):
        out = subprocess.run([sys.executable, script, s3, mode, "--duration", "20", "--windows", "5,20", "--set",
                              "controller.mpc.weights.thrust=0"], capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        lines = out.stdout.splitlines()
        assert lines[0] == f"s3 {mode} (controller.mpc.weights.thrust=0): fault at None s"
        assert lines[1].startswith("  5-20 s: u 0.")
        assert "real plant:" in lines[2] and "d u'/d T +0.00651" in lines[2]   # 1 / m11 of the real plant
        assert "nominal:" in lines[3] and "d u'/d T +0.00705" in lines[3]      # and of the nominal model
        assert ("the model:" in out.stdout) is network
