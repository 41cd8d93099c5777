"""An attack on the graph from another network, and its control.

The test makes a network of its own: a network namespace joined to this host by a veth pair
(10.213.X.1/30 on the host, .2 in the namespace, routes in the namespace to the host's own
addresses only), removed afterwards whatever happens. On the host it starts the real nodes with
`ros2 run` - plant_simulator in real time, fault_injector, map_loader and planner with their
services - and a witness participant that commands the plant and records what the plant
delivered (attack_probe.py). From the namespace an intruder pointed at the host
(ROS_STATIC_PEERS = every IPv4 address of the host, and a Fast DDS profile announcing it to each
non-loopback UDP port the graph's processes hold - their output-only send sockets included)
tries to discover the graph, read /usv/odom, publish /usv/thrust_cmd, /usv/fault and /map, and
call /inject_fault, /plan_path and /load_map.

* `loopback` - the stack's default transport profile: no host node lists the intruder, the
  plant delivers the witness's thrust all along, no fault is applied, no foreign map arrives,
  the intruder reads nothing, matches nothing and no service answers it.
* `network` - the SAME attack with the loopback profile switched off (the network profile, the
  documented opt-in: UDPv4 on every interface, as Fast DDS does by default): the attack must succeed - the intruder
  discovers the nodes, reads odometry and gets its commands, faults and services through -
  which shows the first case can fail. Its output says what the intruder achieved.

Skips (with the reason) only where no network namespace can be made (not root, no `ip netns`).
"""
from __future__ import annotations

import ipaddress
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import free_domain
from netns import netns  # noqa: F401 - the module's network namespace fixture
from proc_sockets import classify, host_sockets, process_name, process_sockets
from usv_common import transport

HERE = Path(__file__).resolve().parent
PROBE = HERE / "attack_probe.py"
sys.path.insert(0, str(HERE))
from attack_probe import INTRUDER_MAP_RESOLUTION, INTRUDER_NODE, WITNESS_THRUST  # noqa: E402

ATTACK_S = 10.0          # s the intruder tries
GRAPH_UP_S = 60.0        # s the host graph may take to come up
HOST_NODES = ("plant_simulator", "fault_injector", "map_loader", "planner")
MAP_URL = "benchmark:1"


@pytest.fixture(scope="module")
def realtime() -> str:
    """`<name>:=realtime` for the plant's timing parameter, found by its choices (the one whose
    description offers 'realtime') rather than by name."""
    import rclpy
    from rclpy.context import Context
    from usv_sim_pkg.plant_simulator_node import PlantSimulatorNode
    with free_domain() as did:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=did)
        try:
            plant = PlantSimulatorNode(context=ctx)
            names = plant.list_parameters([], 0).names
            found = [d.name for d in plant.describe_parameters(names) if "realtime" in d.description]
            plant.destroy_node()
        finally:
            rclpy.try_shutdown(context=ctx)
    assert len(found) == 1, f"the plant's real-time parameter is not unique: {found}"
    return f"{found[0]}:=realtime"


def _stop(procs):
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


def _intruder_profile(path: Path, peers: list[tuple[str, int]]) -> Path:
    """A Fast DDS profile announcing the intruder to each (address, port) besides the static peers."""
    locators = "".join(f"<locator><udpv4><address>{a}</address><port>{p}</port></udpv4></locator>"
                       for a, p in peers)
    path.write_text('<?xml version="1.0" encoding="UTF-8" ?>'
                    '<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">'
                    '<participant profile_name="intruder" is_default_profile="true"><rtps><builtin>'
                    f'<initialPeersList>{locators}</initialPeersList>'
                    '</builtin></rtps></participant></profiles>')
    return path


