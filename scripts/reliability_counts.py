#!/usr/bin/env python3
"""Count the reliability cases (test/reliability) per node and kind, from pytest's collection.

    python scripts/reliability_counts.py            # the Markdown table of the README's Reliability section

The README's table is this script's output; test/reliability/test_readme_counts.py fails when the
two differ, so the numbers stay true. Kinds: bad messages on a subscribed topic, bad service
requests, parameters refused at start, parameter changes at run time, fault drills (processes),
property-based tests (hypothesis), isolation checks.
"""
from __future__ import annotations

import collections
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NODES = ("map_loader", "planner", "controller", "plant_simulator", "fault_injector", "recorder", "bag_player",
         "foxglove_bridge")
KINDS = ("messages", "service requests", "parameters at start", "parameters at run time", "drills",
         "properties", "isolation")
MODULE_NODE = {"test_matrix_map_loader": "map_loader", "test_matrix_planner": "planner",
               "test_matrix_controller": "controller", "test_matrix_plant": "plant_simulator",
               "test_matrix_fault_injector": "fault_injector"}
DRILL_NODES = ("controller", "recorder", "planner", "map_loader")  # named in the drills' test names
PROPERTY_NODE = {"map": "map_loader", "s57": "map_loader", "planner": "planner", "plant": "plant_simulator",
                 "rbf": "controller", "controller": "controller"}


def collect() -> list[str]:
    """Node ids of test/reliability (pytest --collect-only)."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
                          "test/reliability"], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    return [line for line in out.stdout.splitlines() if "::" in line]


def classify(node_id: str) -> tuple[str, str]:
    """(node or 'graph', kind) of one collected test."""
    module = Path(node_id.split("::")[0]).stem
    function = node_id.split("::")[-1].split("[")[0]
    param = node_id.split("[", 1)[1].rstrip("]") if "[" in node_id else ""
    if module in MODULE_NODE:
        return MODULE_NODE[module], "service requests" if function.startswith("test_service") else "messages"
    if module == "test_matrix_recorder_player":
        node = "bag_player" if function.startswith("test_player") else "recorder"
        return node, "parameters at start" if "parameter" in function else "messages"
    if module == "test_parameters":
        node = next((n for n in NODES if param == n or param.startswith(n + "-")), "graph")
        if function == "test_the_table_lists_every_declared_parameter":
            return "graph", "parameters at start"
        return node, "parameters at start" if function == "test_parameter_refused_at_start" else "parameters at run time"
    if module == "test_drills":
        return next(n for n in DRILL_NODES if f"_{n}" in function), "drills"
    if module == "test_properties":
        return next(v for k, v in PROPERTY_NODE.items() if f"_{k}" in function), "properties"
    if module in ("test_isolation", "test_readme_counts"):
        return "graph", "isolation" if module == "test_isolation" else "table check"
    raise ValueError(f"cannot classify {node_id}")


def table(ids: list[str]) -> str:
    counts = collections.Counter(classify(i) for i in ids)
    rows = [*NODES, "graph"]
    head = "| node | " + " | ".join(KINDS) + " | total |"
    lines = [head, "|" + "---|" * (len(KINDS) + 2)]
    for n in rows:
        cells = [counts.get((n, k), 0) for k in KINDS]
        lines.append(f"| {n} | " + " | ".join(str(c) if c else "-" for c in cells) + f" | {sum(cells)} |")
    totals = [sum(counts.get((n, k), 0) for n in rows) for k in KINDS]
    lines.append("| **all** | " + " | ".join(str(t) for t in totals) + f" | {sum(totals)} |")
    return "\n".join(lines)


def main() -> int:
    print(table(collect()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
