"""Which networks the DDS graph is reachable from.

The stack ships two Fast DDS profiles (share/usv_common/dds/): `loopback` (the default: UDPv4 on
127.0.0.1 plus shared memory, builtin transports off) and `network` (UDPv4 on every interface, an
explicit opt-in). `select_profile` puts one in the environment before a participant is created;
`exposure` reads the profile in force and names the interfaces other hosts could reach the
graph through. No rclpy here: scripts call this before they import it. docs/security.md.
"""
from __future__ import annotations

import fcntl
import ipaddress
import os
import socket
import struct
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import MutableMapping

#: Fast DDS 2.x (Jazzy) reads its XML profiles from this file.
PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
#: loopback (default) | network: which shipped profile a process gets when PROFILE_ENV is unset.
TRANSPORT_ENV = "USV_TRANSPORT"
PROFILES = {"loopback": "fastdds_loopback.xml", "network": "fastdds_network.xml"}
FASTDDS_RMWS = ("rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")
_SOCKET_TRANSPORTS = ("UDPv4", "UDPv6", "TCPv4", "TCPv6")
_SIOCGIFADDR = 0x8915


def profile_path(name: str) -> Path:
    """The shipped profile `name` (loopback | network); ValueError naming the choices."""
    if name not in PROFILES:
        raise ValueError(f"{TRANSPORT_ENV} must be one of {sorted(PROFILES)}, got {name!r}")
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory("usv_common")) / "dds" / PROFILES[name]


def select_profile(env: MutableMapping[str, str] | None = None) -> str:
    """Unless the environment already names a Fast DDS profile, put the one `USV_TRANSPORT`
    selects (default: loopback) in it; return the profile file in force."""
    env = os.environ if env is None else env
    if not env.get(PROFILE_ENV):
        env[PROFILE_ENV] = str(profile_path(env.get(TRANSPORT_ENV) or "loopback"))
    return env[PROFILE_ENV]


def _is_loopback(address: str) -> bool:
    if address == "lo":
        return True
    try:
        return ipaddress.ip_address(address).is_loopback
    except ValueError:
        return False


def _local(tag) -> str:
    return tag.rsplit("}", 1)[-1]


def _find(element, name):
    return next((c for c in element.iter() if _local(c.tag) == name), None)


def _profile_transports(path: Path) -> list[tuple[str, list[str]]] | None:
    """(type, allowlisted addresses) of each transport of the default participant profile in
    `path`, or None when the builtin transports are on (or no default profile exists)."""
    root = ET.parse(path).getroot()
    participant = next((e for e in root.iter() if _local(e.tag) == "participant"
                        and e.get("is_default_profile", "").lower() == "true"), None)
    if participant is None:
        return None
    builtin = _find(participant, "useBuiltinTransports")
    if builtin is None or (builtin.text or "").strip().lower() != "false":
        return None
    descriptors = {}
    for desc in (e for e in root.iter() if _local(e.tag) == "transport_descriptor"):
        tid, kind = _find(desc, "transport_id"), _find(desc, "type")
        allow = _find(desc, "interfaceWhiteList")
        addresses = [] if allow is None else [(a.text or "").strip() for a in allow if _local(a.tag) == "address"]
        if tid is not None and kind is not None:
            descriptors[(tid.text or "").strip()] = ((kind.text or "").strip(), addresses)
    users = _find(participant, "userTransports")
    ids = [] if users is None else [(t.text or "").strip() for t in users if _local(t.tag) == "transport_id"]
    return [descriptors.get(i, (f"unknown transport {i!r}", [])) for i in ids]


def interface_addresses() -> list[tuple[str, str]]:
    """(interface, address) of this host's non-loopback IPv4 and IPv6 addresses."""
    found = []
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for _, name in socket.if_nameindex():
            try:
                raw = fcntl.ioctl(s.fileno(), _SIOCGIFADDR, struct.pack("256s", name.encode()[:15]))
            except OSError:
                continue                        # no IPv4 address on it
            found.append((name, socket.inet_ntoa(raw[20:24])))
    try:
        for line in Path("/proc/net/if_inet6").read_text().splitlines():
            hexaddr, *_, name = line.split()
            found.append((name, str(ipaddress.IPv6Address(bytes.fromhex(hexaddr)))))
    except OSError:
        pass
    return [(n, a) for n, a in found if not _is_loopback(a)]


def exposure(env: MutableMapping[str, str] | None = None) -> str | None:
    """None when the graph is reachable from this host only; else what exposes it and the
    interfaces (with addresses) other hosts can reach it through."""
    env = os.environ if env is None else env
    rmw = env.get("RMW_IMPLEMENTATION") or FASTDDS_RMWS[0]
    if rmw not in FASTDDS_RMWS:
        return (f"RMW {rmw}: the shipped Fast DDS profiles do not apply; restrict its transports "
                f"to loopback yourself (docs/security.md)")
    profile = env.get(PROFILE_ENV)
    if not profile:
        return "no Fast DDS profile: the builtin UDPv4 transport listens on " + _every_interface()
    try:
        transports = _profile_transports(Path(profile))
    except (OSError, ET.ParseError) as exc:
        return f"Fast DDS profile {profile} unreadable ({exc}): Fast DDS falls back to " + _every_interface()
    if transports is None:
        return f"Fast DDS profile {profile}: builtin transports on, UDPv4 on " + _every_interface()
    exposed = []
    for kind, addresses in transports:
        if kind == "SHM":
            continue
        if kind not in _SOCKET_TRANSPORTS or not addresses:
            exposed.append(f"{kind} on " + _every_interface(kind))
        elif any(not _is_loopback(a) for a in addresses):
            exposed.append(f"{kind} on " + ", ".join(a for a in addresses if not _is_loopback(a)))
    if not exposed:
        return None
    return f"Fast DDS profile {profile}: " + "; ".join(exposed)


def _every_interface(kind: str = "UDPv4") -> str:
    """'every interface (eth0 192.0.2.2, ...)': the addresses of the IP version of `kind`."""
    version = 6 if kind.endswith("v6") else 4
    named = ", ".join(f"{n} {a}" for n, a in interface_addresses() if ipaddress.ip_address(a).version == version)
    return "every interface (" + (named or f"no non-loopback IPv{version} address now") + ")"
