"""The report tool (usv_core.report, scripts/report.py) on small fixture runs written here.

Two synthetic S5-like runs (no ROS graph): a bag per run written with BagWriter from messages
whose metrics are known by construction — the vessel moves along the x axis at 1 m/s beside a
straight planned path, 0.5 m left of it before a fault at t = 30 s and 1.5 m (run "traditional",
which also touches an obstacle once at t = 40 s) or 0.1 m (run "rbf_ftc") after it.
"""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from conftest import REPO
from usv_core.recording.metadata import qos_dict
from usv_core.recording.writer import BagWriter
from usv_core.report import ReportError
from usv_core.report.rundata import load_run
from usv_core.report.summary import write_report
from usv_core.report.table1 import planner_table

T_FAULT = 30.0
T_END = 60.0
GOAL = (59.0, 1.5)


def _stamp(ts, t: float):
    ns = int(round(t * 1e9))
    return ts.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


def _header(ts, t: float, frame: str = "map"):
    return ts.types["std_msgs/msg/Header"](stamp=_stamp(ts, t), frame_id=frame)


def _write(w: BagWriter, topic: str, type_name: str, t: float, msg) -> None:
    w.write(topic, int(round(t * 1e9)) + 1, bytes(w.definitions.typestore.serialize_cdr(msg, type_name)))


