"""scripts/run_scenario.sh end to end (short S3): ros2 run processes, lock-step, the bag, metrics."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO
from usv_core.recording.reader import BagReader


@pytest.mark.slow
def test_short_s3_run_records_the_whole_lockstep_run_and_reports_metrics(ros_env, tmp_path):
    run = tmp_path / "s3-short"
    proc = subprocess.run([str(REPO / "scripts" / "run_scenario.sh"), "s3", "rbf_ftc", "--duration", "12",
                           "--out", str(run)], env=ros_env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "rbf_ftc" in proc.stdout and "RMS ct<" in proc.stdout  # the metrics table was printed
    for name in ("recorder", "loop"):   # the lock-step loop's nodes in one process
        assert (run / "logs" / f"{name}.log").is_file()
    odom, cmds, status = [], [], []
    with BagReader(run / "bag") as bag:
        for topic, _, msg in bag.decoded(["/usv/odom", "/usv/thrust_cmd", "/controller/status"]):
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            {"/usv/odom": odom, "/usv/thrust_cmd": cmds, "/controller/status": status}[topic].append((stamp, msg))
    stamps = sorted({s for s, _ in odom})
    # the bag holds the run from t = 0 to 12 s, one control period apart, each step answered once
    assert stamps[0] == 0 and stamps[-1] == 12 * 10**9
    assert np.all(np.diff(stamps) == 100_000_000)
    assert sorted({s for s, _ in cmds}) == stamps
    answers = [m for s, m in status if s in set(stamps)]
    assert all(m.ok for m in answers) and all(m.mode == "rbf_ftc" for _, m in status)
    # besides the answers only the watchdog's "no odometry" after the run's end (the plant has left,
    # the controller is stopped a moment later; on a loaded machine that moment can pass 1 s)
    late = [(s, m) for s, m in status if s not in set(stamps)]
    assert all(s >= stamps[-1] and "no odometry" in m.message for s, m in late), late
    first = min(odom, key=lambda o: o[0])[1]
    assert (first.pose.pose.position.x, first.pose.pose.position.y) == (0.0, 5.0)  # S3's start
    out = tmp_path / "m.json"
    subprocess.run([sys.executable, str(REPO / "scripts" / "scenario_metrics.py"), str(run), "--json", str(out)],
                   env=ros_env, check=True, capture_output=True, timeout=120)
    m = json.loads(out.read_text())[0]
    assert m["controller"] == "rbf_ftc" and m["fault_time_s"] is None  # x = 75 m is not reached in 12 s
    assert m["max_ct_before_m"] == pytest.approx(5.0, abs=0.01) and m["final_ct_m"] < 5.0


def _by_stamp(bag_dir, topics):
    """topic -> {header stamp ns: the message's fields that the run decides} (the last per stamp)."""
    fields = {
        "/usv/odom": lambda m: (m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.orientation.z,
                                m.pose.pose.orientation.w, m.twist.twist.linear.x, m.twist.twist.linear.y,
                                m.twist.twist.angular.z),
        "/usv/thrust_cmd": lambda m: (m.left, m.right),
        "/usv/thrust_actual": lambda m: (m.left, m.right),
        "/controller/prediction": lambda m: tuple((p.pose.position.x, p.pose.position.y) for p in m.poses),
        "/usv/fault": lambda m: tuple((f.thruster, f.kind, f.effectiveness) for f in m.faults),
    }
    out = {t: {} for t in topics}
    with BagReader(bag_dir) as bag:
        for topic, _, msg in bag.decoded(topics):
            out[topic][msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = fields[topic](msg)
    return out


@pytest.mark.slow
def test_the_loop_in_one_process_runs_exactly_as_in_separate_processes(ros_env, tmp_path):
    """The container changes where the loop's nodes run, not what they compute: S3 through its
    fault (x >= 75 m, t ~ 93 s), both layouts, equal at every stamp."""
    topics = ["/usv/odom", "/usv/thrust_cmd", "/usv/thrust_actual", "/controller/prediction", "/usv/fault"]
    runs = {}
    for layout, extra in (("one", []), ("separate", ["--separate-processes"])):
        run = tmp_path / layout
        proc = subprocess.run([str(REPO / "scripts" / "run_scenario.sh"), "s3", "rbf_ftc", "--duration", "100",
                               "--out", str(run), "--no-metrics", *extra], env=ros_env, capture_output=True,
                              text=True, timeout=240)
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
        runs[layout] = _by_stamp(run / "bag", topics)
    assert sorted((tmp_path / "one" / "logs").iterdir()) == [tmp_path / "one" / "logs" / "loop.log",
                                                             tmp_path / "one" / "logs" / "recorder.log"]
    one, separate = runs["one"], runs["separate"]
    assert len(one["/usv/odom"]) == 1001 and len(one["/usv/thrust_actual"]) == 1000
    assert any(f for f in one["/usv/fault"].values())  # the fault fired in the run
    for topic in topics:
        assert one[topic] == separate[topic], topic


def _pids_with(*parts: str) -> list[int]:
    """PIDs of live processes whose command line contains every one of `parts`."""
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                cmdline = Path(f"/proc/{entry}/cmdline").read_bytes()
            except OSError:
                continue
            if all(p.encode() in cmdline for p in parts):
                found.append(int(entry))
    return found


@pytest.mark.slow
def test_a_killed_loop_process_fails_the_run_and_the_bag_keeps_the_run_up_to_it(ros_env, tmp_path):
    """kill -9 of the container (plant, controller and injector at once): the script fails naming
    it, tears the graph down, and the recorder closes a bag that holds the run up to the kill."""
    run = tmp_path / "killed"
    proc = subprocess.Popen([str(REPO / "scripts" / "run_scenario.sh"), "s3", "traditional", "--duration", "5000",
                             "--out", str(run), "--no-metrics"], env=ros_env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        log = run / "logs" / "loop.log"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (log.is_file() and "answering odometry" in log.read_text()):
            assert proc.poll() is None, proc.communicate()[0][-2000:]
            time.sleep(0.2)  # polling another process's log file, not waiting for ROS messages
        time.sleep(1.0)   # some hundred steps
        (pid,) = _pids_with("usv_common/container", str(run))
        os.kill(pid, signal.SIGKILL)
        out = proc.communicate(timeout=120)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1 and "loop exited with code 137" in out, out[-2000:]
    assert _pids_with(str(run)) == []
    assert "bag closed" in (run / "logs" / "recorder.log").read_text()
    with BagReader(run / "bag") as bag:
        odom = sorted({msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                       for _, _, msg in bag.decoded(["/usv/odom"])})
        cmds = {msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                for _, _, msg in bag.decoded(["/usv/thrust_cmd"])}
    assert odom[0] == 0 and odom[-1] >= 10 * 10**9 and np.all(np.diff(odom) == 100_000_000)
    # every step up to the kill has its command (the last odometry may have been unanswered)
    assert set(odom[:-1]) <= cmds
