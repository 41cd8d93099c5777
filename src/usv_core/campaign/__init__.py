"""Campaigns: Monte Carlo experiments of paired runs (spec -> runs on Ray -> results store ->
statistics). spec.py: the spec and its expansion; execute.py: one run, core or graph;
runner.py: the Ray engine; store.py: the SQLite results; check.py: core versus graph;
stats.py: paired statistics with bootstrap intervals."""