def make_run(root, label: str, y_after: float, collide: bool, gaps: bool = False):
    """A run directory like scripts/run_scenario.sh's, with known metrics. `gaps`: no command in the
    bag for t = 20 s (thrust delivered: a message the recorder lost) and t = 21 s (zero thrust
    delivered: the plant's command timeout)."""
    run = root / f"s5-{label}"
    run.mkdir()
    (run / "run.yaml").write_text(yaml.safe_dump({"scenario": "s5fixture", "controller": label}))
    (run / "params.yaml").write_text(yaml.safe_dump({
        "scenario": {"ros__parameters": {"description": "fixture", "settle_time": 0.0}},
        "controller": {"ros__parameters": {"reference": {"source": "path"}}}}))
    (run / "plan.yaml").write_text(yaml.safe_dump({"planner": "kino_rrt_star_smart", "seed": 7, "goal": list(GOAL),
                                                   "goal_radius": 2.0, "path_length_m": 100.0}))
    types = {"/usv/odom": "nav_msgs/msg/Odometry", "/usv/thrust_cmd": "usv_interfaces/msg/ThrusterCommand",
             "/usv/thrust_actual": "usv_interfaces/msg/ThrusterCommand",
             "/usv/disturbance": "geometry_msgs/msg/WrenchStamped", "/usv/fault": "usv_interfaces/msg/FaultStatus",
             "/usv/collision": "usv_interfaces/msg/CollisionStatus",
             "/controller/status": "usv_interfaces/msg/ControllerStatus",
             "/usv/reference_path": "nav_msgs/msg/Path", "/map": "nav_msgs/msg/OccupancyGrid"}
    with BagWriter(run / "bag") as w:
        for topic, type_name in types.items():
            w.add_topic(topic, type_name, [qos_dict(depth=10)])
        ts = w.definitions.typestore
        T = ts.types
        # chart: 120 x 20 m at 1 m, origin (-10, -10); an obstacle block at x in [40, 42), y in [3, 5)
        grid = np.zeros((20, 120), np.int8)
        grid[13:15, 50:52] = 100
        pose0 = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=-10.0, y=-10.0, z=0.0),
                                            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
        info = T["nav_msgs/msg/MapMetaData"](map_load_time=_stamp(ts, 0.0), resolution=1.0, width=120, height=20,
                                             origin=pose0)
        _write(w, "/map", types["/map"], 0.0, T["nav_msgs/msg/OccupancyGrid"](header=_header(ts, 0.0), info=info,
                                                                             data=grid.ravel()))
        poses = [T["geometry_msgs/msg/PoseStamped"](header=_header(ts, float(x)), pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=float(x), y=0.0, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))) for x in range(0, 101, 5)]
        _write(w, "/usv/reference_path", types["/usv/reference_path"], 0.0,
               T["nav_msgs/msg/Path"](header=_header(ts, 0.0), poses=poses))
        fault = T["usv_interfaces/msg/ThrusterFault"](thruster=0, kind=1, effectiveness=0.5, max_thrust=0.0)
        _write(w, "/usv/fault", types["/usv/fault"], 0.0, T[types["/usv/fault"]](header=_header(ts, 0.0), faults=[]))
        cov = np.zeros(36)
        for k in range(int(T_END) + 1):
            t = float(k)
            y = 0.5 if t < T_FAULT else y_after
            if t == T_FAULT:
                _write(w, "/usv/fault", types["/usv/fault"], t, T[types["/usv/fault"]](header=_header(ts, t),
                                                                                    faults=[fault]))
            odom = T["nav_msgs/msg/Odometry"](
                header=_header(ts, t), child_frame_id="base_link",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](x=t, y=y, z=0.0),
                    orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)), covariance=cov),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=T["geometry_msgs/msg/Twist"](
                    linear=T["geometry_msgs/msg/Vector3"](x=1.0, y=0.0, z=0.0),
                    angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)), covariance=cov))
            copies = 3 if k == 0 else 1  # the plant republishes t_0 until the first command
            for _ in range(copies):
                _write(w, "/usv/odom", types["/usv/odom"], t, odom)
            left_real = 40.0 if t < T_FAULT else 20.0
            right_real = 40.0
            if gaps and t == 21.0:
                left_real = right_real = 0.0
            for topic, left, right in (("/usv/thrust_cmd", 40.0, 40.0), ("/usv/thrust_actual", left_real, right_real)):
                if gaps and topic == "/usv/thrust_cmd" and t in (20.0, 21.0):
                    continue
                _write(w, topic, types[topic], t, T[types[topic]](header=_header(ts, t), left=left, right=right))
            wrench = T["geometry_msgs/msg/Wrench"](force=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                                                   torque=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0))
            _write(w, "/usv/disturbance", types["/usv/disturbance"], t,
                   T[types["/usv/disturbance"]](header=_header(ts, t, "base_link"), wrench=wrench))
            hit = collide and t == 40.0
            _write(w, "/usv/collision", types["/usv/collision"], t, T[types["/usv/collision"]](
                header=_header(ts, t), in_collision=hit, clearance=-0.2 if hit else 3.0 - 0.01 * k,
                collision_count=1 if collide and t >= 40.0 else 0))
            _write(w, "/controller/status", types["/controller/status"], t, T[types["/controller/status"]](
                header=_header(ts, t), mode=label, ok=True, message="", solve_time=0.003 if k == 10 else 0.001,
                cost=1.0, cross_track_error=y, heading_error=0.0, nn_residual=0.0, solver_status="ok", fallback=0,
                progress=t, goal_reached=False, commanded_left=40.0, commanded_right=40.0, lag=0.0))
    return run


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    return make_run(root, "traditional", 1.5, collide=True), make_run(root, "rbf_ftc", 0.1, collide=False)


def test_load_run_reads_every_topic_and_keeps_one_sample_per_stamp(runs):
    run = load_run(runs[0])
    assert run.label == "traditional" and run.scenario == "s5fixture"
    assert run.odom.shape == (61, 7)                   # t_0 recorded three times, kept once
    assert np.array_equal(run.odom[:, 0], np.arange(61.0))
    assert run.fault_onset.time == T_FAULT and run.fault_onset.describe() == "left proportional lambda = 0.5"
    assert run.chart.width == 120 and run.chart.is_occupied([(40.5, 3.5)])[0]
    assert run.path_xy.shape == (21, 2) and run.path_t[-1] == 100.0


