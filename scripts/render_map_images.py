#!/usr/bin/env python3
"""Render the rasterised Homer harbour chart, raw and inflated, for the README.

    source scripts/env.sh && python scripts/render_map_images.py [--out docs/images]

Writes homer_harbour_raw_inflated.png: left the raw chart as /map carries it, right the map
inflated by the vessel's hull radius + safety margin (vessel.yaml) as the planner uses it, with
the scenario's start and goal.
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # house rule; no ROS used here


def main(argv=None) -> int:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from usv_core.maps.inflation import inflate
    from usv_core.maps.scenario import load_scenario
    from usv_core.vessel import load_vessel_config

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs" / "images"))
    parser.add_argument("--scenario", default="homer_harbour")
    args = parser.parse_args(argv)

    sc = load_scenario(args.scenario)
    chart = sc.load_chart()
    hull = load_vessel_config().hull
    raw = chart.map
    grown = inflate(raw, hull.radius, hull.safety_margin)
    w, h = raw.size_m
    extent = (0.0, w, 0.0, h)

    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2), sharey=True)
    water = np.array([0.85, 0.93, 1.0])
    for ax, title, occ in ((axes[0], "raw chart (/map)", raw),
                           (axes[1], f"inflated by {hull.radius:g} m hull + {hull.safety_margin:g} m "
                                     f"margin (/map_inflated)", grown)):
        img = np.ones(raw.occupied.shape + (3,)) * water
        if occ is grown:
            img[grown.occupied & ~raw.occupied] = (0.95, 0.55, 0.2)
        img[raw.occupied] = (0.15, 0.15, 0.15)
        ax.imshow(img, origin="lower", extent=extent, interpolation="nearest")
        ax.plot(*sc.start[:2], "o", color="tab:green", ms=8, label="start")
        ax.plot(*sc.goal, "*", color="tab:red", ms=13, label="goal")
        ax.add_patch(plt.Circle(sc.goal, sc.goal_radius, fill=False, color="tab:red"))
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("x east (m)")
        ax.set_xlim(0, w)
        ax.set_ylim(0, h)
    axes[0].set_ylabel("y north (m)")
    axes[0].legend(loc="lower right", fontsize=8)
    # zoom of the inflated map around the harbour entrance
    inset = axes[1].inset_axes([0.58, 0.05, 0.4, 0.4])
    zoom = (650.0, 1000.0, 1000.0, 1300.0)   # x0, x1, y0, y1 in m
    img = np.ones(raw.occupied.shape + (3,)) * water
    img[grown.occupied & ~raw.occupied] = (0.95, 0.55, 0.2)
    img[raw.occupied] = (0.15, 0.15, 0.15)
    inset.imshow(img, origin="lower", extent=extent, interpolation="nearest")
    inset.set_xlim(zoom[0], zoom[1])
    inset.set_ylim(zoom[2], zoom[3])
    inset.set_xticks([])
    inset.set_yticks([])
    axes[1].indicate_inset_zoom(inset, edgecolor="k")
    lat0, lon0 = chart.projection.lat0, chart.projection.lon0
    fig.suptitle(f"NOAA ENC US5AK5SI (Homer Harbor): {w:.0f} x {h:.0f} m at {raw.resolution:g} m/cell, "
                 f"safety depth {sc.options.safety_depth:g} m; map (0, 0) = {lat0:.4f} N "
                 f"{-lon0:.4f} W (local ENU tangent plane)", fontsize=10)
    fig.tight_layout()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "homer_harbour_raw_inflated.png"
    fig.savefig(path, dpi=90, bbox_inches="tight")
    print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
