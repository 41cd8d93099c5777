#!/usr/bin/env python3
"""Benchmark: the graph's real-time factor with the live view and without it.

Alternates, in one invocation, `scripts/run_scenario.sh SCENARIO CONTROLLER --duration D` runs
  live   with --live-port 0 and a Foxglove client watching everything the layout
         config/foxglove/usv.json shows (test/foxglove/js/ws_client.mjs --summary: Foxglove's
         ws-protocol client, every message decoded), connected before the tracking starts;
  plain  the same run without the bridge;
and reads each run's tracking wall time (run.yaml wall_seconds): real-time factor = D / wall.
Every 0.5 s it also reads the cpu time of each process of the run (/proc), so that the cost of
the live view shows as cpu seconds too, which a busy machine does not blur as it blurs wall
time. Prints every pair, and min / median / max of the live / plain ratio.

    source scripts/env.sh && python scripts/benchmark_live.py [--pairs 4] [--duration 300]
        [--scenario s5] [--controller rbf_ftc] [--out DIR] [--client-nice N]
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


def layout_topics() -> list[str]:
    doc = json.loads((ROOT / "config" / "foxglove" / "usv.json").read_text())
    topics = {"/tf"}
    for panel, config in doc["configById"].items():
        topics |= set(config.get("topics", {}))
        topics |= {p["value"].split(".")[0] for p in config.get("paths", [])}
        if "topicToRender" in config:
            topics.add(config["topicToRender"])
    return sorted(topics)


def _children() -> dict[int, list[int]]:
    tree: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        tree.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    return tree


class CpuSampler(threading.Thread):
    """The largest cpu time (user + system, s) seen of every process under `roots`, by name."""

    def __init__(self, roots):
        super().__init__(daemon=True)
        self.roots, self.seen, self.running = roots, {}, True
        self.tick = os.sysconf("SC_CLK_TCK")

    def run(self):
        while self.running:
            tree, todo = _children(), [r.pid for r in self.roots() if r is not None]
            while todo:
                pid = todo.pop()
                todo += tree.get(pid, [])
                try:
                    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
                    cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
                except OSError:
                    continue
                name = next((Path(a.decode()).name for a in cmd[1:2]), "?") if cmd[0].endswith(b"python3") \
                    else Path(cmd[0].decode() or "?").name
                self.seen[pid] = (name, (int(fields[11]) + int(fields[12])) / self.tick)
            threading.Event().wait(0.5)

    def by_name(self) -> dict[str, float]:
        out: dict[str, float] = {}
        for name, cpu in self.seen.values():
            out[name] = out.get(name, 0.0) + cpu
        return out


def run(args, out: Path, live: bool) -> dict:
    """One run: its real-time factor and, live, what the client received and both sides' cpu s."""
    cmd = [str(ROOT / "scripts" / "run_scenario.sh"), args.scenario, args.controller, "--duration",
           str(args.duration), "--out", str(out), "--no-metrics"] + (["--live-port", "0"] if live else [])
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    client, lines = None, []
    sampler = CpuSampler(lambda: (proc, client))
    sampler.start()
    for line in proc.stdout:
        lines.append(line)
        m = re.search(r"live view: open Foxglove on (ws://\S+)", line)
        if m:  # the bridge is up; the plant has not started yet
            client = subprocess.Popen(["nice", "-n", str(args.client_nice), "node",
                                       str(ROOT / "test" / "foxglove" / "js" / "ws_client.mjs"), m.group(1),
                                       "--subscribe", ",".join(layout_topics()), "--summary", "--timeout", "3600"],
                                      stdout=subprocess.PIPE, text=True)
    code = proc.wait()
    sampler.running = False
    sampler.join()
    if code != 0:
        raise SystemExit("".join(lines[-30:]) + f"\nbenchmark_live.py: {' '.join(cmd)} failed")
    wall = float(yaml.safe_load((out / "run.yaml").read_text())["wall_seconds"])
    cpu = sampler.by_name()
    viewer = cpu.pop("foxglove_bridge", 0.0) + cpu.pop("node", 0.0)
    result = {"rtf": args.duration / wall, "wall": wall, "graph_cpu": sum(cpu.values()), "viewer_cpu": viewer}
    if client is not None:
        stdout, _ = client.communicate(timeout=60)
        if client.returncode != 0 or not stdout.strip():
            raise SystemExit(f"benchmark_live.py: the Foxglove client (test/foxglove/js/ws_client.mjs) failed "
                             f"with exit {client.returncode}: a live run without a watching client measures nothing")
        summary = json.loads(stdout.splitlines()[0]) if stdout.strip() else {}
        bridge = re.search(r"forwarding (\d+) messages \(([\d.]+) s cpu\)",
                           (out / "logs" / "foxglove_bridge.log").read_text())
        result.update(messages=sum(summary.get("counts", {}).values()), topics=len(summary.get("counts", {})),
                      client_cpu=summary.get("cpuSeconds", 0.0), bridge_cpu=float(bridge.group(2)) if bridge else None)
    return result


def ensure_client() -> None:
    """The client's npm packages (test/foxglove/js, pinned by its package-lock.json), as the tests install them."""
    js = ROOT / "test" / "foxglove" / "js"
    if not (js / "node_modules" / "@foxglove" / "ws-protocol").is_dir():
        print(f"benchmark_live.py: npm ci in {js}", flush=True)
        subprocess.run(["npm", "ci", "--no-audit", "--no-fund", "--ignore-scripts"], cwd=js, check=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pairs", type=int, default=4)
    ap.add_argument("--duration", type=float, default=300.0, help="sim seconds of tracking per run")
    ap.add_argument("--scenario", default="s5")
    ap.add_argument("--controller", default="rbf_ftc")
    ap.add_argument("--out", type=Path, help="keep the runs here (default: a temporary directory)")
    ap.add_argument("--client-nice", type=int, default=0, metavar="N",
                    help="run the client N nicer (a viewer that yields the CPU to the graph, as the bridge does)")
    args = ap.parse_args()
    if not 0 <= args.client_nice <= 19:
        ap.error(f"--client-nice must be 0..19 (a nicer client), got {args.client_nice}")
    ensure_client()
    base = args.out or Path(tempfile.mkdtemp(prefix="benchmark_live-"))
    print(f"live-view benchmark: {args.scenario} {args.controller}, {args.duration:g} s sim per run, "
          f"{args.pairs} pairs (live, plain), client at nice +{args.client_nice}, load {os.getloadavg()[0]:.2f}; "
          f"runs in {base}", flush=True)
    ratios = []
    for i in range(args.pairs):
        live = run(args, base / f"live-{i}", True)
        plain = run(args, base / f"plain-{i}", False)
        ratios.append(live["rtf"] / plain["rtf"])
        print(f"  pair {i + 1}: live {live['rtf']:6.2f}x  plain {plain['rtf']:6.2f}x  ratio {ratios[-1]:.3f}  "
              f"(client: {live['messages']} messages on {live['topics']} topics, {live['client_cpu']:.1f} s cpu; "
              f"bridge {live['bridge_cpu']} s cpu; rest of the run's processes {live['graph_cpu']:.1f} s cpu live, "
              f"{plain['graph_cpu']:.1f} s plain; tracking {live['wall']:.1f} / {plain['wall']:.1f} s wall; "
              f"load {os.getloadavg()[0]:.2f})", flush=True)
    print(f"  real-time factor live / plain: min {min(ratios):.3f}  median {statistics.median(ratios):.3f}  "
          f"max {max(ratios):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
