"""scripts/run_mission.sh (the main job: S5 for both controllers, then the report) end to end with
a shortened tracking phase, and scripts/lib/graph.sh's teardown when a process fails or the script
is interrupted."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from conftest import MISSION_DURATION, REPO
from usv_core.recording.reader import BagReader


@pytest.mark.slow
def test_mission_plans_tracks_with_both_controllers_records_and_reports(s5_mission):
    """The whole chain with 40 s of tracking per controller (the full mission tracks ~2200 s)."""
    out_dir, out = s5_mission
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    paths = {}
    for controller in ("traditional", "rbf_ftc"):
        run = out_dir / f"s5-{controller}"
        assert f"bag:    {run / 'bag'}" in out.stdout
        assert yaml.safe_load((run / "run.yaml").read_text())["controller"] == controller
        bridge = (run / "logs" / "foxglove_bridge.log").read_text()  # --live: the bridge ran beside
        assert "Foxglove WebSocket server on ws://127.0.0.1:" in bridge and "advertising /tf " in bridge
        assert yaml.safe_load((run / "plan.yaml").read_text())["error_name"] == "SUCCESS"
        with BagReader(run / "bag") as bag:
            topics = bag.topics()
            path = [m for _, _, m in bag.decoded(["/usv/reference_path"])]
            odom = [m for _, _, m in bag.decoded(["/usv/odom"])]
        for t in ("/map", "/usv/odom", "/usv/thrust_cmd", "/usv/thrust_actual", "/usv/collision",
                  "/controller/status", "/usv/fault", "/planner/tree", "/clock", "/tf", "/usv/hull"):
            assert topics[t].message_count >= 1, (controller, t)
        assert topics["/usv/collision"].message_count >= 10 * MISSION_DURATION  # at 10 Hz, checked against the chart
        paths[controller] = np.array([(p.pose.position.x, p.pose.position.y) for p in path[-1].poses])
        first, last = odom[0].pose.pose.position, odom[-1].header.stamp
        assert (first.x, first.y) == (250.0, 150.0) and last.sec == MISSION_DURATION and last.nanosec == 0
    assert np.array_equal(paths["traditional"], paths["rbf_ftc"])  # same seed: the same plan
    assert out.stdout.count("live view: open Foxglove on ws://127.0.0.1:") == 2
    report = out_dir / "report"
    assert f"report: {report / 'summary.md'}" in out.stdout
    m = {r["label"]: r for r in json.loads((report / "metrics.json").read_text())["runs"]}
    for controller in ("traditional", "rbf_ftc"):
        r = m[controller]
        assert r["collisions"] == 0 and r["min_clearance_m"] > 0 and r["fault"] == "none"  # 40 s: fault not reached
        assert r["collision_check_from_s"] == 0.0  # the plant had the chart before the first step
        assert r["goal_reached"] is False and r["odometry_without_command"] == 0
        assert r["max_ct_before_m"] < 1.0  # starts on the path, at rest
    assert "identical planned path (same seed, same planner): yes" in (report / "summary.md").read_text()
    assert (report / "trajectory.png").stat().st_size > 10_000


def test_refuses_an_existing_mission_directory(ros_env, tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "x").write_text("keep me")
    out = subprocess.run([str(REPO / "scripts" / "run_mission.sh"), "--out", str(tmp_path / "run")],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "refusing to overwrite" in out.stderr
    assert (tmp_path / "run" / "x").read_text() == "keep me"


def test_mission_refuses_bad_arguments(ros_env, tmp_path):
    for args, message in ((["--duration", "-3"], "--duration must be a positive number"),
                          (["--controllers", "pid"], "--controllers takes traditional, ftc, rbf, rbf_ftc")):
        out = subprocess.run([str(REPO / "scripts" / "run_mission.sh"), *args, "--out", str(tmp_path / "m")],
                             env=ros_env, capture_output=True, text=True, timeout=60)
        assert out.returncode == 2 and message in out.stderr, out.stderr
    assert not (tmp_path / "m").exists()


def _processes_mentioning(text: str) -> list[int]:
    """PIDs of live processes whose command line contains `text`."""
    pids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    if text.encode() in f.read():
                        pids.append(int(entry))
            except OSError:
                pass
    return pids


@pytest.mark.slow
def test_sigterm_to_the_mission_tears_the_running_graph_down(ros_env, tmp_path):
    out_dir = tmp_path / "mission"
    proc = subprocess.Popen([str(REPO / "scripts" / "run_mission.sh"), "--out", str(out_dir)], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    controller_log = out_dir / "s5-traditional" / "logs" / "loop.log"   # the lock-step loop's process
    deadline = time.monotonic() + 150
    while time.monotonic() < deadline and proc.poll() is None:
        if controller_log.is_file() and "tracking a" in controller_log.read_text():
            break  # the whole graph is up and tracking
        time.sleep(0.2)  # polling another process's log file, not waiting for ROS messages
    assert proc.poll() is None, proc.communicate()
    assert _processes_mentioning(str(out_dir)), "no process of the run found"
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=90) == 143
    assert _processes_mentioning(str(out_dir)) == []
    assert not (out_dir / "s5-rbf_ftc").exists() and not (out_dir / "report").exists()


def _graph_script(tmp_path, body: str):
    script = tmp_path / "graph_test.sh"
    script.write_text(f"""#!/usr/bin/env bash
