"""The docs: the node pages' parameter tables are the generated ones (scripts/param_docs.py), every
relative link and image of README.md and docs/ resolves, and the product text names no issue."""
from __future__ import annotations

import importlib
import importlib.util
import inspect
import os
import re
import shutil
import subprocess
import sys

import pytest

from conftest import REPO

PAGES = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]


def _param_docs():
    spec = importlib.util.spec_from_file_location("param_docs", REPO / "scripts" / "param_docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


PARAM_DOCS = _param_docs()


@pytest.mark.parametrize("node", list(PARAM_DOCS.NODES))
def test_the_node_page_has_the_generated_parameter_table(node):
    current, generated = PARAM_DOCS.updated(node)
    assert current == generated, (f"docs/nodes/{node}.md: the parameter table is stale; "
                                  "run python scripts/param_docs.py")


def test_param_docs_check_passes():
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = subprocess.run([sys.executable, str(REPO / "scripts" / "param_docs.py"), "--check"],
                         env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr


def test_param_docs_check_reports_a_stale_table_and_the_rewrite_mends_it(tmp_path, capsys):
    shutil.copytree(REPO / "docs" / "nodes", tmp_path / "docs" / "nodes")
    root = ["--root", str(tmp_path)]
    assert PARAM_DOCS.main(["--check", *root]) == 0
    page = tmp_path / "docs" / "nodes" / "recorder.md"
    row = next(line for line in page.read_text().splitlines() if line.startswith("| `queue_depth` |"))
    page.write_text(page.read_text().replace(row, row.replace("`1000`", "`999`")))
    capsys.readouterr()
    assert PARAM_DOCS.main(["--check", *root]) == 1
    assert "stale parameter tables in docs/nodes/recorder.md" in capsys.readouterr().err
    assert PARAM_DOCS.main(root) == 0                   # rewrite
    assert row in page.read_text().splitlines()
    assert PARAM_DOCS.main(["--check", *root]) == 0


# --- links ---------------------------------------------------------------------------------------------
_FENCE = re.compile(r"^```.*?^```", re.M | re.S)
_CODE = re.compile(r"`[^`\n]*`")
_LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for heading in re.findall(r"^#{1,6} (.+)$", _FENCE.sub("", path.read_text()), re.M):
        s = slug(heading)
        out.add(s if s not in seen else f"{s}-{seen[s]}")
        seen[s] = seen.get(s, 0) + 1
    return out


def links(path) -> list[str]:
    text = _CODE.sub("", _FENCE.sub("", path.read_text()))
    return [t for t in _LINK.findall(text) if not re.match(r"[a-z]+://|mailto:", t)]


def test_pages_are_found():
    assert REPO / "docs" / "method.md" in PAGES and len(PAGES) > 10


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_and_image_resolves(page):
    broken = []
    for target in links(page):
        file_part, _, anchor = target.partition("#")
        dest = (page.parent / file_part).resolve() if file_part else page
        if not dest.exists():
            broken.append(f"{target}: no file {dest}")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(f"{target}: no heading '#{anchor}' in {dest.relative_to(REPO)}")
    assert not broken, "\n".join(broken)


def test_slug_follows_github():
    assert slug("Scenarios S1–S5 and the report") == "scenarios-s1s5-and-the-report"
    assert slug("MPC benchmark (`scripts/benchmark_mpc.py`)") == "mpc-benchmark-scriptsbenchmark_mpcpy"
    assert slug("Planner benchmark (S1 = paper's Table 1 set-up, S2 = harbour)") == \
        "planner-benchmark-s1--papers-table-1-set-up-s2--harbour"


# --- method.md: the functions it names exist -----------------------------------------------------------
def method_references() -> list[tuple[str, str]]:
    """(module path under src/usv_core, dotted name) of every function the tables of method.md name
    (a method, a dataclass field or an attribute its class sets in __init__)."""
    refs = []
    for line in (REPO / "docs" / "method.md").read_text().splitlines():
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
        module = next((i for i, c in enumerate(cells) if re.fullmatch(r"`[\w/]+\.py`", c)), None)
        if module is not None and module + 1 < len(cells):
            refs += [(cells[module].strip("`"), name)
                     for name in re.findall(r"`([A-Za-z_][\w.]*)`", cells[module + 1])]
    return refs


def test_method_page_names_functions_that_exist():
    refs = method_references()
    assert len(refs) > 80
    missing = []
    for path, name in refs:
        module = importlib.import_module("usv_core." + path.removesuffix(".py").removesuffix("/__init__")
                                         .replace("/", "."))
        obj = module
        for part in name.split("."):
            if not (hasattr(obj, part) or part in getattr(obj, "__annotations__", {})
                    or (inspect.isclass(obj) and f"self.{part} = " in inspect.getsource(obj))):
                missing.append(f"{path}: {name}")
                break
            obj = getattr(obj, part, None)
    assert not missing, "docs/method.md names what the code does not have:\n" + "\n".join(missing)


# --- product text ----------------------------------------------------------------------------------------
_SESSION_WORDS = re.compile(r"issue [0-9]+|\(issue|helper [A-F]\b", re.I)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_the_product_text_names_no_issue_or_helper(page):
    hits = [f"{i}: {line}" for i, line in enumerate(page.read_text().splitlines(), 1)
            if _SESSION_WORDS.search(line)]
    assert not hits, "\n".join(hits)
