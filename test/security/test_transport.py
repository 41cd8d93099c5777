"""The transport profiles and the exposure check every node runs at start (usv_common.transport,
usv_common.node_main)."""
from __future__ import annotations

import os
import subprocess
import time

import pytest

from conftest import REPO
from proc_sockets import classify, process_sockets
from usv_common import transport

LOOPBACK = str(transport.profile_path("loopback"))
NETWORK = str(transport.profile_path("network"))


def _profile(tmp_path, transports: str, users: str, builtin="false") -> str:
    path = tmp_path / "profile.xml"
    path.write_text(f"""<?xml version="1.0"?>
<dds><profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>{transports}</transport_descriptors>
  <participant profile_name="p" is_default_profile="true"><rtps>
    <userTransports>{users}</userTransports><useBuiltinTransports>{builtin}</useBuiltinTransports>
  </rtps></participant></profiles></dds>""")
    return str(path)


def test_transport_the_shipped_profiles():
    assert transport.exposure({transport.PROFILE_ENV: LOOPBACK}) is None
    warning = transport.exposure({transport.PROFILE_ENV: NETWORK})
    assert warning.startswith(f"Fast DDS profile {NETWORK}: UDPv4 on every interface (")
    for name, address in transport.interface_addresses():
        if ":" not in address:                     # UDPv4: the IPv4 addresses are named
            assert f"{name} {address}" in warning


@pytest.mark.parametrize("env, expected", [
    ({}, "no Fast DDS profile: the builtin UDPv4 transport listens on every interface"),
    ({transport.PROFILE_ENV: "/no/such/profile.xml"}, "unreadable"),
    ({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp", transport.PROFILE_ENV: LOOPBACK},
     "RMW rmw_cyclonedds_cpp: the shipped Fast DDS profiles do not apply"),
], ids=["no-profile", "unreadable", "other-rmw"])
def test_transport_exposure_without_the_loopback_profile(env, expected):
    assert expected in transport.exposure(env)


def test_transport_exposure_reads_the_profile(tmp_path):
    udp = "<transport_descriptor><transport_id>u</transport_id><type>UDPv4</type>{}</transport_descriptor>"
    shm = "<transport_descriptor><transport_id>s</transport_id><type>SHM</type></transport_descriptor>"
    users = "<transport_id>u</transport_id><transport_id>s</transport_id>"
    lan = udp.format("<interfaceWhiteList><address>127.0.0.1</address><address>192.0.2.7</address></interfaceWhiteList>")
    assert transport.exposure({transport.PROFILE_ENV: _profile(tmp_path, lan + shm, users)}).endswith(
        "UDPv4 on 192.0.2.7")
    lo = udp.format("<interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>")
    assert transport.exposure({transport.PROFILE_ENV: _profile(tmp_path, lo + shm, users)}) is None
    assert "builtin transports on" in transport.exposure(
        {transport.PROFILE_ENV: _profile(tmp_path, lo + shm, users, builtin="true")})
    assert "every interface" in transport.exposure({transport.PROFILE_ENV: _profile(tmp_path, udp.format("") + shm, users)})


def test_transport_select_profile_keeps_a_profile_and_defaults_to_loopback():
    env = {}
    assert transport.select_profile(env) == LOOPBACK == env[transport.PROFILE_ENV]
    env = {transport.TRANSPORT_ENV: "network"}
    assert transport.select_profile(env) == NETWORK
    env = {transport.PROFILE_ENV: "/my/own.xml", transport.TRANSPORT_ENV: "network"}
    assert transport.select_profile(env) == "/my/own.xml"
    with pytest.raises(ValueError, match=r"USV_TRANSPORT must be one of \['loopback', 'network'\], got 'wifi'"):
        transport.select_profile({transport.TRANSPORT_ENV: "wifi"})


def _bare_env(ros_env, **extra):
    env = {k: v for k, v in ros_env.items() if k not in (transport.PROFILE_ENV, transport.TRANSPORT_ENV)}
    env.update(extra)
    return env


def _run_until(args, env, log, text, timeout=30.0):
    """Start `ros2 run ARGS`, wait until its log holds `text` (or it exits); stop it; return
    (the log, its sockets while it ran)."""
    proc = subprocess.Popen(["ros2", "run", *args], env=env, stdout=open(log, "w"), stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + timeout
        while text not in log.read_text() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        sockets = process_sockets(proc.pid)
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    return log.read_text(), sockets


def test_transport_a_node_started_without_a_profile_takes_the_loopback_one(ros_env, domain_id, tmp_path):
    """`ros2 run` with no Fast DDS profile in the environment (no env.sh): the node still listens
    on loopback only - its other sockets are the output-only send sockets - and warns of nothing."""
    text, sockets = _run_until(["usv_sim_pkg", "plant_simulator"], _bare_env(ros_env), tmp_path / "plant.log",
                               "plant: control_period")
    kinds = {str(s): classify(s, domain_id) for s in sockets}
    print(kinds)
    assert "loopback" in kinds.values() and set(kinds.values()) <= {"loopback", "output-only"}, kinds
    assert "reachable from other hosts" not in text


def test_transport_the_network_opt_in_warns_naming_the_interfaces(ros_env, tmp_path):
    text, _ = _run_until(["usv_sim_pkg", "fault_injector"], _bare_env(ros_env, USV_TRANSPORT="network"),
                         tmp_path / "injector.log", "reachable from other hosts")
    assert f"reachable from other hosts - Fast DDS profile {NETWORK}: UDPv4 on every interface (" in text, text
    for name, address in transport.interface_addresses():
        if ":" not in address:
            assert f"{name} {address}" in text


def test_transport_a_bad_transport_choice_refuses_the_start(ros_env):
    out = subprocess.run(["ros2", "run", "usv_sim_pkg", "fault_injector"], env=_bare_env(ros_env, USV_TRANSPORT="wifi"),
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 1
    assert "[FATAL] [fault_injector]: refusing to start: USV_TRANSPORT must be one of" in out.stderr


def test_transport_env_sh_selects_the_loopback_profile_unless_the_network_is_asked_for():
    def profile(transport_choice):
        env = {k: v for k, v in os.environ.items() if k not in (transport.PROFILE_ENV, transport.TRANSPORT_ENV)}
        if transport_choice is not None:
            env[transport.TRANSPORT_ENV] = transport_choice
        out = subprocess.run(["bash", "-c", f"source {REPO / 'scripts' / 'env.sh'} && echo \"${transport.PROFILE_ENV}\""],
                             env=env, capture_output=True, text=True, timeout=60)
        return out.returncode, out.stdout.strip(), out.stderr
    code, path, _ = profile(None)
    assert code == 0 and transport.exposure({transport.PROFILE_ENV: path}) is None, path
    code, path, err = profile("network")
    assert code == 0 and "every interface" in transport.exposure({transport.PROFILE_ENV: path}), path
    assert "USV_TRANSPORT=network" in err       # the opt-in says what it does
    code, _, err = profile("wifi")
    assert code != 0 and "USV_TRANSPORT must be loopback or network, got 'wifi'" in err
