#!/usr/bin/env python3
"""Speed of the recorded node graph and of the core closed loop, optionally against another checkout.

    python scripts/benchmark_graph.py [--baseline PATH] [--repeats N] [--cases ...] [--controllers ...]

Cases (each once per controller and repeat):
* graph-s3: `scripts/run_scenario.sh s3 <controller> --duration 200` of the checkout measured
  (recorder, fault_injector, lock-step plant_simulator, controller; as that checkout's script
  starts them: the loop in one container process, or each node its own process, as with
  `--separate-processes`, which is passed to the new checkout only);
* graph-s5: `scripts/run_scenario.sh s5 <controller> --duration 300`: the first 300 s of tracking
  of the harbour mission (map_loader, planner with seed 7, so the same plan every run; the fault
  at y >= 880 m comes much later, so the slice is fault-free tracking of the planned path);
* core-s3 / core-s5: the same specs in usv_core.control.closed_loop (TrackingController +
  PlantSimulator, no ROS), run by the checkout's own venv; core-s5 tracks the plan of that
  checkout's latest graph-s5 run (its bag's /usv/reference_path) against its chart.

Measured for a graph case, over the tracking window (from the controller's "answering odometry"
log line to the plant's "max_sim_time ... reached" line, which it writes before its end-of-run
wait; a plant that says it waited "within N s" before that line has N subtracted): the real-time
factor (sim s per wall s), the wall time per control step (0.1 s of sim time), each node
process's CPU seconds per sim second (utime + stime from /proc/<pid>/stat, sampled every 0.1 s;
the container's under `container`), the controller's CPU per step divided by its median MPC solve
time (from the bag's /controller/status; a controller in its own process only), and the bag's
message count per topic. For a core
case: the same wall figures for the loop alone (the controller's build excluded), its CPU time per
step (less sensitive than wall time to other jobs on the machine) and, for S3, the command
sequence, so that `--baseline` can check it (max |new - baseline| in N).

With `--baseline PATH` (a worktree of another commit, set up with its scripts/setup.sh) the two
checkouts run alternately (new, baseline, new, baseline ...) in one invocation, each with its own
venv and scripts, and the table gives new / baseline per metric as min / median / max over the
pairs. Runs go to a temporary directory (removed unless --keep). The machine (nproc, load
average at start and end) is printed with the results.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONTROL_PERIOD = 0.1  # s, the scenarios' control period
SPECS = {"s3": 200.0, "s5": 300.0}  # sim seconds per scenario
NODES = ("controller", "plant_simulator", "recorder", "fault_injector", "map_loader", "planner", "container")
CLK_TCK = os.sysconf("SC_CLK_TCK")
TRACKING_STARTED = "answering odometry"
TRACKING_ENDED = re.compile(r"max_sim_time \S+ s reached after[^\n]*?(?:within ([0-9.]+) s)?\); stopping")
# Variables of an activated environment (ours or the caller's) that must not leak into a checkout's run.
ENV_DROP = ("VIRTUAL_ENV", "PYTHONPATH", "PYTHONHOME", "AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH",
            "COLCON_PREFIX_PATH", "LD_LIBRARY_PATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE", "USV_ROOT",
            "ROS_DOMAIN_ID", "ROS_PACKAGE_PATH", "ROS_DISTRO", "ROS_VERSION", "ROS_PYTHON_VERSION")

# Runs inside the measured checkout's venv: its own usv_core, its own fault API.
CORE_DRIVER = r'''
import dataclasses, inspect, json, sys, time
import numpy as np, yaml
from usv_core.control import closed_loop
from usv_core.control.controller import ControllerConfig, TrackingController
from usv_core.control.reference import StraightLine
from usv_core.fault_schedule import parse_schedule
from usv_core.plant import PlantSimulator
from usv_core.vessel import load_vessel_config

root, scenario, mode, duration, run_dir, out, solver = sys.argv[1:8]
cfg = yaml.safe_load(open(f"{root}/config/{scenario}.yaml"))
section = lambda name: (cfg.get(name) or {}).get("ros__parameters") or {}
vessel = load_vessel_config()
ref = section("controller").get("reference") or {}
chart = None
if ref.get("source") == "line":
    path = StraightLine(ref.get("line_origin", [0.0, 0.0]), float(ref.get("line_heading", 0.0)))
else:
    from usv_core.report.rundata import load_run
    run = load_run(run_dir)
    path, chart = run.reference_path(), run.chart
schedule = list(section("fault_injector").get("schedule") or [])
params = inspect.signature(closed_loop.run_closed_loop).parameters
if "fault_event" in params:  # FaultEvent(fault, trigger): the fault applies at the trigger's step
    (entry,) = parse_schedule(schedule, vessel.thrusters)
    kwargs = {"fault_event": closed_loop.FaultEvent(
        entry.fault, lambda t, s: entry.trigger.holds({"t": t, "x": s[0], "y": s[1]}))}
else:  # a FaultInjector (schedule + activation delay), as the fault_injector node runs it
    from usv_core.fault_schedule import FaultInjectorConfig
    kwargs = {"injector": FaultInjectorConfig(schedule=tuple(schedule)).injector(vessel.thrusters)}
t0 = time.perf_counter()
config = ControllerConfig(mode=mode)
if solver:  # another mpc.solver than the default (the new checkout only)
    config = dataclasses.replace(config, mpc=dataclasses.replace(config.mpc, solver=solver))
controller = TrackingController(vessel, config)
controller.set_path(path)
plant = PlantSimulator(vessel, section("plant_simulator")["initial_state"], occupancy=chart)
t1, c1 = time.perf_counter(), time.process_time()
log = closed_loop.run_closed_loop(controller, plant, float(duration), 0.1, **kwargs)
t2, c2 = time.perf_counter(), time.process_time()
np.save(out, log.command)
solve = np.array([o.solve_time for o in log.outputs])
print(json.dumps({"build_s": t1 - t0, "loop_s": t2 - t1, "loop_cpu_s": c2 - c1, "steps": len(log.t),
                  "fault_time": log.fault_time, "solve_p50_ms": float(np.median(solve) * 1e3)}))
'''


class BenchError(RuntimeError):
    pass


def clean_env() -> dict:
    """The caller's environment without any activated venv / ROS prefix: each checkout's scripts
    and venv set their own."""
    env = {k: v for k, v in os.environ.items() if k not in ENV_DROP}
    keep = [p for p in env.get("PATH", "/usr/bin:/bin").split(":")
            if p and not p.endswith(("/.venv/bin", "/scripts/bin"))]
    env["PATH"] = ":".join(keep)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def processes() -> dict[int, tuple[int, str, float]]:
    """pid -> (ppid, node executable or '', CPU s) of every process."""
    out = {}
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            stat = Path(entry.path, "stat").read_text()
            argv = Path(entry.path, "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        name = ""
        for arg in argv[:3]:
            base = os.path.basename(arg.decode(errors="replace"))
            if base in NODES and "/lib/" in arg.decode(errors="replace"):
                name = base
                break
        out[int(entry.name)] = (int(fields[1]), name, (int(fields[11]) + int(fields[12])) / CLK_TCK)
    return out


def descendants(root: int, table) -> set[int]:
    found, todo = set(), [root]
    while todo:
        p = todo.pop()
        for pid, (ppid, _, _) in table.items():
            if ppid == p and pid not in found:
                found.add(pid)
                todo.append(pid)
    return found


def run_graph(checkout: Path, scenario: str, controller: str, out: Path, separate: bool = False) -> dict:
    duration = SPECS[scenario]
    cmd = [str(checkout / "scripts/run_scenario.sh"), scenario, controller, "--duration", str(duration),
           "--out", str(out), "--no-metrics"] + (["--separate-processes"] if separate else [])
    log = out.parent / f"{out.name}.log"
    started = time.perf_counter()
    with open(log, "w") as f:
        proc = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, env=clean_env(),
                                cwd=checkout, start_new_session=True)
    cpu: dict[str, float] = {}     # node -> latest CPU s
    cpu0: dict[str, float] = {}    # node -> CPU s when tracking started
    t_start, t_end = None, None
    ctrl_log, plant_log = out / "logs/controller.log", out / "logs/plant.log"
    loop_log = out / "logs/loop.log"   # the loop's nodes in one container process (that checkout's script)
    try:
        while proc.poll() is None:
            table = processes()
            for pid in descendants(proc.pid, table):
                name = table[pid][1]
                if name:
                    cpu[name] = table[pid][2]
            if loop_log.exists():
                ctrl_log = plant_log = loop_log
            if t_start is None and ctrl_log.exists() and TRACKING_STARTED in ctrl_log.read_text(errors="replace"):
                t_start, cpu0 = time.perf_counter(), dict(cpu)
            if t_start is not None and t_end is None:
                # the end of tracking: the plant's "max_sim_time ... reached" line (less the wall
                # time it says it waited for its readers' acknowledgements, if it says so)
                done = TRACKING_ENDED.search(plant_log.read_text(errors="replace")) if plant_log.exists() else None
                if done:
                    t_end, cpu_end = time.perf_counter() - float(done.group(1) or 0.0), dict(cpu)
            time.sleep(0.1)
    except BaseException:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait()
        raise
    total = time.perf_counter() - started
    if proc.returncode != 0 or t_start is None or t_end is None:
        tail = "".join(log.read_text(errors="replace").splitlines(True)[-12:])
        raise BenchError(f"{' '.join(cmd)} failed (exit {proc.returncode}); last lines of {log}:\n{tail}")
    wall = t_end - t_start
    steps = duration / CONTROL_PERIOD
    result = {"wall_per_sim_s": wall / duration, "rtf": duration / wall, "step_ms": wall / steps * 1e3,
              "total_wall_s": total}
    for name in cpu_end:
        result[f"cpu_per_sim_s:{name}"] = (cpu_end[name] - cpu0.get(name, 0.0)) / duration
    result.update(bag_figures(out, result.get("cpu_per_sim_s:controller", math.nan) * CONTROL_PERIOD))
    return result


def bag_figures(run_dir: Path, controller_cpu_per_step: float) -> dict:
    """The controller's median solve time and CPU per step / solve, and messages per topic."""
    sys.path.insert(0, str(ROOT / "src"))
    from usv_core.recording.reader import BagReader
    from usv_core.report.rundata import load_run
    run = load_run(run_dir)
    solve = statistics.median(run.status[:, 1]) if len(run.status) else float("nan")
    with BagReader(run_dir / "bag") as bag:
        counts = {name: t.message_count for name, t in bag.topics().items()}
    out = {"solve_p50_ms": solve * 1e3}
    if not math.isnan(controller_cpu_per_step):
        out["controller_cpu_per_solve"] = controller_cpu_per_step / solve
    out.update({f"messages:{t}": float(n) for t, n in sorted(counts.items())})
    return out