def test_metrics_of_the_fixture_are_the_constructed_ones(runs, tmp_path):
    report = write_report(list(runs), tmp_path / "report")
    m = json.loads(report.metrics_json.read_text())
    trad, ftc = m["runs"]
    assert trad["fault_time_s"] == T_FAULT and trad["fault_x_m"] == T_FAULT and trad["fault_y_m"] == 1.5
    assert trad["rms_ct_before_m"] == pytest.approx(0.5) and trad["max_ct_before_m"] == pytest.approx(0.5)
    assert trad["rms_ct_after_m"] == pytest.approx(1.5) and ftc["rms_ct_after_m"] == pytest.approx(0.1)
    assert trad["collisions"] == 1 and trad["first_collision_s"] == 40.0 and trad["first_collision_xy_m"] == [40.0, 1.5]
    assert trad["min_clearance_m"] == pytest.approx(-0.2) and ftc["collisions"] == 0
    assert trad["collision_check_from_s"] == 0.0
    assert ftc["min_clearance_m"] == pytest.approx(3.0 - 0.6) and ftc["min_clearance_after_fault_m"] == pytest.approx(2.4)
    # the goal (59, 1.5) with radius 2: the traditional run (y = 1.5) enters it at x = 57; rbf_ftc at
    # y = 0.1 when (59 - x)^2 + 1.4^2 <= 4, i.e. x >= 57.57..., the sample at t = 58
    assert trad["goal_reached"] and trad["time_to_goal_s"] == 57.0 and ftc["time_to_goal_s"] == 58.0
    assert trad["final_goal_distance_m"] == pytest.approx(1.0)
    assert trad["left_corridor"] is False and trad["corridor_half_width_m"] == 2.0
    assert trad["solve_time_p50_ms"] == pytest.approx(1.0) and trad["solve_time_max_ms"] == pytest.approx(3.0)
    assert trad["odometry_samples"] == 61 and trad["odometry_without_command"] == 0 and trad["fallback_steps"] == 0
    assert m["comparison"]["s5fixture"]["rbf_ftc"]["ratio_rms_ct_after_m"] == pytest.approx(0.1 / 1.5)
    assert m["comparison"]["s5fixture"]["rbf_ftc"]["diff_min_clearance_m"] == pytest.approx(2.4 + 0.2)
    md = report.summary_md.read_text()
    assert "| collisions | 1 | 0 |" in md and "| RMS e_ct after (m) | 1.500 | 0.100 |" in md
    assert "identical planned path (same seed, same planner): yes" in md
    assert "**Met**" in md and "collides" in md   # traditional collides, rbf_ftc reaches the goal cleanly
    names = {f.name for f in report.figures["s5fixture"]}
    assert names == {"trajectory.png", "yaw.png", "displacement.png", "speed.png", "thrust.png", "force_moment.png",
                     "mpc_vs_real.png", "tracking.png", "fault_window.png"}
    for f in report.figures["s5fixture"]:
        assert f.stat().st_size > 10_000 and f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"]({f.name})" in md


def test_a_run_leaving_the_corridor_is_reported(tmp_path):
    run = make_run(tmp_path, "traditional", 2.5, collide=False)
    m = json.loads(write_report([run], tmp_path / "r", figures=False).metrics_json.read_text())["runs"][0]
    assert m["left_corridor"] is True and m["first_corridor_exit_s"] == T_FAULT
    assert m["time_outside_corridor_s"] == pytest.approx(T_END - T_FAULT + 1.0)
    assert m["commands"] == int(T_END)  # the command answering the last odometry acts in no period


