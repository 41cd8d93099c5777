"""The README's Reliability section states how many cases of each kind run per node: the table
there must be what scripts/reliability_counts.py makes of the current test collection."""
from __future__ import annotations

import importlib.util
import re

from conftest import REPO


def test_the_readme_table_is_the_collection_tally():
    spec = importlib.util.spec_from_file_location("reliability_counts", REPO / "scripts" / "reliability_counts.py")
    counts = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(counts)
    ids = counts.collect()
    assert ids and all(counts.classify(i) for i in ids)       # every collected case has a node and a kind
    section = re.search(r"<!-- SECTION:reliability -->(.*?)<!-- /SECTION:reliability -->",
                        (REPO / "README.md").read_text(), re.S)
    assert section, "README.md has no Reliability section"
    assert counts.table(ids) in section.group(1), ("README's table is stale; regenerate it with "
                                                   "python scripts/reliability_counts.py")
