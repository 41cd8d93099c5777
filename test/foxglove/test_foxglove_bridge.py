"""foxglove_bridge with a real Foxglove WebSocket client (@foxglove/ws-protocol, decoded with
@foxglove/rosmsg2-serialization): channels and schemas, values equal to what the plant published,
latched topics for late subscribers, and clients that vanish, wait on a silent topic, or come ten
at once. The graph: a real-time plant (moving, zero thrust) and the bridge, one process each."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import pytest
from builtin_interfaces.msg import Time as BuiltinTime
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

import rclpy
from conftest import free_domain
from foxglove_js import js_dir, run_js
from usv_common.geometry import time_to_ns
from usv_common.qos import CLOCK, LATCHED, RELIABLE
from usv_core.errors import ConfigError
from usv_core.recording.typedefs import MessageDefinitions
from usv_sim_pkg.foxglove_bridge_node import FoxgloveBridgeNode, exposure_warning

QUIET = "/test/never_published"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(path, pattern: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and pattern in path.read_text():
            return
        time.sleep(0.1)
    raise AssertionError(f"no {pattern!r} in {path} after {timeout} s:\n{path.read_text()[-2000:]}")


class Graph:
    """plant_simulator + foxglove_bridge as processes, and a listener in this process that keeps
    what the plant published (by stamp) and holds a publisher that never publishes."""

    def __init__(self, tmp, domain: int):
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        self.port = free_port()
        self.url = f"ws://127.0.0.1:{self.port}"
        self.logs = {name: tmp / f"{name}.log" for name in ("plant", "bridge")}
        self.procs = {}
        self._start("plant", "plant_simulator", "-p", "timing:=realtime", "-p", "rate_factor:=2.0",
                    "-p", "initial_state:=[5.0, -3.0, 0.4, 1.5, 0.0, 0.05]")
        self._start("bridge", "foxglove_bridge", "-p", "use_sim_time:=true", "-p", f"port:={self.port}",
                    "-p", "discovery_period:=0.2")
        self.odom: dict[int, Odometry] = {}
        self.tf: dict[int, TFMessage] = {}
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = Node("bridge_test_listener", context=self.ctx)
        self.node.create_subscription(Odometry, "/usv/odom", lambda m: self.odom.setdefault(
            time_to_ns(m.header.stamp), m), RELIABLE)
        self.node.create_subscription(TFMessage, "/tf", lambda m: self.tf.setdefault(
            time_to_ns(m.transforms[0].header.stamp), m), RELIABLE)
        self.quiet = self.node.create_publisher(String, QUIET, 1)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self._spinning = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        wait_for(self.logs["bridge"], "advertising /tf ")
        wait_for(self.logs["bridge"], f"advertising {QUIET} ")
        deadline = time.monotonic() + 30  # this listener hears the plant before any client connects
        while not (self.odom and self.tf) and time.monotonic() < deadline:
            time.sleep(0.05)

    def _start(self, name, exe, *args):
        self.procs[name] = subprocess.Popen(["ros2", "run", "usv_sim_pkg", exe, "--ros-args", *args],
                                            env=self.env, stdout=self.logs[name].open("w"),
                                            stderr=subprocess.STDOUT, start_new_session=True)

    def _spin(self):
        while self._spinning:
            self.executor.spin_once(timeout_sec=0.05)

    def alive(self, name: str) -> bool:
        return self.procs[name].poll() is None

    def close(self):
        self._spinning = False
        self._thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
        codes = {}
        for name, proc in self.procs.items():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
            try:
                codes[name] = proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                codes[name] = proc.wait()
        return codes


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    js_dir()  # skip before starting anything when node / npm are missing
    with free_domain() as domain:
        g = Graph(tmp_path_factory.mktemp("bridge"), domain)
        try:
            yield g
        finally:
            codes = g.close()
    assert codes["bridge"] == 0, g.logs["bridge"].read_text()[-3000:]


def test_client_decodes_odometry_and_tf_equal_to_what_the_plant_published(graph):
    code, clients, stderr = run_js("ws_client.mjs", graph.url, "--subscribe", "/usv/odom,/tf",
                                   "--also", "/usv/hull", "--count", "30", timeout=60)
    assert code == 0, ([c['errors'] for c in clients], stderr)
    (client,) = clients
    channels = {c["topic"]: c for c in client["channels"]}
    definitions = MessageDefinitions()
    for topic, type_name in (("/usv/odom", "nav_msgs/msg/Odometry"), ("/tf", "tf2_msgs/msg/TFMessage"),
                             ("/clock", "rosgraph_msgs/msg/Clock"), ("/usv/hull", "visualization_msgs/msg/Marker"),
                             ("/usv/thrust_actual", "usv_interfaces/msg/ThrusterCommand"), (QUIET, "std_msgs/msg/String")):
        c = channels[topic]
        assert (c["schemaName"], c["encoding"], c["schemaEncoding"]) == (type_name, "cdr", "ros2msg")
        assert c["schema"] == definitions.get(type_name).text  # the schema the recorder writes
    time.sleep(0.5)  # let this process's listener catch up with the newest stamps
    odom = client["messages"]["/usv/odom"]
    for m in odom:
        msg = m["message"]
        stamp = msg["header"]["stamp"]["sec"] * 10**9 + msg["header"]["stamp"]["nanosec"]
        mine = graph.odom[stamp]
        assert m["logTime"] >= stamp - 10**9  # the bridge's clock is the sim clock
        assert msg["header"]["frame_id"] == "map" and msg["child_frame_id"] == "base_link"
        p, q, t = msg["pose"]["pose"]["position"], msg["pose"]["pose"]["orientation"], msg["twist"]["twist"]
        assert (p["x"], p["y"], p["z"]) == (mine.pose.pose.position.x, mine.pose.pose.position.y, 0.0)
        assert (q["z"], q["w"]) == (mine.pose.pose.orientation.z, mine.pose.pose.orientation.w)
        assert (t["linear"]["x"], t["linear"]["y"], t["angular"]["z"]) == (
            mine.twist.twist.linear.x, mine.twist.twist.linear.y, mine.twist.twist.angular.z)
    assert len({m["message"]["pose"]["pose"]["position"]["x"] for m in odom}) > 1  # it moves
    for m in client["messages"]["/tf"]:
        (tf,) = m["message"]["transforms"]
        stamp = tf["header"]["stamp"]["sec"] * 10**9 + tf["header"]["stamp"]["nanosec"]
        mine = graph.tf[stamp].transforms[0]
        assert (tf["header"]["frame_id"], tf["child_frame_id"]) == ("map", "base_link")
        assert (tf["transform"]["translation"]["x"], tf["transform"]["translation"]["y"],
                tf["transform"]["rotation"]["z"], tf["transform"]["rotation"]["w"]) == (
            mine.transform.translation.x, mine.transform.translation.y, mine.transform.rotation.z,
            mine.transform.rotation.w)
        o = graph.odom[stamp].pose.pose.position
        assert (tf["transform"]["translation"]["x"], tf["transform"]["translation"]["y"]) == (o.x, o.y)
    # published once at the plant's start, long before this client: the latched replay
    (hull,) = client["messages"]["/usv/hull"]
    assert hull["message"]["header"]["frame_id"] == "base_link" and hull["message"]["frame_locked"]


def test_bridge_survives_a_vanishing_client_a_silent_topic_and_ten_clients(graph):
    code, clients, stderr = run_js("ws_client.mjs", graph.url, "--vanish", "--clients", "10",
                                   "--subscribe", "/usv/odom", "--also", f"/usv/hull,{QUIET}",
                                   "--count", "20", timeout=90)
    assert code == 0, ([c['errors'] for c in clients], stderr)
    assert len(clients) == 10
    for c in clients:
        assert len(c["messages"]["/usv/odom"]) == 20 and len(c["messages"]["/usv/hull"]) == 1
        assert QUIET not in c["messages"]
    # the bridge is still up and serving, and said nothing bad
    assert graph.alive("bridge") and graph.alive("plant")
    code, clients, stderr = run_js("ws_client.mjs", graph.url, "--subscribe", "/tf", "--count", "5", timeout=30)
    assert code == 0, ([c['errors'] for c in clients], stderr)
    log = graph.logs["bridge"].read_text()
    assert "ERROR" not in log and "Callback failed" not in log, log[-3000:]


@pytest.mark.parametrize("host, exposed", [("127.0.0.1", False), ("localhost", False), ("::1", False),
                                           ("0.0.0.0", True)])
def test_exposure_warning_names_the_interfaces(host, exposed):
    warning = exposure_warning(host)
    assert (warning is not None) == exposed
    if exposed:
        assert "every network interface" in warning and "lo" in warning


def _niceness(stat: Path) -> int:
    return int(stat.read_text().rsplit(")", 1)[1].split()[16])


def test_the_bridge_process_yields_the_cpu_to_the_graph(graph):
    """`nice` (10 by default) is added to every thread of the bridge's process (Linux keeps one
    per thread: the DDS and WebSocket threads too), not to the graph's."""
    group = graph.procs["bridge"].pid  # start_new_session: the process group of `ros2 run`
    bridges = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if b"usv_sim_pkg/foxglove_bridge" in cmdline.read_bytes() and os.getpgid(int(cmdline.parent.name)) == group:
                bridges.append(int(cmdline.parent.name))
        except (OSError, ProcessLookupError):  # a process that ended meanwhile
            continue
    assert bridges, "no foxglove_bridge process found"
    threads = [task / "stat" for pid in bridges for task in Path(f"/proc/{pid}/task").iterdir()]
    assert len(threads) > 3                                   # rclpy's, Fast DDS's and the server's
    want = min(_niceness(Path(f"/proc/{graph.procs['plant'].pid}/stat")) + 10, 19)
    assert {_niceness(t) for t in threads} == {want}


