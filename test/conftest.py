"""Shared fixtures: every ROS test gets its own Context and its own ROS_DOMAIN_ID (rclpy's tests'
pattern), discovery stays on this host, its transports on loopback, and every spin is bounded."""
from __future__ import annotations

import itertools
import os
import time
from pathlib import Path
from typing import Callable

import pytest

from usv_common import transport

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
#: Every participant of the suite - in process or in a subprocess given os.environ - takes the
#: loopback-only Fast DDS profile, whatever the caller's shell opted into.
LOOPBACK_PROFILE = str(transport.profile_path("loopback"))
os.environ[transport.PROFILE_ENV] = LOOPBACK_PROFILE
os.environ[transport.TRANSPORT_ENV] = "loopback"   # what scripts/env.sh selects in the scripts run

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"
#: The NOAA ENC cell packaged with usv_core (not the copy under SHARED_DATA).
ENC_CELL = REPO / "src" / "usv_core" / "data" / "enc" / "US5AK5SI" / "US5AK5SI.000"


_DOMAIN_ROTATION = itertools.count(os.getpid())


def free_domain():
    """Context manager: a ROS_DOMAIN_ID (1-100) no other test process on this machine holds
    (domain_coordinator's port lock). The search starts one id further for each call, so
    consecutive tests do not reuse an id at once: a participant still being torn down, or a
    process that outlived its test, is not heard by the next test."""
    import domain_coordinator
    start = next(_DOMAIN_ROTATION)
    candidates = (1 + (start + i) % 100 for i in itertools.count())
    return domain_coordinator.domain_id(selector=lambda: next(candidates))


@pytest.fixture
def domain_id():
    """A ROS_DOMAIN_ID of this test's own (see free_domain)."""
    with free_domain() as did:
        yield did


@pytest.fixture
def ros_context(domain_id):
    """An initialised rclpy Context on its own domain; shut down afterwards."""
    import rclpy
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture
def ros_env(domain_id) -> dict[str, str]:
    """Environment for subprocess tests: this test's domain, discovery on localhost only,
    loopback transports."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env[transport.PROFILE_ENV] = LOOPBACK_PROFILE
    env[transport.TRANSPORT_ENV] = "loopback"
    return env


def spin_until(executor, predicate: Callable[[], bool], timeout: float = 10.0,
               step: float = 0.02) -> bool:
    """Spin `executor` until `predicate()` is true or `timeout` (s) passes; return the predicate."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=step)
    return predicate()
