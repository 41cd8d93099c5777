#!/usr/bin/env python3
"""Run a campaign (a Monte Carlo experiment of config/campaigns/<name>.yaml) on Ray.

    scripts/run_campaign.sh SPEC [--address auto|HOST:PORT] [--num-cpus N] [--out DIR]
                                 [--retry-failed] [--check N] [--first K] [--dry-run]

SPEC: config/campaigns/<name>.yaml or its name. Without --address a local Ray instance is
started (on 127.0.0.1, with --num-cpus CPUs, default all); with one the campaign joins that Ray
cluster. Results: DIR/results.sqlite (default runs/campaigns/<name>/), a row per run written as it
finishes; run again to resume (only runs not in the store run). --check N first runs N runs
(spread over the cells) both ways, core and graph, and compares their commands and metrics.
--first K runs only the first K replicates of every cell (a subset announced before running: the
same run ids and seeds, so a later run without it completes the campaign in the same store).
--dry-run validates the spec and prints the expansion without running anything.
At the end the store is exported to DIR/results.csv and DIR/results.parquet.
"""
from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from usv_core.campaign.spec import CampaignError, load_spec
from usv_core.campaign.store import ResultStore

ROOT = Path(__file__).resolve().parents[1]


def spec_path(name: str) -> Path:
    path = Path(name)
    return path if path.suffix in (".yaml", ".yml") else ROOT / "config" / "campaigns" / f"{name}.yaml"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("spec")
    ap.add_argument("--address", default=None, help="a Ray cluster to join: auto or HOST:PORT")
    ap.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray instance")
    ap.add_argument("--out", type=Path, default=None, help="campaign directory (default runs/campaigns/<name>)")
    ap.add_argument("--retry-failed", action="store_true", help="run the stored failures again")
    ap.add_argument("--check", type=int, default=None, metavar="N",
                    help="first run N runs both ways (core and graph) and compare them")
    ap.add_argument("--first", type=int, default=None, metavar="K",
                    help="only the first K replicates of every cell")
    ap.add_argument("--dry-run", action="store_true", help="validate and expand only")
    args = ap.parse_args(argv)
    try:
        spec = load_spec(spec_path(args.spec), ROOT)
        runs = spec.expand()
        if args.first is not None:
            if args.first < 1:
                raise CampaignError(f"--first must be at least 1 replicate, got {args.first}")
            runs = [r for r in runs if r.replicate < args.first]
    except CampaignError as exc:
        print(f"run_campaign: refused {args.spec}: {exc}", file=sys.stderr)
        return 2
    cells = len(spec.cells())
    replicates = spec.replicates if args.first is None else min(args.first, spec.replicates)
    print(f"run_campaign: {spec.name}: {len(runs)} runs ({cells} cells x {replicates} replicates"
          + (f" x {len(spec.factor(spec.paired).levels)} {spec.paired}" if spec.factor(spec.paired) else "")
          + f"), {spec.execution} execution, base {spec.base.name}, master seed {spec.master_seed}")
    if args.dry_run:
        for run in runs[:5]:
            print(f"  {run.run_id} seed {run.seed}: {run.values}")
        return 0
    out = args.out or ROOT / "runs" / "campaigns" / spec.name
    out.mkdir(parents=True, exist_ok=True)
    check = spec.check_runs if args.check is None else args.check
    if check:
        from usv_core.campaign.check import check_core_vs_graph
        report = check_core_vs_graph(spec, runs, check, ROOT, out / "check")
        (out / "check.md").write_text(report.markdown())
        print(report.markdown())
        if not report.equal:
            print("run_campaign: the core and graph runs differ (see above)", file=sys.stderr)
    from usv_core.campaign.runner import run_campaign
    # Ctrl-C / kill -INT stop the campaign even when it was started in the background of a script
    # (a shell starts those with SIGINT ignored): the store keeps every finished run.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    with ResultStore(out / "results.sqlite", spec.metrics) as store:
        store.set_campaign(spec.name, {"path": str(spec_path(args.spec)), "text": spec_path(args.spec).read_text()})
        try:
            counts = run_campaign(spec, store, ROOT, out / "runs", address=args.address, num_cpus=args.num_cpus,
                                  retry_failed=args.retry_failed, runs=runs)
        except KeyboardInterrupt:
            counts = store.counts()
            print(f"\nrun_campaign: interrupted with {counts.get('ok', 0)} ok, {counts.get('failed', 0)} failed "
                  f"stored in {out / 'results.sqlite'}; run the same command again to resume", file=sys.stderr)
            return 130
        store.export_csv(out / "results.csv")
        store.export_parquet(out / "results.parquet")
    print(f"run_campaign: {counts.get('ok', 0)} ok, {counts.get('failed', 0)} failed -> {out / 'results.sqlite'}")
    return 0 if not counts.get("failed") else 1


if __name__ == "__main__":
    sys.exit(main())