def run_core(checkout: Path, scenario: str, controller: str, out: Path, s5_run: Path | None,
             solver: str = "") -> dict:
    if scenario == "s5" and s5_run is None:
        raise BenchError("core-s5 tracks the plan of a graph-s5 run: include graph-s5 in --cases")
    python = checkout / ".venv/bin/python"
    cmd = [str(python), "-c", CORE_DRIVER, str(checkout), scenario, controller, str(SPECS[scenario]),
           str(s5_run or ""), str(out), solver]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=clean_env(), cwd=checkout)
    if proc.returncode != 0:
        raise BenchError(f"core loop in {checkout} failed:\n{proc.stderr[-2000:]}")
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    duration = SPECS[scenario]
    return {"wall_per_sim_s": r["loop_s"] / duration, "rtf": duration / r["loop_s"],
            "step_ms": r["loop_s"] / r["steps"] * 1e3, "cpu_step_ms": r["loop_cpu_s"] / r["steps"] * 1e3,
            "loop_s": r["loop_s"], "build_s": r["build_s"],
            "solve_p50_ms": r["solve_p50_ms"]}


def machine() -> str:
    load = os.getloadavg()
    return f"nproc {os.cpu_count()}, load average {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f}"


def commit(checkout: Path) -> str:
    r = subprocess.run(["git", "-C", str(checkout), "log", "-1", "--format=%h"], capture_output=True, text=True)
    dirty = subprocess.run(["git", "-C", str(checkout), "diff", "--quiet", "HEAD"]).returncode != 0
    return (r.stdout.strip() or "?") + (" (with local changes)" if dirty else "")


