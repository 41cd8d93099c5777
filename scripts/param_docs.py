#!/usr/bin/env python3
"""The parameter tables of the node pages (docs/nodes/<node>.md), generated from the fields the
nodes declare their parameters from (usv_core.params):

    python scripts/param_docs.py            # rewrite the tables in place
    python scripts/param_docs.py --check    # exit 1 naming every stale table (the test suite runs this)
    python scripts/param_docs.py --check --root DIR   # the pages under DIR/docs/nodes instead

Each page holds its table between the lines `<!-- parameters -->` and `<!-- /parameters -->`.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from usv_core.params import param_rows

ROOT = Path(__file__).resolve().parents[1]
#: node -> the module whose PARAMETERS it declares.
NODES = {
    "map_loader": "usv_planner_pkg.map_loader_node",
    "planner": "usv_planner_pkg.planner_node",
    "controller": "usv_control_pkg.controller_node",
    "fault_estimator": "usv_control_pkg.fault_estimator_node",
    "plant_simulator": "usv_sim_pkg.plant_simulator_node",
    "fault_injector": "usv_sim_pkg.fault_injector_node",
    "recorder": "usv_sim_pkg.recorder_node",
    "bag_player": "usv_sim_pkg.bag_player_node",
    "foxglove_bridge": "usv_sim_pkg.foxglove_bridge_node",
    "mission_manager": "usv_planner_pkg.mission_manager_node",
}
BEGIN, END = "<!-- parameters -->", "<!-- /parameters -->"


def table(node: str) -> str:
    """The Markdown table of every parameter `node` declares."""
    module = importlib.import_module(NODES[node])
    lines = ["| parameter | default | range / choices (unit) | meaning |", "|---|---|---|---|"]
    for cls, prefix in module.PARAMETERS:
        for name, default, allowed, meaning in param_rows(cls, prefix):
            meaning = meaning.replace("|", r"\|")
            lines.append(f"| `{name}` | {default} | {allowed} | {meaning} |")
    return "\n".join(lines)


def page(node: str, root: Path = ROOT) -> Path:
    return root / "docs" / "nodes" / f"{node}.md"


def updated(node: str, root: Path = ROOT) -> tuple[str, str]:
    """(current text, text with the generated table) of the node's page under `root`."""
    path = page(node, root)
    if not path.exists():
        raise SystemExit(f"param_docs.py: {path} does not exist")
    text = path.read_text()
    if text.count(BEGIN) != 1 or text.count(END) != 1:
        raise SystemExit(f"param_docs.py: {path} needs one '{BEGIN}' and one '{END}' line")
    head, rest = text.split(BEGIN)
    _, tail = rest.split(END)
    return text, f"{head}{BEGIN}\n{table(node)}\n{END}{tail}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only check; exit 1 if a table is stale")
    ap.add_argument("--root", type=Path, default=ROOT, help="repository root holding docs/nodes (default: this one)")
    args = ap.parse_args(argv)
    stale = []
    for node in NODES:
        current, new = updated(node, args.root)
        if current != new:
            stale.append(str(page(node, args.root).relative_to(args.root)))
            if not args.check:
                page(node, args.root).write_text(new)
    if args.check and stale:
        print(f"param_docs.py: stale parameter tables in {', '.join(stale)}; run "
              "python scripts/param_docs.py", file=sys.stderr)
        return 1
    print(f"param_docs.py: {'checked' if args.check else 'wrote'} {len(NODES)} tables"
          + (f" ({len(stale)} changed)" if stale and not args.check else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
