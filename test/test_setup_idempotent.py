"""scripts/setup.sh is idempotent: a second run on a set-up tree skips every step and writes nothing."""
import os
import subprocess

from conftest import REPO


def _snapshot():
    paths = [REPO / "install", REPO / ".venv" / ".usv-requirements"]
    stamps = {}
    for root in paths:
        if root.is_file():
            stamps[str(root)] = root.stat().st_mtime_ns
            continue
        for dirpath, _, files in os.walk(root):
            for f in files:
                p = os.path.join(dirpath, f)
                stamps[p] = os.lstat(p).st_mtime_ns
    return stamps


def test_second_run_changes_nothing(ros_env):
    before = _snapshot()
    out = subprocess.run([str(REPO / "scripts" / "setup.sh")], env=ros_env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    for step in ("Python dependencies up to date", "colcon build up to date", "core library up to date"):
        assert step in out.stdout
    assert _snapshot() == before