def fmt(v: float) -> str:
    return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"


def main(argv=None) -> int:
    venv_python = ROOT / ".venv/bin/python"
    if Path(sys.prefix).resolve() != (ROOT / ".venv").resolve() and venv_python.exists():
        os.execv(venv_python, [str(venv_python), __file__] + (argv if argv is not None else sys.argv[1:]))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, help="another checkout (set up) to run alternately")
    ap.add_argument("--repeats", type=int, default=1, help="runs per case and checkout (default 1)")
    ap.add_argument("--cases", nargs="+", default=["graph-s3", "graph-s5", "core-s3", "core-s5"],
                    choices=["graph-s3", "graph-s5", "core-s3", "core-s5"])
    ap.add_argument("--controllers", nargs="+", default=["rbf_ftc", "traditional"],
                    choices=["traditional", "rbf", "rbf_ftc"])
    ap.add_argument("--solver", default="", help="core cases: this mpc.solver in the new checkout "
                    "(e.g. gn_rti_compiled; default: the checkout's default)")
    ap.add_argument("--separate-processes", action="store_true", help="graph cases: the new checkout's "
                    "loop with each node its own process (run_scenario.sh --separate-processes)")
    ap.add_argument("--json", type=Path, help="write every run's figures here")
    ap.add_argument("--keep", action="store_true", help="keep the run directories")
    ap.add_argument("--all-metrics", action="store_true", help="print every metric (message counts too)")
    args = ap.parse_args(argv)
    checkouts = [("new", ROOT)] + ([("baseline", args.baseline.resolve())] if args.baseline else [])
    for _, c in checkouts:
        if not (c / ".venv/bin/python").exists() or not (c / "scripts/run_scenario.sh").exists():
            print(f"benchmark_graph.py: {c} is not a set-up checkout (run its scripts/setup.sh)", file=sys.stderr)
            return 2
    # graph-s5 before core-s5 (which needs its plan)
    order = sorted(args.cases, key=["graph-s3", "graph-s5", "core-s3", "core-s5"].index)
    work = Path(tempfile.mkdtemp(prefix="benchmark_graph-"))
    print(f"# benchmark_graph: {', '.join(f'{n} = {c} at {commit(c)}' for n, c in checkouts)}; "
          f"{args.repeats} repeat(s); {machine()} at start; runs in {work}")
    results: dict[tuple, dict[str, list]] = {}  # (case, controller, checkout) -> metric -> values
    commands: dict[tuple, list] = {}
    s5_runs: dict[str, Path] = {}
    try:
        for rep in range(args.repeats):
            for case in order:
                kind, scenario = case.split("-")
                for ctrl in args.controllers:
                    for label, checkout in checkouts:
                        out = work / f"{case}-{ctrl}-{label}-{rep}"
                        t0 = time.perf_counter()
                        if kind == "graph":
                            r = run_graph(checkout, scenario, ctrl, out, args.separate_processes and label == "new")
                            if scenario == "s5":
                                s5_runs[label] = out
                        else:
                            r = run_core(checkout, scenario, ctrl, out.with_suffix(".npy"), s5_runs.get(label),
                                         args.solver if label == "new" else "")
                            if scenario == "s3":
                                import numpy as np
                                commands.setdefault((case, ctrl, label), []).append(np.load(out.with_suffix(".npy")))
                        print(f"  {case:8s} {ctrl:11s} {label:8s} run {rep + 1}: {r['rtf']:6.1f}x real time, "
                              f"{r['step_ms']:.3f} ms/step ({time.perf_counter() - t0:.0f} s)", flush=True)
                        for k, v in r.items():
                            results.setdefault((case, ctrl, label), {}).setdefault(k, []).append(v)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    print(f"# done; {machine()} at the end")
    report(results, commands, checkouts, args)
    if args.json:
        args.json.write_text(json.dumps({"machine": machine(), "checkouts": {n: str(c) for n, c in checkouts},
                                         "results": {" ".join(k): v for k, v in results.items()}}, indent=1))
    return 0