def test_latched_messages_wait_for_the_sim_clock(ros_context):
    """A latched message that arrives before the first /clock (a sim-time node reads 0) is sent
    once the clock runs, with that time: Foxglove Studio, connected live, drew none of the chart,
    plan and hull it was sent at time 0."""
    js_dir()
    port = free_port()
    bridge = FoxgloveBridgeNode(context=ros_context, parameter_overrides=[
        Parameter("use_sim_time", value=True), Parameter("port", value=port),
        Parameter("discovery_period", value=0.1), Parameter("nice", value=0)])
    node = Node("latched_source", context=ros_context)
    latched = node.create_publisher(String, "/test/latched", LATCHED)
    clock = node.create_publisher(Clock, "/clock", CLOCK)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(bridge)
    executor.add_node(node)
    spinning = threading.Event()
    spinning.set()

    def spin():
        while spinning.is_set():
            executor.spin_once(timeout_sec=0.05)

    def start_the_clock():
        deadline = time.monotonic() + 30   # once the client has subscribed, the clock runs
        while time.monotonic() < deadline:
            with bridge._lock:              # noqa: SLF001 - who watches what, as the server reported it
                if bridge._watchers.get("/test/latched"):  # noqa: SLF001
                    break
            time.sleep(0.05)
        clock.publish(Clock(clock=BuiltinTime(sec=42)))

    threads = [threading.Thread(target=spin, daemon=True), threading.Thread(target=start_the_clock, daemon=True)]
    try:
        latched.publish(String(data="chart"))
        threads[0].start()
        deadline = time.monotonic() + 10
        while "/test/latched" not in bridge.topics and time.monotonic() < deadline:
            time.sleep(0.05)
        threads[1].start()
        code, clients, stderr = run_js("ws_client.mjs", f"ws://127.0.0.1:{port}", "--subscribe", "/test/latched",
                                       "--count", "1", "--timeout", "30", timeout=60)
    finally:
        spinning.clear()
        for t in threads:
            t.join(timeout=10)
        executor.shutdown()
        node.destroy_node()
        bridge.server.stop()
        bridge.destroy_node()
    assert code == 0, ([c["errors"] for c in clients], stderr)
    (message,) = clients[0]["messages"]["/test/latched"]
    assert message["message"]["data"] == "chart" and message["logTime"] == 42 * 10**9


def test_a_port_in_use_is_refused_with_a_clear_error(ros_context):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(ConfigError, match=f"cannot serve on 127.0.0.1:{port}"):
            FoxgloveBridgeNode(context=ros_context, parameter_overrides=[
                Parameter("port", value=port)])


def test_streams_are_subscribed_only_while_a_client_watches(graph):
    def bridge_subscribers(topic):
        return graph.node.count_subscribers(topic)  # this process does not subscribe to it

    def settle(topic, want, timeout=10.0):
        deadline = time.monotonic() + timeout
        while bridge_subscribers(topic) != want and time.monotonic() < deadline:
            time.sleep(0.1)
        return bridge_subscribers(topic)

    assert settle("/usv/disturbance", 0) == 0 and settle("/usv/hull", 1) == 1  # latched: always
    code, clients, stderr = run_js("ws_client.mjs", graph.url, "--subscribe", "/usv/disturbance",
                                   "--count", "10", timeout=30)
    assert code == 0, ([c['errors'] for c in clients], stderr)
    assert len(clients[0]["messages"]["/usv/disturbance"]) == 10
    assert settle("/usv/disturbance", 0) == 0  # the client left: so did the subscription