def test_report_script_writes_the_report_and_refuses_a_non_run(runs, tmp_path):
    out = subprocess.run([sys.executable, str(REPO / "scripts" / "report.py"), str(runs[0]), str(runs[1]),
                          "--out", str(tmp_path / "r"), "--no-figures"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "r" / "summary.md").is_file() and (tmp_path / "r" / "metrics.json").is_file()
    (tmp_path / "empty").mkdir()
    bad = subprocess.run([sys.executable, str(REPO / "scripts" / "report.py"), str(tmp_path / "empty")],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 1 and "no run.yaml" in bad.stderr and str(tmp_path / "empty") in bad.stderr


def test_steps_without_a_recorded_command_are_told_apart(tmp_path):
    run = make_run(tmp_path, "traditional", 1.5, collide=False, gaps=True)
    report = write_report([run], tmp_path / "r", figures=False)
    m = json.loads(report.metrics_json.read_text())["runs"][0]
    assert m["odometry_without_command"] == 2 and m["stamps_without_command_s"] == [20.0, 21.0]
    assert m["commands_missing_from_bag"] == 1 and m["zero_thrust_steps_without_command"] == 1
    assert m["commands"] == int(T_END) - 2
    md = report.summary_md.read_text()
    assert "1 control period(s) with no command in the bag" in md and "1 step(s) without a command" in md


def test_a_run_without_a_bag_is_a_clear_error(runs, tmp_path):
    run = tmp_path / "nobag"
    run.mkdir()
    for name in ("run.yaml", "params.yaml"):
        (run / name).write_text((runs[0] / name).read_text())
    with pytest.raises(ReportError, match="not a rosbag2 bag"):
        load_run(run)


CSV_HEADER = "suite,map,planner,budget_kind,budget,seed,status,solved,kinodynamic,time_s,length_m,cost\n"


def test_table1_from_a_benchmark_csv(tmp_path):
    rows = []
    values = {"rrt_star": (0.1, 500.0, 700.0), "rrt_star_smart": (0.2, 480.0, 650.0),
              "kino_rrt_star": (2.0, 600.0, 800.0), "kino_rrt_star_smart": (0.5, 450.0, 600.0)}
    for budget in (2500, 5000):
        for m in range(2):
            for planner, (t, cost, length) in values.items():
                solved = not (planner == "kino_rrt_star" and m == 1 and budget == 5000)
                scale = 1.0 + 0.1 * m
                rows.append(f"S1,benchmark:{m},{planner},samples,{budget},{m + 1},EXACT,{solved},True,"
                            f"{t * scale},{length * scale if solved else 'nan'},{cost * scale if solved else 'nan'}")
    rows.append("S2,scenario:homer_harbour,kino_rrt_star_smart,samples,2500,1,EXACT,True,True,9,9,9")
    rows.append("S1,benchmark:0,ompl_rrtstar,seconds,1.0,1,Exact solution,True,False,1.0,650.0,490.0")
    csv = tmp_path / "planners.csv"
    csv.write_text(CSV_HEADER + "\n".join(rows) + "\n")
    md = planner_table(csv)
    # 2500: means over both maps (scale 1.0 and 1.1 -> x 1.05)
    assert "| 2500 | Kino-RRT* | 2 (2) | 2.100 | 630.00 | 840.00 | 0.67 | 748.65 | 752.49 |" in md
    assert "| 2500 | proposed (kinodynamic RRT*-smart) | 2 (2) | 0.525 | 472.50 | 630.00 |" in md
    # 5000: Kino-RRT* solved map 0 only; the paired claim uses map 0 alone: 600 vs 800 -> -25 %
    assert "| 5000 | Kino-RRT* | 2 (1) | 2.000 | 600.00 | 800.00 |" in md
    assert "| 5000 | path length vs Kino-RRT* | -25.00 % | 1 | -20.48 % |" in md
    assert "| 2500 | path length vs RRT*-smart | -7.69 % | 2 | +0.59 % |" in md
    assert "| seconds 1.0 | ompl_rrtstar | 1 (1) |" in md
    assert "9.000" not in md  # the S2 row is not part of S1's table
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(ReportError, match="missing column"):
        planner_table(bad)