def report(results, commands, checkouts, args) -> None:
    """One row per case / controller / metric: the new checkout's median; with a baseline, its
    median and new / baseline as min / median / max over the A-B pairs."""
    base = len(checkouts) > 1
    head = f"{'case':8s} {'controller':11s} {'metric':34s} {'new':>9s}"
    if base:
        head += f" {'baseline':>9s} {'ratio min':>9s} {'median':>7s} {'max':>7s}"
    print(head)
    for (case, ctrl, label), metrics in results.items():
        if label != "new":
            continue
        for metric, values in metrics.items():
            if metric.startswith("messages:") and not args.all_metrics:
                continue
            row = f"{case:8s} {ctrl:11s} {metric:34s} {fmt(statistics.median(values)):>9s}"
            other = results.get((case, ctrl, "baseline"), {}).get(metric)
            if base and other:
                ratios = [a / b for a, b in zip(values, other) if b]
                row += f" {fmt(statistics.median(other)):>9s}"
                if ratios:
                    row += f" {min(ratios):9.3f} {statistics.median(ratios):7.3f} {max(ratios):7.3f}"
            print(row)
    if base:
        for (case, ctrl, label), runs in commands.items():
            old = commands.get((case, ctrl, "baseline")) if label == "new" else None
            if old:
                diff = max(float(abs(a - b).max()) if a.shape == b.shape else float("inf")
                           for a, b in zip(runs, old))
                print(f"{case:8s} {ctrl:11s} commands max |new - baseline| = {diff:.3g} N "
                      f"({'equal to 1e-9 N' if diff <= 1e-9 else 'DIFFERENT'}; {len(runs[0])} steps)")
        # the recorded bag must keep its contents: message counts per topic, new vs baseline
        for (case, ctrl, label), metrics in results.items():
            other = results.get((case, ctrl, "baseline"))
            if label != "new" or not other or not case.startswith("graph"):
                continue
            topics = sorted({m for m in list(metrics) + list(other) if m.startswith("messages:")})
            # lock-step runs differ by a few republished start-up samples (/clock, /usv/odom):
            # flag a topic that is missing on one side or differs by more than 1 %
            changed = []
            for t in topics:
                a, b = statistics.median(metrics.get(t, [0])), statistics.median(other.get(t, [0]))
                if min(a, b) == 0 < max(a, b) or abs(a - b) > 0.01 * max(a, b):
                    changed.append(f"{t[9:]} {a:.0f} vs {b:.0f}")
            print(f"{case:8s} {ctrl:11s} bag: {len(topics)} topics; message counts differing by > 1 %: "
                  f"{'; '.join(changed) if changed else 'none'}")


if __name__ == "__main__":
    sys.exit(main())
