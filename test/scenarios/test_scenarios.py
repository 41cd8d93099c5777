"""Scenario scripts end to end: S2 through scripts/run_scenario.sh, a short S3
for both controllers through the script with the report on its bags, the replay of a
recorded bag's odometry through bag_player into a fresh controller, and S3 with the fault
estimator's faults against the core loop.

The S3 runs are cut to 105 s of sim time: the fault (lambda = 0.5, right thruster, x >= 75 m) fires
near t = 94 s, so every run has a pre-fault and a post-fault segment.
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys

import numpy as np
import pytest
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from conftest import REPO, free_domain, spin_until
from usv_common.geometry import time_to_ns
from usv_common.qos import RELIABLE
from usv_core.faults import FaultKind
from usv_core.maps.scenario import load_scenario
from usv_core.recording.reader import BagReader
from usv_core.report.evaluation import evaluate_run
from usv_core.report.rundata import core_run_data, load_run
from usv_core.scenario_file import ScenarioFile, run_core
from usv_interfaces.msg import ThrusterCommand

S3_DURATION = 105.0
SCRIPT = REPO / "scripts" / "run_scenario.sh"


@pytest.fixture(scope="module")
def module_env():
    """One ROS_DOMAIN_ID for the module's scenario runs (they run one after the other)."""
    with free_domain() as did:
        env = dict(os.environ, ROS_DOMAIN_ID=str(did), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        yield env


@pytest.fixture(scope="module")
def s3_runs(module_env, tmp_path_factory):
    root = tmp_path_factory.mktemp("s3")
    runs = {}
    for controller in ("traditional", "rbf_ftc"):
        run = root / f"s3-{controller}"
        proc = subprocess.run([str(SCRIPT), "s3", controller, "--duration", str(S3_DURATION), "--out", str(run),
                               "--no-metrics"], env=module_env, capture_output=True, text=True, timeout=280)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
        runs[controller] = run
    return runs


@pytest.fixture(scope="module")
def s3_estimated(module_env, tmp_path_factory):
    """S3 with rbf_ftc taking the fault estimator's faults (--fault-source estimated)."""
    run = tmp_path_factory.mktemp("s3e") / "s3-rbf_ftc-estimated"
    proc = subprocess.run([str(SCRIPT), "s3", "rbf_ftc", "--fault-source", "estimated", "--duration",
                           str(S3_DURATION), "--out", str(run), "--no-metrics"], env=module_env,
                          capture_output=True, text=True, timeout=280)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return run


def test_scenario_files_agree_with_the_harbour_scenario():
    """S2/S5 plan from the harbour scenario's start to its goal; S5's plant starts where the plan does."""
    harbour = load_scenario("homer_harbour")
    for name in ("s2", "s5"):
        cfg = yaml.safe_load((REPO / "config" / f"{name}.yaml").read_text())
        req = cfg["plan_request"]["ros__parameters"]
        assert req["start"] == pytest.approx(list(harbour.start))
        assert req["goal"] == pytest.approx(list(harbour.goal))
        assert req["goal_radius"] == pytest.approx(harbour.goal_radius)
        assert cfg["map_loader"]["ros__parameters"]["map_url"] == "scenario:homer_harbour"
    s5 = yaml.safe_load((REPO / "config" / "s5.yaml").read_text())
    state = s5["plant_simulator"]["ros__parameters"]["initial_state"]
    req = s5["plan_request"]["ros__parameters"]
    assert state[:3] == req["start"] and state[3] == req["start_speed"]
    assert s5["controller"]["ros__parameters"]["reference"]["source"] == "path"
    assert s5["controller"]["ros__parameters"]["wait_for_reference"] is True


@pytest.mark.slow
def test_s2_plans_on_the_harbour_chart_and_records_the_plan(module_env, tmp_path):
    run = tmp_path / "s2"
    proc = subprocess.run([str(SCRIPT), "s2", "rrt_star_smart", "--out", str(run)], env=module_env,
                          capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    plan = yaml.safe_load((run / "plan.yaml").read_text())
    assert plan["error_name"] == "SUCCESS" and plan["planner"] == "rrt_star_smart" and plan["seed"] == 7
    assert yaml.safe_load((run / "run.yaml").read_text())["planner"] == "rrt_star_smart"
    with BagReader(run / "bag") as bag:
        counts = {t: v.message_count for t, v in bag.topics().items()}
        paths = [m for _, _, m in bag.decoded(["/usv/reference_path"])]
    assert counts["/map"] >= 1 and counts["/planner/tree"] >= 1 and len(paths) == 1
    xy = np.array([(p.pose.position.x, p.pose.position.y) for p in paths[0].poses])
    assert len(xy) == plan["poses"]
    assert np.hypot(*(xy[0] - plan["start"][:2])) < 1e-6
    assert np.hypot(*(xy[-1] - plan["goal"])) <= plan["goal_radius"] + 1e-6
    length = float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))
    assert length == pytest.approx(plan["path_length_m"], rel=0.02)
    # the report of a planning-only run: the plan over the chart and the plan table
    rep = subprocess.run([sys.executable, str(REPO / "scripts" / "report.py"), str(run), "--out", str(tmp_path / "r")],
                         capture_output=True, text=True, timeout=120)
    assert rep.returncode == 0, rep.stderr
    md = (tmp_path / "r" / "summary.md").read_text()
    assert f"| rrt_star_smart | 7 | {plan['path_length_m']:.1f} |" in md
    assert (tmp_path / "r" / "plan.png").stat().st_size > 10_000


