"""The IP sockets of processes, read from /proc (Linux): /proc/net/{udp,tcp}{,6} give each
socket's addresses, state and inode; /proc/<pid>/fd maps the inodes to the processes.

A socket *receives* from other hosts when it is a TCP listener or an established TCP connection
or any UDP socket, on an address other than loopback. `classify` sorts every socket of a process
into loopback / not receiving / output-only / exposed; output-only means a UDP socket on an
ephemeral port (bound to port 0, so not a well-known RTPS port of the domain) - Fast DDS's send
sockets, which it never reads: the attack test announces a participant to each of them and
shows that nothing answers.
"""
from __future__ import annotations

import ipaddress
import os
import re
from dataclasses import dataclass
from pathlib import Path

TCP_STATES = {"01": "ESTABLISHED", "07": "CLOSE", "0A": "LISTEN"}
_FILES = {"udp": 4, "udp6": 6, "tcp": 4, "tcp6": 6}
_SOCKET_LINK = re.compile(r"socket:\[(\d+)\]")


@dataclass(frozen=True)
class Sock:
    proto: str          # udp | tcp
    local: str          # address
    port: int
    remote: str
    remote_port: int
    state: str          # TCP state name (UDP: its raw code)
    inode: int

    @property
    def loopback(self) -> bool:
        return ipaddress.ip_address(self.local).is_loopback

    def __str__(self):
        peer = f" -> {self.remote}:{self.remote_port}" if self.remote_port else ""
        return f"{self.proto} {self.local}:{self.port}{peer} {self.state}"


def _address(hexaddr: str, version: int) -> str:
    raw = bytes.fromhex(hexaddr)
    # /proc/net prints each 32-bit word in host (little-endian) order
    raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    address = ipaddress.ip_address(raw)
    if version == 6 and address.ipv4_mapped:
        return str(address.ipv4_mapped)
    return str(address)


def host_sockets() -> dict[int, Sock]:
    """Every IP socket of this network namespace, by inode."""
    found = {}
    for name, version in _FILES.items():
        path = Path("/proc/net") / name
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            (local, lport), (remote, rport) = (f.split(":") for f in fields[1:3])
            proto = name.rstrip("6")
            state = TCP_STATES.get(fields[3], fields[3]) if proto == "tcp" else fields[3]
            found[int(fields[9])] = Sock(proto, _address(local, version), int(lport, 16),
                                         _address(remote, version), int(rport, 16), state, int(fields[9]))
    return found


def socket_inodes(pid: int) -> set[int]:
    """The socket inodes among the open files of process `pid` (empty if it is gone)."""
    inodes = set()
    try:
        fds = os.listdir(f"/proc/{pid}/fd")
    except OSError:
        return inodes
    for fd in fds:
        try:
            m = _SOCKET_LINK.fullmatch(os.readlink(f"/proc/{pid}/fd/{fd}"))
        except OSError:
            continue
        if m:
            inodes.add(int(m.group(1)))
    return inodes


def process_sockets(pid: int, table: dict[int, Sock] | None = None) -> list[Sock]:
    table = host_sockets() if table is None else table
    return [table[i] for i in sorted(socket_inodes(pid)) if i in table]


def descendants(root: int) -> list[int]:
    """`root` and every process below it."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [root]
    while todo:
        pid = todo.pop()
        out.append(pid)
        todo.extend(children.get(pid, []))
    return out


def process_name(pid: int) -> str:
    """The program a process runs: the script or executable name of its command line."""
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return "?"
    argv = [a.decode(errors="replace") for a in argv if a]
    if not argv:
        return "?"
    if "python" in Path(argv[0]).name and len(argv) > 1:
        rest = [a for a in argv[1:] if not a.startswith("-")]
        return Path(rest[0]).name if rest else Path(argv[0]).name
    return Path(argv[0]).name


def ephemeral_ports() -> range:
    lo, hi = Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()
    return range(int(lo), int(hi) + 1)


def rtps_ports(domain: int, participants: int = 120) -> set[int]:
    """The well-known RTPS ports of `domain` (RTPS 2.x section 9.6.1.1: PB 7400, DG 250, PG 2,
    d0 0, d1 10, d2 1, d3 11), for participant ids below `participants`."""
    base = 7400 + 250 * domain
    ports = {base, base + 1}
    for pid in range(participants):
        ports |= {base + 10 + 2 * pid, base + 11 + 2 * pid}
    return ports


def classify(sock: Sock, domain: int) -> str:
    """loopback | not-receiving | output-only | exposed (see the module docstring)."""
    if sock.loopback:
        return "loopback"
    if sock.proto == "tcp":
        return "exposed" if sock.state in ("LISTEN", "ESTABLISHED") else "not-receiving"
    if sock.remote_port == 0 and sock.port in ephemeral_ports() and sock.port not in rtps_ports(domain):
        return "output-only"
    return "exposed"
