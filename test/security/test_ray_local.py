"""The campaign runner's local Ray cannot be reached from another network.

The campaign runner starts a local Ray instance when no cluster address is given
(usv_core.campaign.runner.start_ray). Every socket of every process of that instance (the driver,
the GCS, the raylet, its workers and agents) must be on loopback, and from the attack tests'
network namespace (netns.py) every Ray listener must refuse a TCP connection and `ray.init` to
its GCS must fail. The control: a plain `ray.init()` on this host listens on every interface, and
from the namespace its listeners accept the connection - so the test can fail.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

from netns import netns  # noqa: F401 - the module's network namespace fixture
from proc_sockets import descendants, host_sockets, process_name, process_sockets

HERE = Path(__file__).resolve().parent
CONNECT = ("import socket, sys, json\n"
           "out = {}\n"
           "for port in map(int, sys.argv[2:]):\n"
           "    s = socket.socket(); s.settimeout(3)\n"
           "    try:\n"
           "        s.connect((sys.argv[1], port)); out[port] = 'accepted'\n"
           "    except OSError as exc:\n"
           "        out[port] = type(exc).__name__\n"
           "    finally:\n"
           "        s.close()\n"
           "print(json.dumps(out))\n")


def _start(mode: str, tmp_path: Path):
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    proc = subprocess.Popen([sys.executable, str(HERE / "ray_probe.py"), mode], env=env, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=open(tmp_path / f"ray-{mode}.log", "w"), text=True,
                            start_new_session=True)
    line = proc.stdout.readline()
    assert line, (tmp_path / f"ray-{mode}.log").read_text()[-3000:]
    return proc, json.loads(line)


def _stop(proc):
    try:
        proc.stdin.close()
        proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        pass
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)     # whatever of the instance is left
        except ProcessLookupError:
            pass


def _listeners(driver_pid: int) -> list[tuple[str, object]]:
    table = host_sockets()
    return [(process_name(pid), s) for pid in [driver_pid, *descendants(driver_pid)]
            for s in process_sockets(pid, table) if s.proto == "tcp" and s.state == "LISTEN"]


def _from_namespace(netns, ports) -> dict:
    out = subprocess.run(["ip", "netns", "exec", netns.name, sys.executable, "-c", CONNECT, netns.host_addr,
                          *map(str, ports)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return {int(k): v for k, v in json.loads(out.stdout).items()}


def test_the_campaign_runners_local_ray_is_on_loopback_and_refuses_another_network(netns, tmp_path):
    proc, info = _start("campaign", tmp_path)
    try:
        table = host_sockets()
        everything = [(process_name(pid), s) for pid in [info["pid"], *descendants(info["pid"])]
                      for s in process_sockets(pid, table)]
        listeners = _listeners(info["pid"])
        print("local Ray of the campaign runner, listeners: " + "; ".join(f"{n} {s}" for n, s in listeners))
        assert {n for n, _ in listeners} >= {"gcs_server", "raylet"}, listeners
        outside = [f"{n} {s}" for n, s in everything if not s.loopback]
        assert not outside, "sockets of the local Ray off loopback:\n" + "\n".join(outside)
        tried = _from_namespace(netns, sorted({s.port for _, s in listeners}))
        print(f"from the namespace: {tried}")
        assert "accepted" not in tried.values(), tried
        port = int(info["gcs"].rsplit(":", 1)[1])
        join = subprocess.run(["ip", "netns", "exec", netns.name, "timeout", "40", sys.executable, "-c",
                               f"import ray; ray.init(address='{netns.host_addr}:{port}'); print('joined')"],
                              capture_output=True, text=True, timeout=90)
        assert "joined" not in join.stdout and join.returncode != 0, join.stdout + join.stderr[-2000:]
    finally:
        _stop(proc)


def test_a_default_ray_is_reachable_from_another_network_so_the_test_can_fail(netns, tmp_path):
    proc, info = _start("default", tmp_path)
    try:
        listeners = _listeners(info["pid"])
        exposed = sorted({s.port for _, s in listeners if not s.loopback})
        assert exposed, f"a default Ray listened on loopback only: {listeners}"
        tried = _from_namespace(netns, exposed)
        print(f"default Ray, from the namespace: {tried}")
        assert "accepted" in tried.values(), tried
    finally:
        _stop(proc)