set -euo pipefail
GRAPH_PROG=graph_test
GRAPH_STOP_TIMEOUT=2  # `sleep` ignores SIGINT in a background job: exercise the SIGTERM escalation
source {REPO}/scripts/lib/graph.sh
graph_setup {tmp_path}/run
{body}
""")
    script.chmod(0o755)
    return script


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
        return True
    except ProcessLookupError:
        return False


def test_a_failing_process_tears_the_graph_down(ros_env, tmp_path):
    script = _graph_script(tmp_path, """
graph_start_cmd sleeper bash -c 'echo $$ > "$GRAPH_RUN/sleeper.pid"; exec sleep 120'
graph_start_cmd crasher bash -c 'sleep 1; echo boom; exit 3'
graph_wait_exit sleeper 60
echo unreachable
""")
    out = subprocess.run([str(script)], env=ros_env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 1
    assert "crasher exited (code 3)" in out.stderr and "boom" in out.stderr
    assert "unreachable" not in out.stdout
    assert "sleeper ignored SIGINT for 2 s; SIGTERM" in out.stderr
    assert not _alive(int((tmp_path / "run" / "sleeper.pid").read_text()))


def test_sigint_to_the_script_stops_every_process(ros_env, tmp_path):
    script = _graph_script(tmp_path, """
graph_start_cmd sleeper bash -c 'echo $$ > "$GRAPH_RUN/sleeper.pid"; exec sleep 120'
echo started
graph_wait_exit sleeper 120
""")
    # As from a terminal: SIGINT at its default. A test runner started in the background of a
    # non-interactive shell (`nohup ... &`) hands its children SIGINT *ignored*, and bash cannot
    # trap a signal that was ignored on entry (POSIX), so the script would never see the Ctrl-C.
    reset_sigint = "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); os.execv(sys.argv[1], sys.argv[1:])"
    proc = subprocess.Popen([sys.executable, "-c", reset_sigint, str(script)], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    assert proc.stdout.readline().strip() == "started"
    pid_file = tmp_path / "run" / "sleeper.pid"
    deadline = time.monotonic() + 30
    while not pid_file.exists() and time.monotonic() < deadline:
        time.sleep(0.05)  # waiting for an external process's file, not for ROS messages
    proc.send_signal(signal.SIGINT)
    try:
        code = proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # the script and its sleeper
        _, err = proc.communicate()
        pytest.fail(f"the script ignored SIGINT for 60 s; its stderr:\n{err}")
    assert code == 130
    assert not _alive(int(pid_file.read_text()))
