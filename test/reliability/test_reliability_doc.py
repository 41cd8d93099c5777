"""docs/reliability.md states how many checks and cases of each kind run per node: its table must
be what scripts/reliability_counts.py makes of the current test collection."""
from __future__ import annotations

import importlib.util

from conftest import REPO


def _counts():
    spec = importlib.util.spec_from_file_location("reliability_counts", REPO / "scripts" / "reliability_counts.py")
    counts = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(counts)
    return counts


def test_the_reliability_page_table_is_the_collection_tally():
    counts = _counts()
    ids = counts.collect()
    assert ids and all(counts.classify(i) for i in ids)       # every collected case has a node and a kind
    page = counts.page_table((REPO / "docs" / "reliability.md").read_text())
    assert page == counts.table(ids), ("docs/reliability.md's table is stale; regenerate it with "
                                       "python scripts/reliability_counts.py --write")


def test_a_parametrised_test_is_one_check_of_many_cases():
    counts = _counts()
    ids = [f"test/reliability/test_matrix_map_loader.py::test_service_load_map_refused_keeps_the_previous_map[c{i}]"
           for i in range(3)]
    ids += ["test/reliability/test_parameters.py::test_parameter_refused_at_start[planner-max_step-nan]",
            "test/reliability/test_parameters.py::test_parameter_refused_at_start[planner-goal_bias-above]",
            "test/reliability/test_parameters.py::test_parameter_refused_at_start[recorder-topics-type]",
            "test/reliability/test_properties.py::test_map_yaml_text_raises_only_map_errors"]
    checks, cases = counts.tally(ids)
    assert (checks[("map_loader", "service requests")], cases[("map_loader", "service requests")]) == (1, 3)
    assert (checks[("planner", "parameters at start")], cases[("planner", "parameters at start")]) == (1, 2)
    assert (checks[("recorder", "parameters at start")], cases[("recorder", "parameters at start")]) == (1, 1)
    assert (checks[("map_loader", "properties")], cases[("map_loader", "properties")]) == (1, 1)
    assert "| map_loader | - | 1 / 3 |" in counts.table(ids)
