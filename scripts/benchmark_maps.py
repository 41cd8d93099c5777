#!/usr/bin/env python3
"""Benchmark: time and peak memory to load and rasterise the Homer harbour window.

    source scripts/env.sh && python scripts/benchmark_maps.py [--repeats 5] [--resolutions 2 1]

Each resolution runs in its own Python process (so peak RSS is its own): the scenario's ENC cell
is read, projected and rasterised `--repeats` times; the script prints the wall time of the whole
load_enc() call (first, median, max), of its three steps (read / project / rasterise, median),
of inflating the result by hull radius + safety margin (the planner's step, for reference), the
Python-side peak allocation of one load (tracemalloc, includes numpy arrays) and the process's
peak RSS (includes the interpreter, numpy, shapely and GDAL). Target: <= 2 s at 2 m.
Timings depend on the machine's load: re-run on a quiet machine for reference figures.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
import tracemalloc

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # house rule; no ROS used here

TARGET_S_AT_2M = 2.0


def _one(resolution: float, repeats: int, scenario: str) -> dict:
    """Measure in this process (called in a child)."""
    import dataclasses

    from usv_core.maps import enc
    from usv_core.maps.inflation import inflate
    from usv_core.maps.raster import grid_shape
    from usv_core.maps.scenario import load_scenario
    from usv_core.vessel import load_vessel_config

    sc = load_scenario(scenario)
    opts = dataclasses.replace(sc.options, resolution=resolution)
    hull = load_vessel_config().hull
    rss_before_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    totals, steps, inflations = [], {"read": [], "project": [], "rasterise": []}, []
    occ = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        chart = enc.load_enc(sc.chart, opts)
        totals.append(time.perf_counter() - t0)
        occ = chart.map
        # the same three steps, timed one by one
        window = opts.window
        margin = opts.point_obstacle_radius + opts.line_obstacle_width + 2.0 * opts.resolution
        t0 = time.perf_counter()
        names = enc._list_layers(sc.chart)
        coverage = enc._read_coverage(sc.chart, names)
        layers = enc.read_chart_layers(sc.chart, names, window.lonlat_bbox(margin), coverage)
        t1 = time.perf_counter()
        projected = enc.project_to_window(layers, window, margin)
        t2 = time.perf_counter()
        enc.rasterise_chart(projected, grid_shape(window.width, window.height, resolution), opts)
        t3 = time.perf_counter()
        steps["read"].append(t1 - t0)
        steps["project"].append(t2 - t1)
        steps["rasterise"].append(t3 - t2)
        t0 = time.perf_counter()
        inflate(chart.map, hull.radius, hull.safety_margin)
        inflations.append(time.perf_counter() - t0)
    tracemalloc.start()
    enc.load_enc(sc.chart, opts)
    traced_peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return {
        "resolution_m": resolution, "cells": occ.width * occ.height, "width": occ.width,
        "height": occ.height, "blocked_fraction": float(occ.occupied.mean()),
        "load_s": totals, "steps_median_s": {k: statistics.median(v) for k, v in steps.items()},
        "inflate_median_s": statistics.median(inflations),
        "python_peak_mb": traced_peak / 1e6,
        "rss_before_mb": rss_before_kb / 1024.0,
        "rss_peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Time and memory of the harbour chart rasterisation")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--resolutions", type=float, nargs="+", default=[2.0, 1.0])
    parser.add_argument("--scenario", default="homer_harbour")
    parser.add_argument("--one", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.one is not None:
        print(json.dumps(_one(args.one, args.repeats, args.scenario)))
        return 0

    print(f"# map benchmark: scenario {args.scenario}, {args.repeats} repeats per resolution")
    print(f"# {platform.node()}: {os.cpu_count()} CPUs, Python {platform.python_version()}, "
          f"load average {os.getloadavg()[0]:.2f}")
    header = (f"{'res (m)':>7} {'cells':>10} {'first (s)':>9} {'median (s)':>10} {'max':>6} "
              f"{'read':>6} {'project':>7} {'raster':>6} {'inflate':>7} {'py peak (MB)':>12} "
              f"{'RSS before/peak (MB)':>20}")
    print(header)
    ok = True
    for res in args.resolutions:
        out = subprocess.run([sys.executable, __file__, "--one", str(res), "--repeats",
                              str(args.repeats), "--scenario", args.scenario],
                             capture_output=True, text=True, check=True)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        median = statistics.median(r["load_s"])
        s = r["steps_median_s"]
        print(f"{res:>7g} {r['cells']:>10,} {r['load_s'][0]:>9.3f} {median:>10.3f} "
              f"{max(r['load_s']):>6.3f} {s['read']:>6.3f} {s['project']:>7.3f} "
              f"{s['rasterise']:>6.3f} {r['inflate_median_s']:>7.3f} {r['python_peak_mb']:>12.1f} "
              f"{r['rss_before_mb']:>9.1f} / {r['rss_peak_mb']:>8.1f}")
        if res == 2.0:
            ok = max(r["load_s"]) <= TARGET_S_AT_2M
    print(f"# target: load + rasterise <= {TARGET_S_AT_2M} s at 2 m (every run, the first "
          f"included): {'met' if ok else 'NOT met'}")
    print("# first = the process's first load (GDAL driver and lazy imports warm up); median and max "
          "over all runs; read/project/raster/inflate = medians of the steps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