def test_s2_refuses_a_controller_in_the_planner_slot(module_env, tmp_path):
    proc = subprocess.run([str(SCRIPT), "s2", "rbf_ftc", "--out", str(tmp_path / "x")], env=module_env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "the second argument is the planner" in proc.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_short_s3_runs_give_a_sane_report(s3_runs, tmp_path):
    out = tmp_path / "report"
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "report.py"), str(s3_runs["traditional"]),
                           str(s3_runs["rbf_ftc"]), "--out", str(out)], capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    m = {r["label"]: r for r in json.loads((out / "metrics.json").read_text())["runs"]}
    for label, r in m.items():
        assert r["scenario"] == "s3" and r["sim_time_s"] == pytest.approx(S3_DURATION)
        assert r["first_sample_s"] == 0.0 and r["odometry_samples"] == int(S3_DURATION / 0.1) + 1
        assert r["odometry_without_command"] == 0 and r["fallback_steps"] == 0, label
        assert r["fault"] == "right proportional lambda = 0.5"
        assert 75.3 <= r["fault_x_m"] < 75.6 and 85.0 < r["fault_time_s"] < 100.0, label  # x >= 75 m + 0.5 s
        assert r["max_ct_before_m"] == pytest.approx(5.0, abs=0.01)       # S3 starts 5 m off the line
        assert r["rms_ct_before_settled_m"] < 0.3, label                  # settled on the line before the fault
        assert r["collision_checked"] is False and r["goal_reached"] is None   # no chart, no goal in S3
        assert 0.0 < r["solve_time_p50_ms"] < 100.0
    # the paper's Figs. 8-11 claim: after the fault the strategy keeps the line, the traditional MPC drifts
    assert m["rbf_ftc"]["max_ct_after_m"] < 0.5 * m["traditional"]["max_ct_after_m"]
    md = (out / "summary.md").read_text()
    assert "## s3" in md and "traditional" in md and "rbf_ftc" in md
    for name in ("trajectory", "yaw", "displacement", "speed", "thrust", "force_moment", "mpc_vs_real", "tracking",
                 "fault_window"):
        assert (out / f"{name}.png").stat().st_size > 10_000, name


def _first_per_stamp(rows):
    out = {}
    for stamp, left, right in rows:
        out.setdefault(stamp, (left, right))
    return out