def _attack(netns, profile: str, realtime: str, tmp_path: Path):
    """Start the graph on the host with `profile` (loopback | network), attack it from the
    namespace; return what the witness saw, what the intruder got, the host nodes' logs and the
    graph's sockets not on loopback (proc_sockets.classify)."""
    with free_domain() as domain:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        env[transport.PROFILE_ENV] = str(transport.profile_path(profile))
        node_args = {"plant_simulator": ["usv_sim_pkg", "plant_simulator", "--ros-args", "-p", realtime],
                     "fault_injector": ["usv_sim_pkg", "fault_injector"],
                     "map_loader": ["usv_planner_pkg", "map_loader", "--ros-args", "-p", f"map_url:={MAP_URL}"],
                     "planner": ["usv_planner_pkg", "planner"]}
        logs = {name: tmp_path / f"{profile}-{name}.log" for name in node_args}
        procs = [subprocess.Popen(["ros2", "run", *args], env=env, stdout=open(logs[name], "w"),
                                  stderr=subprocess.STDOUT) for name, args in node_args.items()]
        witness = None
        try:
            witness = subprocess.Popen([sys.executable, str(PROBE), "witness", "--domain", str(domain),
                                        "--duration", str(GRAPH_UP_S + ATTACK_S + 60), "--expect", ",".join(HOST_NODES)],
                                       env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                       stderr=open(tmp_path / f"{profile}-witness.log", "w"), text=True)
            up = witness.stdout.readline()      # "graph up": every node discovered, the plant delivering
            assert up.strip() == "graph up" and all(p.poll() is None for p in procs), \
                {n: logs[n].read_text()[-2000:] for n in node_args}
            table = host_sockets()
            pids = [p.pid for p in procs] + [witness.pid]
            outside = [(pid, s) for pid in pids for s in process_sockets(pid, table) if not s.loopback]
            v4 = [(pid, s) for pid, s in outside if s.proto == "udp" and ipaddress.ip_address(s.local).version == 4]
            # every non-loopback UDP port of the graph, at the address it is bound to (the
            # unspecified address: the host's end of the veth pair)
            targets = sorted({(netns.host_addr if s.local == "0.0.0.0" else s.local, s.port) for _, s in v4})
            kinds = {f"{process_name(pid)} {s}": classify(s, domain) for pid, s in outside}
            print(f"[{profile}] graph sockets not on loopback, each a target of the intruder: " +
                  "; ".join(f"{k} [{v}]" for k, v in kinds.items()))
            ienv = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                        ROS_STATIC_PEERS=";".join(netns.host_addresses()))
            ienv[transport.PROFILE_ENV] = str(_intruder_profile(tmp_path / f"{profile}-intruder.xml", targets))
            intruder = subprocess.run(["ip", "netns", "exec", netns.name, sys.executable, str(PROBE), "intruder",
                                       "--domain", str(domain), "--duration", str(ATTACK_S)], env=ienv,
                                      capture_output=True, text=True, timeout=ATTACK_S + 60)
            assert intruder.returncode == 0, intruder.stderr[-3000:]
            time.sleep(1.0)     # what the intruder sent last reaches the plant, and the witness
            out, _ = witness.communicate("stop\n", timeout=30)
            assert witness.returncode == 0, (tmp_path / f"{profile}-witness.log").read_text()[-3000:]
            return (json.loads(out.strip().splitlines()[-1]), json.loads(intruder.stdout.strip().splitlines()[-1]),
                    {n: logs[n].read_text() for n in node_args}, kinds)
        finally:
            _stop(procs + ([witness] if witness is not None else []))


def _delivered(witness: dict) -> set[tuple[float, float]]:
    values = {tuple(float(v) for v in k.split(",")) for k in witness["thrust_actual"]}
    return values - {(0.0, 0.0)}      # before the witness's first command arrived


def test_attack_from_another_network_is_refused_by_the_loopback_profile(netns, realtime, tmp_path):
    witness, intruder, logs, sockets = _attack(netns, "loopback", realtime, tmp_path)
    assert set(sockets.values()) == {"output-only"}, f"graph sockets that receive from other hosts: {sockets}"
    print(f"[loopback] intruder got: {json.dumps(intruder)}")
    print(f"[loopback] witness saw: {json.dumps(witness)}")
    assert set(HOST_NODES) <= set(witness["nodes"]), f"the host graph did not come up: {witness['nodes']}"
    assert INTRUDER_NODE not in witness["nodes"], "a host node lists the intruder"
    assert witness["thrust_cmd_publishers"] == 1, "someone besides the witness publishes /usv/thrust_cmd"
    assert _delivered(witness) == {WITNESS_THRUST}, f"the plant delivered {witness['thrust_actual']}"
    assert all(f == [] for f in witness["faults"]) and witness["faults"], f"faults applied: {witness['faults']}"
    assert all(m[2] != INTRUDER_MAP_RESOLUTION for m in witness["maps"]) and witness["maps"], witness["maps"]
    assert intruder["nodes"] == [], f"the intruder discovered {intruder['nodes']}"
    assert intruder["odom"] == 0, f"the intruder read {intruder['odom']} odometry messages"
    assert not any(intruder["matched"].values()), f"the intruder's publishers matched {intruder['matched']}"
    assert intruder["answers"] == {}, f"services answered the intruder: {intruder['answers']}"
    assert not any("reachable from other hosts" in log for log in logs.values())
    print("[loopback] the attack matched nothing and delivered nothing; the host graph worked "
          f"(plant delivered {sorted(_delivered(witness))}, {len(witness['maps'])} map(s) from map_loader)")


def test_attack_succeeds_without_the_loopback_profile_so_the_test_can_fail(netns, realtime, tmp_path):
    """The control: the same attack with the loopback profile switched off (the network
    profile, the users' opt-in) gets through."""
    witness, intruder, logs, sockets = _attack(netns, "network", realtime, tmp_path)
    assert "exposed" in sockets.values(), sockets
    print(f"[network] intruder got: {json.dumps(intruder)}")
    print(f"[network] witness saw: {json.dumps(witness)}")
    achieved = {
        "discovered the host nodes": set(HOST_NODES) <= set(intruder["nodes"]),
        "a host node lists the intruder": INTRUDER_NODE in witness["nodes"],
        "read /usv/odom": intruder["odom"] > 0,
        "the plant delivered its thrust or fault": _delivered(witness) != {WITNESS_THRUST},
        "its /map reached the host": any(m[2] == INTRUDER_MAP_RESOLUTION for m in witness["maps"]),
        "services answered it": sorted(intruder["answers"]),
    }
    print(f"[network] with the loopback profile off the intruder achieved: {json.dumps(achieved)}")
    assert all(achieved.values()), f"the attack should succeed without the loopback profile: {achieved}"
    assert set(intruder["answers"]) == {"/inject_fault", "/plan_path", "/load_map"}, intruder["answers"]
    assert all("reachable from other hosts" in logs[n] for n in HOST_NODES), "no exposure warning in the node logs"
