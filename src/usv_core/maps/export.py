"""Export any map URL as a Nav2 map (YAML + PGM/PNG), raw or inflated, for RViz, Foxglove, Nav2.

    python -m usv_core.maps.export scenario:homer_harbour out/homer.yaml [--format png]
        [--inflate HULL_RADIUS SAFETY_MARGIN]
"""
from __future__ import annotations

import argparse
import sys

from usv_core.maps.errors import MapError
from usv_core.maps.inflation import inflate
from usv_core.maps.nav2_yaml import save_nav2_map
from usv_core.maps.url import load_map_url


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("url", help="map URL (see usv_core.maps.url)")
    parser.add_argument("output", help="YAML path to write; the image goes beside it")
    parser.add_argument("--format", choices=("pgm", "png"), default="pgm")
    parser.add_argument("--inflate", nargs=2, type=float, metavar=("HULL_RADIUS", "SAFETY_MARGIN"),
                        help="export the map inflated by hull radius + safety margin (m)")
    args = parser.parse_args(argv)
    try:
        loaded = load_map_url(args.url)
        occ = inflate(loaded.map, *args.inflate) if args.inflate else loaded.map
        path = save_nav2_map(occ, args.output, image_format=args.format)
    except MapError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"{path}: {loaded.description}{' (inflated)' if args.inflate else ''}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
