"""In-process integration: plant_simulator, a thrust responder and the recorder in one
executor on this test's ROS_DOMAIN_ID; the bag must hold every published message (count and
content) and read back with both rosbags and mcap."""
from __future__ import annotations

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock

from conftest import spin_until
from usv_common.geometry import time_to_ns
from usv_common.qos import CLOCK, LATCHED, RELIABLE
from usv_core.recording.reader import BagReader
from usv_interfaces.msg import FaultStatus, ThrusterCommand, ThrusterFault
from usv_sim_pkg.plant_simulator_node import PlantSimulatorNode
from usv_sim_pkg.recorder_node import RecorderNode

STEPS = 100
PERIOD_NS = 100_000_000
STREAMS = {"/usv/odom": (Odometry, RELIABLE), "/usv/thrust_actual": (ThrusterCommand, RELIABLE),
           "/usv/disturbance": (WrenchStamped, RELIABLE), "/usv/thrust_cmd": (ThrusterCommand, RELIABLE),
           "/clock": (Clock, CLOCK)}


def test_plant_responder_and_recorder_in_one_executor(ros_context, tmp_path):
    ctx = ros_context
    bag = tmp_path / "run"
    peer = Node("peer", context=ctx)
    # a latched fault published BEFORE the recorder exists must still end up in the bag
    fault_pub = peer.create_publisher(FaultStatus, "/usv/fault", LATCHED)
    fault = FaultStatus()
    fault.faults = [ThrusterFault(thruster=ThrusterFault.RIGHT, kind=ThrusterFault.PROPORTIONAL, effectiveness=0.5)]
    fault_pub.publish(fault)
    # the witness: raw copies of everything the plant and the responder publish
    witness: dict[str, list[bytes]] = {t: [] for t in STREAMS}
    for topic, (cls, qos) in STREAMS.items():
        peer.create_subscription(cls, topic, witness[topic].append, qos, raw=True)
    cmd_pub = peer.create_publisher(ThrusterCommand, "/usv/thrust_cmd", RELIABLE)
    sent: list[tuple[int, float, float]] = []
    answering = [False]

    def respond(odom: Odometry):
        if not answering[0]:
            return
        k = len(sent)
        cmd = ThrusterCommand()
        cmd.header.stamp = odom.header.stamp
        cmd.left, cmd.right = 40.0 + 0.5 * k, 70.0 - 0.25 * k
        cmd_pub.publish(cmd)
        sent.append((time_to_ns(odom.header.stamp), cmd.left, cmd.right))

    peer.create_subscription(Odometry, "/usv/odom", respond, RELIABLE)
    recorder = RecorderNode(context=ctx, parameter_overrides=[Parameter("output", value=str(bag)),
                                                              Parameter("discovery_period", value=0.1)])
    finished = []
    plant = PlantSimulatorNode(context=ctx, on_finished=lambda: finished.append(True), parameter_overrides=[
        Parameter("max_sim_time", value=STEPS * 0.1), Parameter("odom_republish_period", value=0.1),
        Parameter("command_timeout", value=30.0)])
    executor = SingleThreadedExecutor(context=ctx)
    for n in (peer, recorder, plant):
        executor.add_node(n)
    try:
        expected_topics = set(STREAMS) | {"/usv/fault"}
        assert spin_until(executor, lambda: expected_topics <= set(recorder.subscribed), timeout=20.0), \
            recorder.subscribed
        # every stream matched by the recorder and the witness before the run starts
        assert spin_until(executor, lambda: all(peer.count_subscribers(t) >= 2 for t in STREAMS)
                          and cmd_pub.get_subscription_count() >= 2, timeout=20.0)
        answering[0] = True
        assert spin_until(executor, lambda: bool(finished), timeout=60.0)
        assert plant.steps == STEPS and plant.timeouts == 0
        # drain: the recorder has caught up with the witness on every stream
        least = {"/usv/thrust_actual": STEPS, "/usv/disturbance": STEPS, "/usv/odom": STEPS + 1,
                 "/clock": STEPS + 1, "/usv/thrust_cmd": len(sent)}
        assert spin_until(executor, lambda: all(recorder.writer.topics[t].message_count >= n
                                                for t, n in least.items()), timeout=10.0)
    finally:
        recorder.on_shutdown()
        executor.shutdown()
        for n in (peer, recorder, plant):
            n.destroy_node()

    with BagReader(bag) as r:
        topics = r.topics()
        recorded = {t: [m.data for m in r.raw([t])] for t in STREAMS}
        faults = [m for _, _, m in r.decoded(["/usv/fault"])]
        cmds = [m for _, _, m in r.decoded(["/usv/thrust_cmd"])]
    assert expected_topics <= set(topics)
    assert topics["/usv/fault"].qos_profiles[0]["durability"] == "transient_local"

    # the lock-step messages of t_1..t_N: each exactly once, byte-identical to what was published
    def stamp_of(topic, data):
        cls = STREAMS[topic][0]
        msg = deserialize_message(data, cls)
        return time_to_ns(msg.clock if topic == "/clock" else msg.header.stamp)

    for topic in ("/usv/thrust_actual", "/usv/disturbance", "/usv/thrust_cmd"):
        assert recorded[topic] == witness[topic], topic
    for topic in ("/usv/odom", "/clock"):  # the witness also saw t_0 republished before the recorder came
        assert [d for d in recorded[topic] if stamp_of(topic, d) > 0] == \
            [d for d in witness[topic] if stamp_of(topic, d) > 0], topic
    assert [stamp_of("/usv/thrust_actual", d) for d in recorded["/usv/thrust_actual"]] == \
        [k * PERIOD_NS for k in range(STEPS)]
    assert [stamp_of("/usv/disturbance", d) for d in recorded["/usv/disturbance"]] == \
        [k * PERIOD_NS for k in range(STEPS)]
    odom_stamps = [stamp_of("/usv/odom", d) for d in recorded["/usv/odom"]]
    assert [s for s in odom_stamps if s > 0] == [k * PERIOD_NS for k in range(1, STEPS + 1)]
    assert odom_stamps.count(0) >= 1  # the initial odometry (republished until the first command)
    clock = [stamp_of("/clock", d) for d in recorded["/clock"]]
    assert [c for c in clock if c > 0] == [k * PERIOD_NS for k in range(1, STEPS + 1)]
    # the commands: count and content as sent
    assert [(time_to_ns(c.header.stamp), c.left, c.right) for c in cmds] == sent
    assert len(sent) >= STEPS
    # the latched fault
    assert len(faults) == 1 and faults[0].faults[0].effectiveness == 0.5

    # independent readers agree: rosbags AnyReader and mcap + mcap_ros2
    with AnyReader([bag]) as reader:
        counts_rosbags = {}
        for conn, _, data in reader.messages():
            reader.deserialize(data, conn.msgtype)
            counts_rosbags[conn.topic] = counts_rosbags.get(conn.topic, 0) + 1
    mcap_file = next(bag.glob("*.mcap"))
    with open(mcap_file, "rb") as f:
        counts_mcap = {}
        for _, channel, _, decoded in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            counts_mcap[channel.topic] = counts_mcap.get(channel.topic, 0) + 1
            if channel.topic == "/usv/thrust_cmd":
                assert decoded.left >= 40.0
    assert counts_rosbags == counts_mcap == {t: i.message_count for t, i in topics.items() if i.message_count}
