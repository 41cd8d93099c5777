#!/usr/bin/env python3
"""Count the reliability checks and cases (test/reliability) per node and kind, from pytest's collection.

    python scripts/reliability_counts.py            # print the Markdown table of docs/reliability.md
    python scripts/reliability_counts.py --write    # rewrite the table in docs/reliability.md

The page's table is this script's output (between `<!-- reliability-counts -->` and
`<!-- /reliability-counts -->`); test/reliability/test_reliability_doc.py fails when the two
differ, so the numbers stay true.

A *check* is one verified behaviour: one test function (for the parameter tests, one test function
per node), however many inputs it is run with. Its *cases* are its collected parametrisations (a
check with 77 bad charts of one rule is 1 check, 77 cases). A property-based test (hypothesis) is
one check and one case, whatever its number of examples. Kinds: bad messages on a subscribed
topic, bad service requests, parameters refused at start, parameter changes at run time, fault
drills (processes), property-based tests, isolation checks.
"""
from __future__ import annotations

import argparse
import collections
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "reliability.md"
BEGIN, END = "<!-- reliability-counts -->", "<!-- /reliability-counts -->"
NODES = ("map_loader", "planner", "controller", "fault_estimator", "plant_simulator", "fault_injector", "recorder",
         "bag_player", "foxglove_bridge")
KINDS = ("messages", "service requests", "parameters at start", "parameters at run time", "drills",
         "properties", "isolation")
MODULE_NODE = {"test_matrix_map_loader": "map_loader", "test_matrix_planner": "planner",
               "test_matrix_controller": "controller", "test_matrix_plant": "plant_simulator",
               "test_matrix_fault_injector": "fault_injector", "test_matrix_fault_estimator": "fault_estimator"}
DRILL_NODES = ("controller", "recorder", "planner", "map_loader")  # named in the drills' test names
PROPERTY_NODE = {"map": "map_loader", "s57": "map_loader", "planner": "planner", "plant": "plant_simulator",
                 "rbf": "controller", "controller": "controller"}
SELF_CHECK = "test_reliability_doc"  # the module that checks this table; not itself counted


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
    if module in ("test_isolation", SELF_CHECK):
        return "graph", "isolation" if module == "test_isolation" else "table check"
    raise ValueError(f"cannot classify {node_id}")


def check(node_id: str) -> tuple[str, str, str]:
    """(node, kind, test function without its parametrisation): the behaviour one case verifies."""
    return (*classify(node_id), node_id.split("[", 1)[0])


def tally(ids: list[str]) -> tuple[collections.Counter, collections.Counter]:
    """(checks, cases) per (node, kind)."""
    cases = collections.Counter(classify(i) for i in ids)
    checks = collections.Counter(c[:2] for c in {check(i) for i in ids})
    return checks, cases


def table(ids: list[str]) -> str:
    """The Markdown table: each cell 'checks / cases' ('-' for none)."""
    checks, cases = tally(ids)
    rows = [*NODES, "graph"]

    def cell(n_checks: int, n_cases: int) -> str:
        return f"{n_checks} / {n_cases}" if n_cases else "-"

    lines = ["| node | " + " | ".join(KINDS) + " | total |", "|" + "---|" * (len(KINDS) + 2)]
    for n in rows:
        cells = [(checks.get((n, k), 0), cases.get((n, k), 0)) for k in KINDS]
        total = (sum(c for c, _ in cells), sum(c for _, c in cells))
        lines.append(f"| {n} | " + " | ".join(cell(*c) for c in cells) + f" | {cell(*total)} |")
    totals = [(sum(checks.get((n, k), 0) for n in rows), sum(cases.get((n, k), 0) for n in rows)) for k in KINDS]
    grand = (sum(c for c, _ in totals), sum(c for _, c in totals))
    lines.append("| **all** | " + " | ".join(cell(*t) for t in totals) + f" | {cell(*grand)} |")
    return "\n".join(lines)


def page_table(text: str) -> str:
    """The table between the markers of the page's text (ValueError if the markers are missing)."""
    if text.count(BEGIN) != 1 or text.count(END) != 1:
        raise ValueError(f"{PAGE.relative_to(ROOT)} needs one '{BEGIN}' and one '{END}' line")
    return text.split(BEGIN, 1)[1].split(END, 1)[0].strip("\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"rewrite the table in {PAGE.relative_to(ROOT)}")
    args = ap.parse_args(argv)
    new = table(collect())
    if not args.write:
        print(new)
        return 0
    text = PAGE.read_text()
    old = page_table(text)
    head, rest = text.split(BEGIN, 1)
    PAGE.write_text(f"{head}{BEGIN}\n{new}\n{END}{rest.split(END, 1)[1]}")
    print(f"reliability_counts.py: {'rewrote' if old != new else 'checked (unchanged)'} the table in "
          f"{PAGE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
