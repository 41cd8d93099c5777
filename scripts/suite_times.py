#!/usr/bin/env python3
"""Compare two runs of the test suite from their JUnit XML reports (pytest --junitxml=FILE).

    scripts/test.sh --junitxml=/tmp/new.xml          # here
    scripts/test.sh --junitxml=/tmp/old.xml          # in a worktree of the older commit
    python scripts/suite_times.py /tmp/old.xml /tmp/new.xml

Prints each run's test count and summed test time, then the tests both runs have (by class path
and name, as pytest reports them): their summed time in each run and the ratio, the largest
changes among them, and the tests only one run has. A suite's wall time also counts collection
and set-up; the summed times are the tests'.
"""
from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def test_times(path: Path) -> dict[str, tuple[float, str]]:
    """{classname::name: (seconds, outcome)} of every test case in the JUnit XML file `path`."""
    cases = {}
    for case in ET.parse(path).getroot().iter("testcase"):
        outcome = next((child.tag for child in case if child.tag in ("failure", "error", "skipped")), "passed")
        cases[f"{case.get('classname', '')}::{case.get('name')}"] = (float(case.get("time", 0.0)), outcome)
    return cases


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("old", type=Path, help="JUnit XML of the older run")
    ap.add_argument("new", type=Path, help="JUnit XML of the newer run")
    ap.add_argument("--top", type=int, default=10, help="how many of the largest changes to list")
    args = ap.parse_args(argv)
    runs = {}
    for label, path in (("old", args.old), ("new", args.new)):
        try:
            runs[label] = test_times(path)
        except (OSError, ET.ParseError) as exc:
            print(f"suite_times: cannot read {path}: {exc}", file=sys.stderr)
            return 2
    old, new = runs["old"], runs["new"]
    for label, cases in runs.items():
        failed = sum(outcome in ("failure", "error") for _, outcome in cases.values())
        print(f"{label}: {len(cases)} tests ({failed} failed), {sum(t for t, _ in cases.values()):.1f} s of test time")
    common = sorted(old.keys() & new.keys())
    t_old, t_new = sum(old[k][0] for k in common), sum(new[k][0] for k in common)
    ratio = f"{t_new / t_old:.3f}" if t_old > 0 else "n/a"
    print(f"in both: {len(common)} tests, {t_old:.1f} s -> {t_new:.1f} s (new / old {ratio})")
    only_old, only_new = old.keys() - new.keys(), new.keys() - old.keys()
    print(f"only old: {len(only_old)} tests, {sum(old[k][0] for k in only_old):.1f} s; "
          f"only new: {len(only_new)} tests, {sum(new[k][0] for k in only_new):.1f} s")
    changes = sorted(common, key=lambda k: abs(new[k][0] - old[k][0]), reverse=True)[:args.top]
    if changes:
        print("largest changes among the tests in both (s, old -> new):")
        for k in changes:
            print(f"  {old[k][0]:7.2f} -> {new[k][0]:7.2f}  {k}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
