"""A network namespace of a test's own, joined to this host by a veth pair (10.213.X.1/30 on the
host, .2 in the namespace, routes in the namespace to the host's own addresses only), removed
afterwards whatever happens: the attack tests' "other network"."""
from __future__ import annotations

import ipaddress
import os
import shutil
import subprocess

import pytest

from usv_common import transport


def _ip(*args, check=True):
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=20)


class Netns:
    """A network namespace and a veth pair of the test's own; `close()` removes both."""

    def __init__(self):
        tag = os.getpid() % 100000
        self.name, self.host_if, self.ns_if = f"usv-attack-{tag}", f"usvh{tag}", f"usvn{tag}"
        used = _ip("-o", "-4", "addr").stdout
        octet = next(o for o in ((tag + i) % 254 + 1 for i in range(254)) if f"10.213.{o}." not in used)
        self.host_addr, self.ns_addr = f"10.213.{octet}.1", f"10.213.{octet}.2"

    def open(self):
        _ip("netns", "add", self.name)
        _ip("link", "add", self.host_if, "type", "veth", "peer", "name", self.ns_if)
        _ip("link", "set", self.ns_if, "netns", self.name)
        _ip("addr", "add", f"{self.host_addr}/30", "dev", self.host_if)
        _ip("link", "set", self.host_if, "up")
        _ip("-n", self.name, "addr", "add", f"{self.ns_addr}/30", "dev", self.ns_if)
        _ip("-n", self.name, "link", "set", self.ns_if, "up")
        _ip("-n", self.name, "link", "set", "lo", "up")
        for addr in self.host_addresses():        # the host's own addresses, nothing beyond
            if addr != self.host_addr:
                _ip("-n", self.name, "route", "add", f"{addr}/32", "via", self.host_addr)

    def host_addresses(self) -> list[str]:
        return [a for _, a in transport.interface_addresses() if ipaddress.ip_address(a).version == 4]

    def close(self):
        _ip("netns", "del", self.name, check=False)
        _ip("link", "del", self.host_if, check=False)   # gone with the namespace normally


@pytest.fixture(scope="module")
def netns():
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("a network namespace needs root and iproute2's `ip`")
    ns = Netns()
    try:
        ns.open()
    except subprocess.CalledProcessError as exc:
        ns.close()
        pytest.skip(f"cannot make a network namespace here: {' '.join(exc.cmd)}: {exc.stderr.strip()}")
    try:
        yield ns
    finally:
        ns.close()
        assert ns.name not in _ip("netns", "list").stdout, f"network namespace {ns.name} left behind"