@pytest.mark.slow
def test_replaying_the_odometry_into_a_fresh_controller_reproduces_the_commands(s3_runs, ros_context, ros_env,
                                                                               tmp_path):
    """Lock-step is deterministic: bag_player feeds the recorded /usv/odom, /usv/fault and /clock
    of the rbf_ftc run (network training and the fault-tolerant strategy included), as recorded,
    into a new controller process started like the run's (`ros2 run`, the run's parameter file);
    every odometry stamp gets bit-for-bit the recorded command. The fault needs no special
    handling: it is announced for a later step (the injector's activation_delay) and acts from
    that step whenever it arrives before it."""
    run = s3_runs["rbf_ftc"]
    topics = ["/usv/odom", "/usv/fault"]
    with BagReader(run / "bag") as bag:
        recorded = _first_per_stamp((time_to_ns(m.header.stamp), m.left, m.right)
                                    for _, _, m in bag.decoded(["/usv/thrust_cmd"]))
        odom_stamps = sorted({time_to_ns(m.header.stamp) for _, _, m in bag.decoded(["/usv/odom"])})
        faults = [m for _, _, m in bag.decoded(["/usv/fault"]) if m.faults]
    assert len(faults) == 1 and time_to_ns(faults[0].header.stamp) in odom_stamps  # due at a control step
    assert len(odom_stamps) == int(S3_DURATION / 0.1) + 1

    listener = Node("replay_listener", context=ros_context)
    replayed = []
    listener.create_subscription(ThrusterCommand, "/usv/thrust_cmd",
                                 lambda m: replayed.append((time_to_ns(m.header.stamp), m.left, m.right)), RELIABLE)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(listener)
    log_file = open(tmp_path / "replay_controller.log", "w")
    controller = subprocess.Popen(["ros2", "run", "usv_control_pkg", "controller", "--ros-args", "--params-file",
                                   str(run / "params.yaml"), "-p", "mode:=rbf_ftc", "-p", "wait_for_subscriber:=''"],
                                  env=ros_env, stdout=log_file, stderr=subprocess.STDOUT)
    player = None
    try:
        # the controller is up once its command publisher is discovered
        assert spin_until(executor, lambda: listener.count_publishers("/usv/thrust_cmd") > 0, 60.0)
        # rate 5: 105 s of sim time in 21 s, odometry 20 ms apart (the controller needs 1-3 ms a step)
        player = subprocess.Popen(["ros2", "run", "usv_sim_pkg", "bag_player", "--ros-args", "-p",
                                   f"bag:={run / 'bag'}", "-p", f"topics:={topics}", "-p", "rate:=5.0",
                                   "-p", "start_delay:=3.0"],
                                  env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        assert spin_until(executor, lambda: player.poll() is not None, 150.0), "bag_player did not finish"
        last = odom_stamps[-1]
        spin_until(executor, lambda: any(s == last for s, _, _ in replayed), 10.0)
        assert player.returncode == 0, player.stdout.read()
    finally:
        for proc in (player, controller):
            if proc is not None and proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                proc.wait(timeout=20)
        log_file.close()
        executor.shutdown()
        listener.destroy_node()
    got = _first_per_stamp(replayed)
    missing = [s for s in odom_stamps if s not in got]
    assert not missing, f"{len(missing)} odometry stamps got no replayed command, first {missing[0] * 1e-9:.1f} s"
    differ = [(s * 1e-9, recorded[s], got[s]) for s in odom_stamps if recorded[s] != got[s]]
    worst = max((max(abs(a - b) for a, b in zip(r, g)) for _, r, g in differ), default=0.0)
    assert not differ, (f"{len(differ)} of {len(odom_stamps)} commands differ (largest by {worst:.3g} N); "
                        f"first (t, recorded, replayed): {differ[0]}")


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["traditional", "rbf_ftc"])
def test_the_core_loop_runs_the_graph_s3_to_the_same_step_and_commands(s3_runs, controller, tmp_path):
    """One fault path: the same S3 spec (the run's parameter file) in the core loop
    (scripts/run_core.py, its own process) puts the fault at the same control period as the
    graph did, and every command equals the recorded one to 1e-9 N."""
    run = s3_runs[controller]
    out = tmp_path / "core.npz"
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "run_core.py"), str(run / "params.yaml"),
                           controller, "--duration", str(S3_DURATION), "--out", str(out)],
                          capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    core = np.load(out)
    with BagReader(run / "bag") as bag:
        commands = _first_per_stamp((time_to_ns(m.header.stamp), m.left, m.right)
                                    for _, _, m in bag.decoded(["/usv/thrust_cmd"]))
        delivered = _first_per_stamp((time_to_ns(m.header.stamp), m.left, m.right)
                                     for _, _, m in bag.decoded(["/usv/thrust_actual"]))
        onset = [time_to_ns(m.header.stamp) for _, _, m in bag.decoded(["/usv/fault"]) if m.faults]
    stamps = [int(round(t * 1e9)) for t in core["t"]]
    assert len(stamps) == int(S3_DURATION / 0.1) and all(s in commands for s in stamps)
    graph_cmd = np.array([commands[s] for s in stamps])
    graph_delivered = np.array([delivered[s] for s in stamps])
    assert np.max(np.abs(graph_cmd - core["command"])) <= 1e-9
    assert np.max(np.abs(graph_delivered - core["delivered"])) <= 1e-9
    assert len(onset) == 1 and int(round(float(core["fault_time"]) * 1e9)) == onset[0]


