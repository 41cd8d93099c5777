"""Socket audit of a real run: `scripts/run_scenario.sh s3 traditional --duration 20`, as a user
starts it (it takes its own ROS_DOMAIN_ID). While it runs, every socket of every process below
the script is read from /proc/net/{udp,tcp}{,6} (inodes mapped through /proc/<pid>/fd). Each
must be on loopback, or not receiving (TCP neither listening nor connected), or one of Fast DDS's
output-only send sockets (UDP, ephemeral port, never read; test_attack.py announces an intruder
to each of them and nothing answers). (domain_coordinator's lock on the run's domain id, a TCP
socket bound to 0.0.0.0 and never listening, is in no /proc/net table: it cannot receive.)
"""
from __future__ import annotations

import collections
import os
import subprocess
import time

import yaml

from conftest import REPO
from proc_sockets import classify, descendants, host_sockets, process_name, process_sockets

SCRIPT = REPO / "scripts" / "run_scenario.sh"
GRAPH = {"recorder", "container"}  # the lock-step loop's three nodes share the container's process


def test_socket_audit_of_a_scenario_run(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}      # the script takes its own
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    run = tmp_path / "run"
    proc = subprocess.Popen([str(SCRIPT), "s3", "traditional", "--duration", "20", "--out", str(run), "--no-metrics"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    seen: dict[tuple[str, str], object] = {}
    deadline = time.monotonic() + 240
    while proc.poll() is None and time.monotonic() < deadline:
        table = host_sockets()
        for pid in descendants(proc.pid):
            for sock in process_sockets(pid, table):
                seen[(process_name(pid), str(sock))] = sock
        time.sleep(0.25)
    output = proc.communicate(timeout=60)[0]
    assert proc.returncode == 0, output[-3000:]
    domain = yaml.safe_load((run / "run.yaml").read_text())["ros_domain_id"]
    kinds = {key: classify(sock, domain) for key, sock in seen.items()}
    by_process = collections.defaultdict(collections.Counter)
    for (name, _), kind in kinds.items():
        by_process[name][kind] += 1
    print(f"socket audit of s3 traditional, 20 s, domain {domain}:")
    for name, counts in sorted(by_process.items()):
        print(f"  {name:24s} " + ", ".join(f"{k} {n}" for k, n in sorted(counts.items())))
    for (name, sock), kind in sorted(kinds.items()):
        if kind != "loopback":
            print(f"    {name}: {sock} [{kind}]")
    assert GRAPH <= set(by_process), f"the audit missed the graph's nodes: {sorted(by_process)}"
    exposed = [f"{name}: {sock}" for (name, sock), kind in kinds.items() if kind == "exposed"]
    assert not exposed, "sockets that receive from other hosts:\n" + "\n".join(exposed)
