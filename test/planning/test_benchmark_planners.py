"""scripts/benchmark_planners.py's S1 options: map sets of the families, the termination rules,
the per-run time guard, L* and the excess in every row, the report of one or more CSVs; and the
report's statistics (usv_core.report.planner_benchmark): pairing, intervals, verdicts."""
import csv
import importlib.util
import math
import sys
from pathlib import Path

import pytest

from usv_core.campaign.stats import Interval
from usv_core.report.planner_benchmark import (PAPER_CLAIMS, map_sets, normalise, paired, read_runs,
                                               report, verdict)

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("benchmark_planners", REPO / "scripts" / "benchmark_planners.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module          # dataclasses look their module up there
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop(spec.name, None)


def test_map_sets_are_parsed_in_order_without_repeats(bench):
    assert bench.parse_map_sets("open:0-2,maze:5,corridor:3-4,maze:5") == [
        ("open", 0), ("open", 1), ("open", 2), ("maze", 5), ("corridor", 3), ("corridor", 4)]


@pytest.mark.parametrize("text,match", [
    ("forest:0-3", "family one of open, clutter, corridor, maze"),
    ("maze", "expected <family>:<seed>"),
    ("maze:a-3", "seeds must be"),
    ("maze:-3", "seeds must be"),
    ("maze:5-2", "last seed 2 < first seed 5"),
    ("maze:\u00b2", "seeds must be"),
])
def test_bad_map_sets_are_refused_naming_the_part(bench, text, match):
    with pytest.raises(ValueError, match=match):
        bench.parse_map_sets(text)


@pytest.mark.parametrize("args,match", [
    (["--s1-maps", "forest:1"], "forest:1"),
    (["--terminations", "first,forever"], "forever"),
    (["--run-time-limit", "0"], "run-time-limit"),
    (["--report", "/no/such.csv"], "no such CSV"),
])
def test_bad_options_exit_with_the_problem_named(bench, args, match, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        bench.main(["--suites", "S1", "--no-ompl", "--out", str(tmp_path), *args])
    assert exc.value.code == 2 and match in capsys.readouterr().err


def _csv(tmp_path):
    return next(tmp_path.glob("planners_*.csv"))


def test_first_solution_and_anytime_runs_record_l_star_and_the_excess(bench, tmp_path, capsys):
    assert bench.main(["--suites", "S1", "--s1-maps", "corridor:40", "--terminations", "first,samples",
                       "--budgets", "1500", "--planners", "rrt_star,kino_rrt_star_smart", "--no-ompl",
                       "--run-time-limit", "60", "--out", str(tmp_path)]) == 0
    rows = read_runs([_csv(tmp_path)])
    assert {(r["planner"], r["budget_kind"]) for r in rows} == {
        (p, k) for p in ("rrt_star", "kino_rrt_star_smart") for k in ("first", "samples")}
    for r in rows:
        assert r["map"] == "benchmark:corridor:40" and r["family"] == "corridor" and r["seed"] == 41
        assert r["lstar_m"] > r["line_m"] > 600 and 0 < r["lstar_error_m"] < 2
        assert r["solved"] and r["excess"] == pytest.approx(r["length_m"] / r["lstar_m"] - 1)
        assert r["excess"] > -0.002           # L* is a lower bound (within its error)
        assert r["termination"] == "ITERATIONS"
    first = {r["planner"]: r for r in rows if r["budget_kind"] == "first"}
    anytime = {r["planner"]: r for r in rows if r["budget_kind"] == "samples"}
    for p in first:   # the Break stops the growth early; the anytime tree uses every sample
        assert first[p]["iterations"] < anytime[p]["iterations"] == 1500
    text = (tmp_path / _csv(tmp_path).name.replace(".csv", ".md")).read_text()
    assert "## S1 corridor: first solution" in text and "L\\* / straight line" in text
    assert "load average" in text and "--s1-maps corridor:40" in text


def test_the_time_guard_cuts_a_run_and_the_report_counts_it(bench, tmp_path):
    assert bench.main(["--suites", "S1", "--s1-maps", "maze:40", "--terminations", "samples",
                       "--budgets", "100000", "--planners", "rrt_star", "--no-ompl",
                       "--run-time-limit", "0.3", "--out", str(tmp_path)]) == 0
    (row,) = read_runs([_csv(tmp_path)])
    assert row["termination"] == "DEADLINE" and row["iterations"] < 100000
    text = (tmp_path / _csv(tmp_path).name.replace(".csv", ".md")).read_text()
    line = next(x for x in text.splitlines() if x.startswith("| 100000 | RRT"))
    assert line.rstrip().endswith("| 1 |")      # cut by the time guard


def test_report_of_several_csvs_pools_them(bench, tmp_path, capsys):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    for path, kind in ((a, "first"), (b, "samples")):
        _write(path, [_row("benchmark:maze:1", "maze", p, kind, 1.0) for p in ("kino_rrt_star_smart", "rrt_star")])
    assert bench.main(["--report", str(a), str(b)]) == 0
    out = capsys.readouterr().out
    assert "## S1 maze: first solution" in out and "## S1 maze: anytime" in out and "a.csv, b.csv" in out


# --- the statistics -------------------------------------------------------------------------------------
def _row(map_url, family, planner, kind, length, solved=True, budget=5000, seed=1, time_s=1.0, cost=None):
    return {"suite": "S1", "map": map_url, "family": family, "planner": planner, "budget_kind": kind,
            "budget": budget, "seed": seed, "solved": solved, "time_s": time_s, "length_m": length,
            "cost": length if cost is None else cost, "tpbvp_calls": 0, "iterations": 10, "termination": "ITERATIONS",
            "lstar_m": 100.0, "lstar_error_m": 0.1, "line_m": 90.0, "excess": length / 100.0 - 1}


def _write(path, rows):
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def test_pairs_are_by_map_and_seed_over_the_maps_both_solved():
    mine = [normalise(_row(f"m{i}", "maze", "kino_rrt_star_smart", "first", 100 + i)) for i in range(6)]
    theirs = [normalise(_row(f"m{i}", "maze", "kino_rrt_star", "first", 200 + 5 * (i % 3), solved=i != 5))
              for i in range(6)]
    iv, med = paired(mine, theirs, "length")
    assert iv.n == 5 and iv.estimate == pytest.approx(sum(range(100, 105)) / (200 + 205 + 210 + 200 + 205))
    assert iv.low < iv.estimate < iv.high < 0.53 and med == pytest.approx(100 / 200)   # of 0.5, 0.493, 0.486, 0.515, 0.507
    assert paired(mine, [], "length")[0].n == 0


@pytest.mark.parametrize("low,high,expected", [
    (0.70, 0.85, "direction holds, size as claimed"),
    (0.50, 0.70, "direction holds, size larger than claimed"),
    (0.85, 0.95, "direction holds, size smaller than claimed"),
    (0.90, 1.05, "not shown (interval contains 1)"),
    (1.02, 1.10, "does not hold (reversed)"),
    (math.nan, math.nan, "not evaluable"),
])
def test_verdict_follows_the_preregistered_rule(low, high, expected):
    assert verdict(Interval(0.5 * (low + high), low, high, 30), 0.795) == expected


def test_paper_claims_are_table_1_at_5000_samples():
    assert PAPER_CLAIMS[("kino_rrt_star", "length")] == pytest.approx(1 - 0.2048, abs=5e-4)
    assert PAPER_CLAIMS[("kino_rrt_star", "cost")] == pytest.approx(1 - 0.2959, abs=5e-4)
    assert PAPER_CLAIMS[("kino_rrt_star", "time")] == pytest.approx(1 - 0.3134, abs=5e-4)
    assert PAPER_CLAIMS[("rrt_star_smart", "length")] == pytest.approx(1 - 0.0298, abs=5e-4)


def test_sets_pool_the_constrained_families_and_keep_open_apart():
    rows = [normalise(_row(f"benchmark:{f}:1", f, "rrt_star", "first", 100)) for f in ("clutter", "corridor", "maze")]
    rows.append(normalise(_row("benchmark:1", "open", "rrt_star", "first", 100)))
    sets = map_sets(rows)
    assert list(sets) == ["S1 constrained (clutter + corridor + maze)", "S1 clutter", "S1 corridor", "S1 maze",
                          "S1 open"]
    assert len(sets["S1 constrained (clutter + corridor + maze)"]) == 3 and len(sets["S1 open"]) == 1


def test_claims_table_reports_the_primary_cell_with_interval_and_verdict():
    rows = []
    for i in range(8):
        rows += [normalise(_row(f"benchmark:maze:{i}", "maze", "kino_rrt_star_smart", "first", 80 + i, time_s=0.5)),
                 normalise(_row(f"benchmark:maze:{i}", "maze", "kino_rrt_star", "first", 100 + i % 3, time_s=1.0)),
                 normalise(_row(f"benchmark:maze:{i}", "maze", "rrt_star_smart", "first", 81 + i, time_s=0.4))]
    text = "\n".join(report(rows, ["# test"]))
    line = next(x for x in text.splitlines() if "length vs Kino-RRT" in x and x.startswith("| S1 constrained"))
    assert "| first, 5000 |" in line and "| 8 |" in line and "direction holds" in line
    assert "time vs Kino-RRT" in text and "length vs RRT\\*-smart" in text


def test_ompl_runs_pair_with_the_proposed_planners_run_on_the_same_map():
    """OMPL's runs carry its one global seed, the proposed planner's the map's planner seed."""
    mine = [normalise(_row(f"m{i}", "maze", "kino_rrt_star_smart", "seconds", 100 + i, budget=1, seed=i + 1))
            for i in range(5)]
    theirs = [normalise(_row(f"m{i}", "maze", "ompl_rrtstar", "seconds", 110 + i % 2, budget=1, seed=1))
              for i in range(5)]
    iv, _ = paired(mine, theirs, "length")
    assert iv.n == 5 and iv.estimate == pytest.approx(510 / 552)


def test_ratios_pair_runs_of_the_same_budget():
    rows = [normalise(_row("benchmark:maze:1", "maze", p, "first", 100, budget=k, seed=s))
            for p in ("kino_rrt_star_smart", "kino_rrt_star") for k in (2500, 5000) for s in range(4)]
    text = "\n".join(report(rows, ["# test"]))
    section = text.split("K = iteration cap, 2500")[1].split("## ")[0]
    assert section.count("| proposed / Kino-RRT") == 1 and "| proposed / Kino-RRT\\* | 4 |" in section
