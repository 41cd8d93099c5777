"""Fault drills: processes started the way scripts/run_scenario.sh starts them
(`ros2 run <pkg> <exe> --ros-args --params-file config/s3.yaml ...`), on this test's own
ROS_DOMAIN_ID, watched by an in-process observer node.

* kill -9 the controller mid-run: the plant applies zero thrust after its command_timeout and
  keeps stepping; the bag (closed normally at the end) is complete up to the kill - one command
  per odometry - and holds the zero-thrust steps after it; a restarted controller takes over and
  tracking resumes (every step answered again, the surge speed back at the reference);
* kill -9 the recorder: `python -m usv_core.recording.recover` yields a valid bag whose
  odometry is the contiguous start of the run, missing at most the last 0.5 s before the kill;
* the planner asked impossible problems in a loop for 60 s stays responsive (every answer in
  its time budget, a solvable request in between always solved) and its memory stays bounded
  (RSS sampled from /proc, growth after the warm-up below a bound);
* the map_loader fed corrupt charts at run time keeps serving the previous map (/get_map and the
  latched /map for a late subscriber) and then loads the next good one.
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from nav_msgs.msg import OccupancyGrid, Odometry
from nav_msgs.srv import GetMap
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from conftest import ENC_CELL, REPO, spin_until
from usv_common.geometry import time_to_ns
from usv_common.map_msgs import map_to_grid
from usv_common.qos import CLOCK, LATCHED, RELIABLE
from usv_core.maps.nav2_yaml import save_nav2_map
from usv_core.maps.occupancy import OccupancyMap
from usv_core.recording.reader import BagReader
from usv_interfaces.msg import ControllerStatus, ThrusterCommand
from usv_interfaces.srv import LoadMap, PlanPath

S3 = REPO / "config" / "s3.yaml"
PERIOD_NS = 100_000_000
COMMAND_TIMEOUT = 0.5   # s wall, the plant's in these drills
MAX_LOSS_S = 0.5


class Proc:
    """One `ros2 run` process with its log file."""

    def __init__(self, name: str, args: list[str], env: dict, logs: Path):
        self.name, self.log_path = name, logs / f"{name}.log"
        self._log = open(self.log_path, "w")
        self.popen = subprocess.Popen(["ros2", "run", *args], env=env, stdout=self._log, stderr=subprocess.STDOUT)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def log(self) -> str:
        return self.log_path.read_text()

    def alive(self) -> bool:
        return self.popen.poll() is None

    def kill9(self) -> None:
        os.kill(self.pid, signal.SIGKILL)
        assert self.popen.wait(timeout=10) == -signal.SIGKILL

    def stop(self, timeout: float = 20.0) -> int:
        if self._log.closed:
            return self.popen.returncode
        if self.alive():
            self.popen.send_signal(signal.SIGINT)
            try:
                self.popen.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        self._log.close()
        return self.popen.returncode

    def rss_mb(self) -> float:
        for line in Path(f"/proc/{self.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
        raise AssertionError("no VmRSS")


class Graph:
    """Processes plus an observer node that timestamps (wall) what it receives."""

    def __init__(self, ctx, env, logs: Path):
        self.env, self.logs, self.procs = env, logs, {}
        self.node = Node("drill_observer", context=ctx)
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)
        self.odom: list[tuple[int, float, Odometry]] = []        # (stamp ns, wall s received, msg)
        self.actual: list[tuple[int, float, float]] = []         # (stamp ns, left, right)
        self.cmds: list[int] = []
        self.status: list[ControllerStatus] = []
        self.node.create_subscription(Odometry, "/usv/odom", lambda m: self.odom.append(
            (time_to_ns(m.header.stamp), time.monotonic(), m)), RELIABLE)
        self.node.create_subscription(ThrusterCommand, "/usv/thrust_actual", lambda m: self.actual.append(
            (time_to_ns(m.header.stamp), m.left, m.right)), RELIABLE)
        self.node.create_subscription(ThrusterCommand, "/usv/thrust_cmd", lambda m: self.cmds.append(
            time_to_ns(m.header.stamp)), RELIABLE)
        self.node.create_subscription(ControllerStatus, "/controller/status", self.status.append, RELIABLE)
        self.node.create_subscription(Clock, "/clock", lambda m: None, CLOCK)

    def start(self, name, *args) -> Proc:
        self.procs[name] = Proc(name, list(args), self.env, self.logs)
        return self.procs[name]

    def spin_until(self, predicate, timeout: float) -> bool:
        def check():
            dead = [p.name for p in self.procs.values() if not p.alive() and p.popen.returncode not in (0, -9)]
            assert not dead or predicate(), f"{dead} exited: " + " / ".join(
                self.procs[n].log()[-1500:] for n in dead)
            return predicate()
        return spin_until(self.executor, check, timeout, step=0.02)

    def sim_time(self) -> float:
        return self.odom[-1][0] * 1e-9 if self.odom else -1.0

    def close(self) -> dict[str, int]:
        """Stop every process (last started first) and return their exit codes; idempotent."""
        codes = {name: p.stop() for name, p in reversed(list(self.procs.items()))}
        if self.node is not None:
            self.executor.shutdown()
            self.node.destroy_node()
            self.node = None
        return codes


def s3_args(pkg: str, exe: str, *extra: str) -> list[str]:
    return [pkg, exe, "--ros-args", "--params-file", str(S3), *extra]


@pytest.fixture
def graph(ros_context, ros_env, tmp_path):
    g = Graph(ros_context, ros_env, tmp_path)
    yield g
    g.close()


def start_tracking_graph(g: Graph, bag: Path, max_sim_time: float, realtime: bool = False):
    """recorder, plant, controller as run_scenario.sh starts them for S3 (lock-step by default)."""
    plant_mode = ["-p", "timing:=realtime"] if realtime else []
    ctrl_mode = ["-p", "timing:=realtime"] if realtime else []
    g.start("recorder", *s3_args("usv_sim_pkg", "recorder", "-p", f"output:={bag}", "-p", "discovery_period:=0.1"))
    g.start("plant", *s3_args("usv_sim_pkg", "plant_simulator", "-p", f"max_sim_time:={max_sim_time}",
                              "-p", f"command_timeout:={COMMAND_TIMEOUT}", *plant_mode))
    assert g.spin_until(lambda: "recording /usv/odom " in g.procs["recorder"].log()
                        and "recording /clock " in g.procs["recorder"].log(), 60.0), g.procs["recorder"].log()
    # and this observer hears the plant (its republished first odometry): a lock-step run of 40 s
    # takes a few wall seconds, over before a late discovery would let the observer see any of it
    assert g.spin_until(lambda: bool(g.odom), 60.0), "the observer heard no odometry: " + g.procs["plant"].log()[-1500:]
    g.start("controller", *s3_args("usv_control_pkg", "controller", "-p", "mode:=traditional", *ctrl_mode))


def test_drill_kill9_controller_then_restart(graph, tmp_path):
    g, bag = graph, tmp_path / "bag"
    start_tracking_graph(g, bag, max_sim_time=40.0)
    assert g.spin_until(lambda: g.sim_time() >= 8.0, 120.0), g.procs["controller"].log()[-2000:]
    g.procs["controller"].kill9()
    kill_wall = time.monotonic()
    # the latest odometry once this observer has caught up (the lock-step ran a few ms per step,
    # so it may lag by steps; alone, the plant steps once per command_timeout)
    count = -1
    while count != len(g.odom):  # until 0.1 s brings it no odometry
        count = len(g.odom)
        g.spin_until(lambda: False, 0.1)
    at_kill = g.odom[-1][0]
    # the plant carries on alone: zero thrust, one step per command_timeout (seen from the plant's
    # own outputs; the commands are checked in the bag below)
    def alone():
        return [(t, l, r) for t, l, r in g.actual if t > at_kill + PERIOD_NS]
    assert g.spin_until(lambda: len(alone()) >= 4, 30.0), g.procs["plant"].log()[-1500:]
    assert all((l, r) == (0.0, 0.0) for _, l, r in alone())
    gaps = np.diff([w for t, w, _ in g.odom if t > at_kill + PERIOD_NS][:5])
    print(f"controller killed at t = {at_kill * 1e-9:.1f} s; plant steps every {np.round(gaps, 2)} s wall alone")
    assert np.all(gaps > 0.8 * COMMAND_TIMEOUT) and np.all(gaps < 4 * COMMAND_TIMEOUT + 1.0)
    assert "applying zero thrust" in g.procs["plant"].log()

    g.start("controller2", *s3_args("usv_control_pkg", "controller", "-p", "mode:=traditional"))
    # alone, the plant would need (40 - 8) s / 0.1 s timeouts of 0.5 s wall (~160 s) to finish
    assert g.spin_until(lambda: g.procs["plant"].popen.poll() is not None, 150.0), \
        "the plant did not finish: " + g.procs["controller2"].log()[-2000:]
    g.spin_until(lambda: False, 0.5)
    codes = g.close()
    assert codes["plant"] == 0 and codes["recorder"] == 0 and codes["controller2"] == 0, codes

    # the record of the run is the bag (this in-process observer once missed every message of the
    # restarted controller while the plant and the recorder got them)
    with BagReader(bag) as r:
        odom = {time_to_ns(m.header.stamp): m for _, _, m in r.decoded(["/usv/odom"])}
        cmds = [time_to_ns(m.header.stamp) for _, _, m in r.decoded(["/usv/thrust_cmd"])]
        actual = {time_to_ns(m.header.stamp): (m.left, m.right) for _, _, m in r.decoded(["/usv/thrust_actual"])}
        status = [m for _, _, m in r.decoded(["/controller/status"])]
    stamps = sorted(odom)
    assert stamps == list(range(0, stamps[-1] + 1, PERIOD_NS)) and stamps[-1] == 40 * 10 ** 9, "odometry every step"
    assert set(actual) == set(stamps[:-1]), "a delivered thrust for every step"
    # complete up to the kill: every odometry has its command
    answered = set(cmds)
    gap = next(t for t in stamps if t > 0 and t not in answered)      # the first step after the kill
    before = [t for t in stamps if t < gap]
    assert abs(gap - at_kill) <= 2 * PERIOD_NS, (gap, at_kill)
    assert sorted(answered & set(before)) == before, "every odometry up to the kill has its command"
    # zero thrust from the kill until the restarted controller's first answer
    back = min(c for c in cmds if c > gap)
    assert (back - gap) // PERIOD_NS >= 4
    assert all(actual[t] == (0.0, 0.0) for t in stamps if gap <= t < back)
    # tracking resumed: every step from then on answered by the MPC, speed back at the reference
    assert sorted(set(c for c in cmds if c >= back)) == [t for t in stamps if t >= back]
    resumed = [m for m in status if time_to_ns(m.header.stamp) >= back and "no odometry" not in m.message]
    assert len(resumed) >= 100 and all(m.ok for m in resumed[5:]), [m.message for m in resumed if not m.ok][:3]
    u_back, u_end = odom[back].twist.twist.linear.x, odom[stamps[-1]].twist.twist.linear.x
    ct_end = abs(resumed[-1].cross_track_error)
    seen = {t: w for t, w, _ in g.odom}
    delay = f"{seen[back] - kill_wall:.1f} s wall after the kill" if back in seen else "(not seen here)"
    print(f"restarted controller answered from t = {back * 1e-9:.1f} s {delay}; surge speed {u_back:.2f} m/s "
          f"then, {u_end:.2f} m/s at the end; cross-track error at the end {ct_end:.2f} m; this observer saw "
          f"{sum(1 for c in g.cmds if c >= back)} of its {len([c for c in cmds if c >= back])} commands")
    assert abs(u_end - 0.8) < 0.1 and ct_end < 1.0


@pytest.mark.parametrize("timing", ["lockstep", "realtime"])
def test_drill_kill9_recorder_then_recover(graph, tmp_path, ros_env, timing):
    """The bound is the recorder's flush period, in wall time; in lock-step (here ~20 times faster
    than real time) the same wall time holds more sim time, so the real-time run states it in sim
    seconds as well."""
    g, bag = graph, tmp_path / "bag"
    start_tracking_graph(g, bag, max_sim_time=600.0, realtime=timing == "realtime")
    assert g.spin_until(lambda: g.sim_time() >= 5.0, 120.0), g.procs["controller"].log()[-2000:]
    g.spin_until(lambda: False, 2.0)          # a couple more seconds of recording
    g.procs["recorder"].kill9()
    kill_wall = time.monotonic()
    g.spin_until(lambda: False, 0.3)
    assert not (bag / "metadata.yaml").exists(), "a killed recorder cannot have closed its bag"
    out = subprocess.run([sys.executable, "-m", "usv_core.recording.recover", str(bag)], env=ros_env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    with BagReader(bag) as r:
        topics = r.topics()
        stamps = [time_to_ns(m.header.stamp) for _, _, m in r.decoded(["/usv/odom"])]
        for name in topics:                    # every message of every topic decodes
            assert sum(1 for _ in r.decoded([name])) == topics[name].message_count
    unique = sorted(set(stamps))
    # lock-step: from t = 0 (the controller starts once the recorder records); real time: the plant
    # steps from its start, so the bag begins when the recorder subscribed - then without a gap
    first = 0 if timing == "lockstep" else unique[0]
    assert first <= 10 * PERIOD_NS
    assert unique == list(range(first, unique[-1] + 1, PERIOD_NS)), "the recovered odometry has no gap"
    received = {s: w for s, w, _ in g.odom}
    last_wall = received[unique[-1]]
    loss = kill_wall - last_wall
    at_kill = max(s for s, w, _ in g.odom if w <= kill_wall)
    sim_loss = (at_kill - unique[-1]) * 1e-9
    print(f"{timing}: recorder killed at t = {at_kill * 1e-9:.1f} s sim; recovered up to t = {unique[-1] * 1e-9:.1f} s: "
          f"missing {loss:.3f} s wall = {sim_loss:.1f} s sim; {len(topics)} topics")
    assert loss <= MAX_LOSS_S
    if timing == "realtime":
        assert sim_loss <= MAX_LOSS_S + 0.1
    assert {"/usv/odom", "/usv/thrust_cmd", "/usv/thrust_actual", "/clock", "/controller/status"} <= set(topics)


# --- the planner under a loop of impossible problems ----------------------------------------------------------
def _drill_map() -> OccupancyMap:
    occ = np.zeros((120, 160), dtype=bool)
    occ[20:70, 40:55] = True
    occ[85:120, 125:127] = True          # a closed pen around (140, 105): unreachable
    occ[85:87, 125:160] = True
    return OccupancyMap(occ, 1.0)


def _request(start=(10.0, 10.0), goal=(140.0, 105.0), **kw) -> PlanPath.Request:
    from usv_common.geometry import yaw_to_quaternion
    req = PlanPath.Request()
    for pose, xy in ((req.start, start), (req.goal, goal)):
        pose.header.frame_id = "map"
        pose.pose.position.x, pose.pose.position.y = float(xy[0]), float(xy[1])
        pose.pose.orientation = yaw_to_quaternion(0.0)
    req.goal_radius = 5.0
    for k, v in kw.items():
        setattr(req, k, v)
    return req


R = PlanPath.Response
IMPOSSIBLE = [
    (dict(planner="kino_rrt_star_smart", max_iterations=1500), R.NO_VALID_PATH),
    (dict(planner="kino_rrt_star", max_iterations=600), R.NO_VALID_PATH),
    (dict(planner="rrt_star_smart", max_iterations=3000), R.NO_VALID_PATH),
    (dict(planner="rrt_star", max_iterations=4_000_000_000, time_limit=0.5), R.TIMEOUT),
    (dict(start=(45.0, 40.0)), R.START_OCCUPIED),
    (dict(goal=(500.0, 500.0)), R.GOAL_OUTSIDE_MAP),
    (dict(start=(math.nan, 10.0)), R.INVALID_REQUEST),
    (dict(planner="a_star"), R.UNKNOWN_PLANNER),
]
SOLVABLE = dict(goal=(100.0, 30.0), planner="rrt_star", max_iterations=500)
LOOP_S = 60.0


def test_drill_planner_impossible_problems_for_60_s(graph):
    g = graph
    planner = g.start("planner", "usv_planner_pkg", "planner")
    map_pub = g.node.create_publisher(OccupancyGrid, "/map", LATCHED)
    map_pub.publish(map_to_grid(_drill_map()))
    client = g.node.create_client(PlanPath, "/plan_path")
    assert g.spin_until(client.service_is_ready, 60.0), planner.log()
    assert g.spin_until(lambda: "/map: 160 x 120" in planner.log(), 30.0), planner.log()

    def call(req, budget):
        t0 = time.monotonic()
        future = client.call_async(req)
        assert g.spin_until(future.done, budget), f"no answer within {budget} s"
        return future.result(), time.monotonic() - t0

    rss, answers, slowest, k = [], 0, {}, 0
    t_start = time.monotonic()
    while time.monotonic() - t_start < LOOP_S:
        fields, code = IMPOSSIBLE[k % len(IMPOSSIBLE)]
        resp, dt = call(_request(**{"seed": k + 1, **fields}), 30.0)
        assert resp.error_code == code, (fields, resp.error_code, resp.error_msg)
        slowest[code] = max(slowest.get(code, 0.0), dt)
        answers += 1
        if k % len(IMPOSSIBLE) == len(IMPOSSIBLE) - 1:     # a solvable request after each round
            ok, dt_ok = call(_request(seed=k, **SOLVABLE), 10.0)
            assert ok.error_code == R.SUCCESS and dt_ok < 5.0, (ok.error_msg, dt_ok)
            slowest["solvable"] = max(slowest.get("solvable", 0.0), dt_ok)
            answers += 1
        rss.append((time.monotonic() - t_start, planner.rss_mb()))
        k += 1
    t = np.array([a for a, _ in rss])
    mb = np.array([b for _, b in rss])
    warm, late = mb[t <= 20.0].max(), mb[t >= LOOP_S - 20.0].max()
    print(f"planner: {answers} answers in {LOOP_S:.0f} s; RSS {mb[0]:.0f} MB first, {warm:.0f} MB max in the first "
          f"20 s, {late:.0f} MB max in the last 20 s, {mb.max():.0f} MB peak; slowest answer per code (s): "
          + ", ".join(f"{c}: {v:.2f}" for c, v in slowest.items()))
    assert late - warm < 20.0, "the planner's memory keeps growing"
    assert slowest[R.TIMEOUT] < 0.5 + 2.0 and max(v for c, v in slowest.items() if c != R.TIMEOUT) < 15.0
    assert planner.alive()


# --- the map loader fed corrupt charts ----------------------------------------------------------------------
def test_drill_map_loader_keeps_the_previous_map_on_corrupt_charts(graph, tmp_path):
    g = graph
    occ = np.zeros((30, 40), dtype=bool)
    occ[5:10, 5:15] = True
    good = save_nav2_map(OccupancyMap(occ, 0.5), tmp_path / "good.yaml")
    other = save_nav2_map(OccupancyMap(np.zeros((20, 50), dtype=bool), 1.0), tmp_path / "other.yaml")
    loader = g.start("map_loader", "usv_planner_pkg", "map_loader", "--ros-args", "-p", f"map_url:={good}",
                     "-p", "publish_inflated:=false")
    load = g.node.create_client(LoadMap, "/load_map")
    get = g.node.create_client(GetMap, "/get_map")
    assert g.spin_until(lambda: load.service_is_ready() and get.service_is_ready(), 60.0), loader.log()

    def call(client, req):
        future = client.call_async(req)
        assert g.spin_until(future.done, 60.0)
        return future.result()

    def late_subscriber_map():
        got = []
        sub = g.node.create_subscription(OccupancyGrid, "/map", got.append, LATCHED)
        assert g.spin_until(lambda: got, 10.0)
        g.node.destroy_subscription(sub)
        return got[-1]

    cell = ENC_CELL.read_bytes()
    (tmp_path / "TRUNC.000").write_bytes(cell[:len(cell) // 3])
    ring = bytearray(cell)
    ring[970] = 0                              # an unclosed polygon ring for GDAL / shapely
    (tmp_path / "RING.000").write_bytes(bytes(ring))
    (tmp_path / "broken.yaml").write_text("image: [unclosed\n")
    (tmp_path / "deep.yaml").write_text("[" * 5000 + "]" * 5000)
    bad = [(tmp_path / "TRUNC.000", LoadMap.Response.INVALID_MAP_DATA),
           (tmp_path / "RING.000", LoadMap.Response.INVALID_MAP_DATA),
           (tmp_path / "broken.yaml", LoadMap.Response.INVALID_MAP_METADATA),
           (tmp_path / "deep.yaml", LoadMap.Response.INVALID_MAP_METADATA)]
    for path, code in bad:
        resp = call(load, LoadMap.Request(map_url=str(path)))
        assert resp.error_code == code, (path.name, resp.error_code, resp.error_msg)
        served = call(get, GetMap.Request()).map
        assert (served.info.width, served.info.height) == (40, 30)
        latched = late_subscriber_map()
        assert (latched.info.width, latched.info.height) == (40, 30)
        assert loader.alive()
    resp = call(load, LoadMap.Request(map_url=str(other)))
    assert resp.error_code == LoadMap.Response.RESULT_SUCCESS
    assert (late_subscriber_map().info.width, call(get, GetMap.Request()).map.info.width) == (50, 50)
    assert g.close()["map_loader"] == 0
