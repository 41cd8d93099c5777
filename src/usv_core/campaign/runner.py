"""The campaign engine: every run of a spec as a Ray task, results into the store as they finish.

Without an address a local Ray instance is started on this machine, every server of it bound to
the loopback interface (LOCAL_RAY_ENV; no dashboard); with one (`auto` or HOST:PORT) the runner joins an existing
Ray cluster unchanged. A core run asks for 1 CPU, a graph run for 2 (its five processes). A task
that fails (an exception or a dead worker) is retried once by Ray; if it fails again the run is
stored as failed with its error, never dropped. Runs already in the store are not run again (a
killed campaign resumes), except failed ones with `retry_failed`.
"""
from __future__ import annotations

import dataclasses
import os
import socket
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Callable

from usv_core.campaign.spec import CampaignSpec, RunSpec
from usv_core.campaign.store import ResultStore

#: CPUs a run asks Ray for.
CPUS = {"core": 1, "graph": 2}


def git_commit(root: Path) -> str:
    """HEAD's short hash, '+ local changes' when the tree differs from it."""
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, timeout=10).stdout.strip() or "unknown"
        dirty = subprocess.run(["git", "-C", str(root), "diff", "--quiet", "HEAD"], timeout=10).returncode != 0
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + (" (with local changes)" if dirty else "")


def execute(spec: CampaignSpec, run: RunSpec, root: Path, work_dir: Path) -> dict:
    """One run, in whatever process Ray gives it: {'metrics', 'wall', 'host'}; raises on failure."""
    from usv_core.campaign.execute import execute_core, execute_graph
    t0 = time.monotonic()
    if spec.execution == "core":
        metrics = execute_core(spec, run)
    else:
        metrics = execute_graph(spec, run, work_dir / run.run_id, root)
    return {"metrics": metrics, "wall": time.monotonic() - t0, "host": socket.gethostname()}


#: Ray's single-machine mode (its default on Windows and macOS): the node address is 127.0.0.1
#: and every Ray server binds loopback; `_node_ip_address="127.0.0.1"` alone does not do it
#: (Ray swaps a loopback node address for the host's). No usage report leaves the host.
#: (Measured with the pinned Ray; docs/security.md, test/security/test_ray_local.py.)
LOCAL_RAY_ENV = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_USAGE_STATS_ENABLED": "0"}


def start_ray(address: str | None, num_cpus: int | None):
    """Join `address`, or start a local instance on loopback (see the module docstring)."""
    if address:
        import ray
        return ray.init(address=address, include_dashboard=False, log_to_driver=False)
    os.environ.update(LOCAL_RAY_ENV)   # read when ray is imported (here and in its workers)
    import ray
    from ray._private import ray_constants
    ray_constants.ENABLE_RAY_CLUSTER = False   # ray may have been imported before the line above
    return ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False,
                    _node_ip_address="127.0.0.1")


@dataclasses.dataclass
class Progress:
    """Runs done / failed / remaining and the ETA, in place on a terminal, else a line every 10 %."""

    total: int
    skipped: int
    stream: object = sys.stderr
    done: int = 0
    failed: int = 0
    _t0: float = dataclasses.field(default_factory=time.monotonic)
    _last_decile: int = -1

    def update(self, ok: bool) -> None:
        self.done += 1
        self.failed += 0 if ok else 1
        self.show()

    def line(self) -> str:
        todo = self.total - self.skipped
        elapsed = time.monotonic() - self._t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (todo - self.done) / rate if rate > 0 else float("nan")
        width = 30
        filled = int(width * self.done / todo) if todo else width
        return (f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{todo} done, {self.failed} failed, "
                f"{todo - self.done} remaining ({self.skipped} already stored), {rate * 3600:.0f} runs/h, "
                f"ETA {_clock(eta)}")

    def show(self, final: bool = False) -> None:
        todo = self.total - self.skipped
        if getattr(self.stream, "isatty", lambda: False)():
            self.stream.write("\r" + self.line() + ("\n" if final else ""))
            self.stream.flush()
            return
        decile = int(10 * self.done / todo) if todo else 10
        if final or decile != self._last_decile:
            self._last_decile = decile
            print(self.line(), file=self.stream, flush=True)


def _clock(seconds: float) -> str:
    if seconds != seconds:
        return "--:--"
    m, s = divmod(int(seconds), 60)
    h, m = divmod(m, 60)
    return f"{h:d}:{m:02d}:{s:02d}"


def run_campaign(spec: CampaignSpec, store: ResultStore, root: Path, work_dir: Path, *,
                 address: str | None = None, num_cpus: int | None = None, retry_failed: bool = False,
                 runs: list[RunSpec] | None = None, on_result: Callable | None = None,
                 progress_stream=sys.stderr) -> dict[str, int]:
    """Run every run of `spec` not yet in `store` on Ray; returns the store's status counts."""
    import ray
    runs = spec.expand() if runs is None else runs
    stored = store.done(include_failed=not retry_failed)
    todo = [r for r in runs if r.run_id not in stored]
    progress = Progress(len(runs), len(runs) - len(todo), progress_stream)
    progress.show()
    if not todo:
        progress.show(final=True)
        return store.counts()
    commit = git_commit(root)
    start_ray(address, num_cpus)
    try:
        task = ray.remote(execute).options(num_cpus=CPUS[spec.execution], max_retries=1,
                                           retry_exceptions=True)
        pending = {task.remote(spec, run, root, work_dir): run for run in todo}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                run = pending.pop(ref)
                try:
                    out = ray.get(ref)
                    store.record(run.as_dict(), "ok", out["metrics"], wall_time=out["wall"],
                                 git_commit=commit, host=out["host"], execution=spec.execution)
                    ok = True
                except Exception as exc:  # noqa: BLE001 - the run failed twice: stored as failed
                    store.record(run.as_dict(), "failed", None, error=_error_text(exc), git_commit=commit,
                                 execution=spec.execution)
                    ok = False
                progress.update(ok)
                if on_result is not None:
                    on_result(run, ok)
    finally:
        ray.shutdown()
    progress.show(final=True)
    return store.counts()


def _error_text(exc: BaseException) -> str:
    cause = getattr(exc, "cause", None) or exc
    text = "".join(traceback.format_exception_only(type(cause), cause)).strip()
    return text[-4000:]
