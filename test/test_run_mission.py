"""scripts/run_mission.sh (the plant + recorder demo) end to end, and scripts/lib/graph.sh's
teardown when a process fails or the script is interrupted."""
from __future__ import annotations

import os
import signal
import subprocess
import time

from conftest import REPO
from usv_core.recording.reader import BagReader


def test_demo_runs_records_and_reports_the_bag(ros_env, tmp_path):
    run = tmp_path / "demo"
    out = subprocess.run([str(REPO / "scripts" / "run_mission.sh"), "--duration", "12", "--out", str(run)],
                         env=ros_env, capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stdout + out.stderr
    assert f"bag: {run / 'bag'}" in out.stdout
    with BagReader(run / "bag") as bag:
        topics = bag.topics()
        faults = [m for _, _, m in bag.decoded(["/usv/fault"])]
        odom = [m for _, _, m in bag.decoded(["/usv/odom"])]
    for t in ("/usv/odom", "/usv/thrust_cmd", "/usv/thrust_actual", "/usv/disturbance", "/clock"):
        assert topics[t].message_count >= 120, t  # 12 s at 10 Hz, from the first step on
    last = odom[-1].header.stamp
    assert last.sec == 12 and last.nanosec == 0
    assert faults[0].faults == []  # healthy until the scheduled fault (t >= 30 s, beyond this run)
    assert (run / "logs" / "plant.log").is_file() and (run / "params.yaml").is_file()


def test_refuses_an_existing_run_directory(ros_env, tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "x").write_text("keep me")
    out = subprocess.run([str(REPO / "scripts" / "run_mission.sh"), "--out", str(tmp_path / "run")],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "refusing to overwrite" in out.stderr
    assert (tmp_path / "run" / "x").read_text() == "keep me"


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
    proc = subprocess.Popen([str(script)], env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "started"
    pid_file = tmp_path / "run" / "sleeper.pid"
    deadline = time.monotonic() + 30
    while not pid_file.exists() and time.monotonic() < deadline:
        time.sleep(0.05)  # waiting for an external process's file, not for ROS messages
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=60) == 130
    assert not _alive(int(pid_file.read_text()))
