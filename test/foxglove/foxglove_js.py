"""Foxglove's own JavaScript libraries for the tests (test/foxglove/js: package.json with pinned
versions, package-lock.json committed, node_modules/ gitignored), installed on first use with
`npm ci` from the npm registry; tests that need them skip, naming the reason, without node/npm."""
from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
from pathlib import Path

import pytest

JS = Path(__file__).resolve().parent / "js"
_STAMP = JS / "node_modules" / ".usv-package-lock.sha256"


def js_dir() -> Path:
    """test/foxglove/js with its node_modules installed (pytest.skip without node or npm)."""
    for tool in ("node", "npm"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} is not installed: the Foxglove JavaScript checks need Node.js and npm")
    want = hashlib.sha256((JS / "package-lock.json").read_bytes()).hexdigest()
    if not _STAMP.is_file() or _STAMP.read_text() != want:
        out = subprocess.run(["npm", "ci", "--no-audit", "--no-fund", "--ignore-scripts"], cwd=JS,
                             capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, f"npm ci in {JS} failed:\n{out.stdout[-2000:]}{out.stderr[-2000:]}"
        _STAMP.write_text(want)
    return JS


def run_js(script: str, *args: str, timeout: float = 120.0) -> tuple[int, list[dict], str]:
    """Run `node js/<script> args...`; (exit code, its JSON output lines, stderr)."""
    out = subprocess.run(["node", str(js_dir() / script), *args], capture_output=True, text=True,
                         timeout=timeout)
    lines = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
    return out.returncode, lines, out.stderr