@pytest.mark.slow
def test_the_core_loop_runs_the_graph_s3_with_estimated_faults_alike(s3_estimated, tmp_path):
    """The estimated fault source: the graph's fault_estimator and the core loop's decide the same
    faults for the same steps, the controller follows them alike (every command within 1e-8 N:
    the graph's yaw comes through the odometry quaternion, a ~1e-10 N difference that the fault's
    transient amplifies), and the report measures and draws the estimate."""
    run = s3_estimated
    assert yaml.safe_load((run / "run.yaml").read_text())["fault_source"] == "estimated"
    with BagReader(run / "bag") as bag:
        counts = {t: v.message_count for t, v in bag.topics().items()}
        commands = _first_per_stamp((time_to_ns(m.header.stamp), m.left, m.right)
                                    for _, _, m in bag.decoded(["/usv/thrust_cmd"]))
        graph_estimates = [(time_to_ns(m.header.stamp), [(f.thruster, f.kind, f.effectiveness, f.max_thrust)
                                                         for f in m.faults])
                           for _, _, m in bag.decoded(["/usv/fault_estimate"])]
    assert counts["/fault_estimator/status"] >= int(S3_DURATION / 0.1) - 1
    spec = ScenarioFile.load(run / "params.yaml")
    log = run_core(spec, "rbf_ftc", S3_DURATION, fault_source="estimated")
    core_estimates = [(ns, [(int(f.thruster), int(f.kind), f.effectiveness,
                             f.max_thrust if f.kind is FaultKind.LIMITING else 0.0) for f in state.faults])
                      for ns, state in log.estimates]
    assert graph_estimates == core_estimates and len(core_estimates) >= 2
    stamps = [int(round(t * 1e9)) for t in log.t]
    assert np.max(np.abs(np.array([commands[s] for s in stamps]) - log.command)) <= 1e-8
    graph = evaluate_run(load_run(run))
    core = evaluate_run(core_run_data(log, spec, "rbf_ftc", fault_source="estimated"))
    est_keys = [k for k in graph if k.startswith("est_")]
    assert est_keys and {k: graph[k] for k in est_keys} == {k: core[k] for k in est_keys}
    assert graph["est_isolation_correct"] is True and graph["est_detection_delay_s"] == pytest.approx(0.1)
    assert graph["est_lambda_error_10s"] <= 0.01 and graph["est_false_alarms"] == 0
    out = tmp_path / "report"
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "report.py"), str(run), "--out", str(out)],
                          capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    assert (out / "estimate.png").stat().st_size > 10_000 and "detection delay (s)" in (out / "summary.md").read_text()


def dog_leg(tracking: str = "path", schedule=()) -> ScenarioFile:
    """S4's dog-leg with its turn moved to x = 15 m (a short run passes it) and a vessel section:
    a 60 N healthy thrust maximum, which the turn reaches, and a 0.5 m safety margin."""
    return ScenarioFile.load(REPO / "config" / "s4_dogleg.yaml").with_values({
        "controller.reference.waypoints": [0.0, 0.0, 15.0, 0.0, 130.0, 96.4],
        "controller.reference.tracking": tracking, "fault_injector.schedule": list(schedule),
        "vessel.thrusters.max_thrust": 60.0, "vessel.hull.safety_margin": 0.5})


