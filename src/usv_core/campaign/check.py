"""The built-in check of a campaign: a sample of its runs executed both ways (core loop and the
recorded graph), compared command by command (to COMMAND_TOLERANCE N) and metric by metric
(every metric but the wall-clock ones, to METRIC_TOLERANCE relative)."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from usv_core.campaign.execute import WALL_CLOCK_METRICS, execute_graph, fault_source_of, scenario_of
from usv_core.campaign.spec import CampaignSpec, RunSpec
from usv_core.recording.reader import BagReader
from usv_core.report.evaluation import evaluate_run
from usv_core.report.rundata import core_run_data
from usv_core.scenario_file import run_core

COMMAND_TOLERANCE = 1e-9   # N
METRIC_TOLERANCE = 1e-9    # relative (absolute below 1)


@dataclasses.dataclass
class CheckedRun:
    run_id: str
    steps: int
    max_command_difference: float       # N, over every control step
    differing_metrics: dict             # name -> (core, graph)

    @property
    def equal(self) -> bool:
        return self.max_command_difference <= COMMAND_TOLERANCE and not self.differing_metrics


@dataclasses.dataclass
class CheckReport:
    runs: list[CheckedRun]

    @property
    def equal(self) -> bool:
        return all(r.equal for r in self.runs)

    def markdown(self) -> str:
        lines = ["| run | steps | max command difference (N) | differing metrics |", "|---|---|---|---|"]
        for r in self.runs:
            diff = ", ".join(f"{k}: core {a!r} graph {b!r}" for k, a, b in
                             ((k, *v) for k, v in r.differing_metrics.items())) or "none"
            lines.append(f"| {r.run_id} | {r.steps} | {r.max_command_difference:.3g} | {diff} |")
        verdict = ("equal: every command within {:g} N, every metric within {:g}".format(
            COMMAND_TOLERANCE, METRIC_TOLERANCE) if self.equal else "DIFFERENT")
        return "\n".join(["Core versus graph: " + verdict, ""] + lines) + "\n"


def sample(runs: list[RunSpec], n: int) -> list[RunSpec]:
    """n runs spread evenly over the expansion (so over the cells)."""
    if n >= len(runs):
        return list(runs)
    idx = np.linspace(0, len(runs) - 1, n).round().astype(int)
    return [runs[i] for i in idx]


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) and math.isnan(b):
            return True
        return abs(a - b) <= METRIC_TOLERANCE * max(1.0, abs(a), abs(b))
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def check_run(spec: CampaignSpec, run: RunSpec, root: Path, work_dir: Path) -> CheckedRun:
    scenario = scenario_of(spec, run)
    vessel = scenario.vessel()
    source = fault_source_of(run)
    log = run_core(scenario, duration=spec.duration, vessel=vessel, fault_source=source)
    mode = scenario.section("controller").get("mode", "")
    core = evaluate_run(core_run_data(log, scenario, mode, fault_source=source), vessel)
    run_dir = work_dir / run.run_id
    graph = execute_graph(spec, run, run_dir, root)
    with BagReader(run_dir / "bag") as bag:
        recorded = {}
        for _, _, m in bag.decoded(["/usv/thrust_cmd"]):
            recorded.setdefault(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, (m.left, m.right))
    stamps = [int(round(t * 1e9)) for t in log.t]
    missing = [s for s in stamps if s not in recorded]
    worst = math.inf if missing else float(np.max(np.abs(np.array([recorded[s] for s in stamps]) - log.command)))
    differing = {k: (core.get(k), graph.get(k)) for k in sorted(set(core) | set(graph))
                 if k not in WALL_CLOCK_METRICS and not _same(core.get(k), graph.get(k))}
    return CheckedRun(run.run_id, len(stamps), worst, differing)


def check_core_vs_graph(spec: CampaignSpec, runs: list[RunSpec], n: int, root: Path, work_dir: Path) -> CheckReport:
    """Run `n` of `runs` both ways (one after the other, on this machine) and compare them."""
    return CheckReport([check_run(spec, run, root, work_dir) for run in sample(runs, n)])