@pytest.mark.slow
@pytest.mark.parametrize("tracking", ["path", "time"])
def test_the_dog_leg_runs_on_fixed_waypoints_alike_in_the_graph_and_the_core_loop(module_env, tmp_path, tracking):
    """reference.source = waypoints: the graph's controller follows the waypoints as the core
    loop's does (path following, and trajectory tracking on the clock of the node's sim time), the
    report measures the bag against the same polyline (a 20 N cap from x = 10 m, before the turn:
    the plant waits for the injector, so the onset is the core loop's), and the file's vessel
    section reaches every node and the report alike."""
    duration = 50.0
    spec = dog_leg(tracking, schedule=["right limiting 20 x>=10"])
    (tmp_path / "spec").mkdir()
    params = spec.write(tmp_path / "spec" / "s4_dogleg.yaml")
    run = tmp_path / "s4_dogleg-traditional"
    proc = subprocess.run([str(SCRIPT), str(params), "traditional", "--duration", str(duration), "--out", str(run),
                           "--no-metrics"], env=module_env, capture_output=True, text=True, timeout=280)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    graph = evaluate_run(load_run(run))
    core = evaluate_run(core_run_data(run_core(spec, "traditional", duration), spec, "traditional"))
    keys = ("fault_time_s", "rms_ct_before_m", "max_ct_before_m", "rms_ct_before_settled_m", "rms_ct_after_m",
            "max_ct_after_m", "rms_yaw_after_rad", "speed_after_mps", "final_ct_m", "path_length_m",
            "final_progress_m", "max_lag_after_fault_m")
    assert {k: graph[k] for k in keys} == pytest.approx({k: core[k] for k in keys}, abs=1e-6)
    assert graph["path_length_m"] == pytest.approx(15.0 + math.hypot(115.0, 96.4))
    assert graph["final_progress_m"] > 25.0 and 0.3 < graph["speed_after_mps"] < 0.9   # it turned and went on
    assert graph["corridor_half_width_m"] == core["corridor_half_width_m"] == 0.5
    with BagReader(run / "bag") as bag:
        left = [m.left for _, _, m in bag.decoded(["/usv/thrust_cmd"])]
    assert max(left) == pytest.approx(60.0)          # the healthy maximum of the vessel section binds


def test_the_speed_made_good_after_the_fault_is_the_progress_over_the_time():
    """speed_after_mps on a core run of the dog-leg with a 20 N cap placed before its turn."""
    spec = dog_leg(schedule=["right limiting 20 x>=10"])
    run = core_run_data(run_core(spec, "traditional", 50.0), spec, "traditional")
    m = evaluate_run(run)
    t = run.odom[:, 0]
    progress = run.path_errors()[2]
    i = int(np.searchsorted(t, m["fault_time_s"] - 1e-9))
    assert m["speed_after_mps"] == pytest.approx((progress[-1] - progress[i]) / (t[-1] - t[i]))
    assert 0.3 < m["speed_after_mps"] < 0.8 and m["fault_time_s"] > 10.0
    assert evaluate_run(core_run_data(run_core(dog_leg(), "traditional", 20.0), dog_leg(), "traditional"))[
        "speed_after_mps"] is None                                              # no fault, no "after"


def test_the_lag_behind_the_plans_clock_after_the_fault():
    """max_lag_after_fault_m: a vessel capped at 20 N falls behind the clock of time tracking (the
    status's lag, its largest after the fault); path following has no clock, so 0."""
    lags = {}
    for tracking in ("path", "time"):
        spec = dog_leg(tracking, schedule=["right limiting 20 x>=10"])
        lags[tracking] = evaluate_run(core_run_data(run_core(spec, "traditional", 50.0), spec, "traditional"))[
            "max_lag_after_fault_m"]
    assert lags["path"] == 0.0 and lags["time"] > 1.0, lags


def test_a_core_run_of_s5_has_the_plan_requests_goal():
    """A core-loop run keeps no plan.yaml: its goal is the scenario's plan_request (as the graph's plan)."""
    spec = ScenarioFile.load(REPO / "config" / "s5.yaml")
    m = evaluate_run(core_run_data(run_core(spec, "traditional", 5.0), spec, "traditional"))
    request = spec.section("plan_request")
    assert m["goal_xy_m"] == request["goal"] and m["goal_radius_m"] == request["goal_radius"]
    assert m["goal_reached"] is False and m["final_goal_distance_m"] > 100.0
