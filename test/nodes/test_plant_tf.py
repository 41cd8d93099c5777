"""/tf (map -> base_link) and the hull marker of the plant, and tf2_msgs' type hash."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosbags.typesys import Stores, get_typestore
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker

from conftest import spin_until
from usv_common.geometry import time_to_ns
from usv_common.qos import LATCHED, RELIABLE
from usv_core.recording.typedefs import MessageDefinitions
from usv_core.vessel import load_vessel_config
from usv_interfaces.msg import ThrusterCommand
from nav_msgs.msg import Odometry
from usv_sim_pkg.plant_simulator_node import PlantSimulatorNode

PERIOD_NS = 100_000_000


def test_tf2_msgs_type_hash_equals_jazzys():
    """The TFMessage in use (ours on the wheels, the system's elsewhere) has Jazzy's RIHS01 hash:
    rosidl's generated description, the recorder's definitions and rosbags' Jazzy store agree."""
    jazzy = get_typestore(Stores.ROS2_JAZZY).hash_rihs01("tf2_msgs/msg/TFMessage")
    prefixes = [Path(p) for p in os.environ["AMENT_PREFIX_PATH"].split(os.pathsep) if p]
    described = next(p / "share/tf2_msgs/msg/TFMessage.json" for p in prefixes
                     if (p / "share/tf2_msgs/msg/TFMessage.json").is_file())
    hashes = {h["type_name"]: h["hash_string"] for h in json.loads(described.read_text())["type_hashes"]}
    assert hashes["tf2_msgs/msg/TFMessage"] == jazzy
    # the recorder parses the installed .msg file, not the store's built-in definition
    definitions = MessageDefinitions(search_prefixes=prefixes)
    definitions.typestore.fielddefs.pop("tf2_msgs/msg/TFMessage")
    assert definitions.get("tf2_msgs/msg/TFMessage").rihs01 == jazzy


def test_tf_follows_odometry_and_hull_is_latched(ros_context):
    plant = PlantSimulatorNode(context=ros_context, parameter_overrides=[
        Parameter("command_timeout", value=30.0),
        Parameter("initial_state", value=[10.0, -5.0, 0.7, 0.5, 0.0, 0.05])])
    peer = Node("tf_test_peer", context=ros_context)
    odom, tf, hull = {}, {}, []
    peer.create_subscription(Odometry, "/usv/odom", lambda m: odom.setdefault(time_to_ns(m.header.stamp), m),
                             RELIABLE)
    peer.create_subscription(TFMessage, "/tf", lambda m: tf.setdefault(
        time_to_ns(m.transforms[0].header.stamp), m), RELIABLE)
    cmd = peer.create_publisher(ThrusterCommand, "/usv/thrust_cmd", RELIABLE)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(plant)
    executor.add_node(peer)
    try:
        assert spin_until(executor, lambda: 0 in odom and 0 in tf)
        for k in range(10):
            msg = ThrusterCommand(left=60.0, right=40.0)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * PERIOD_NS, 1_000_000_000)
            cmd.publish(msg)
            assert spin_until(executor, lambda: (k + 1) * PERIOD_NS in tf and (k + 1) * PERIOD_NS in odom)
        # a late subscriber still gets the hull (latched), published once
        peer.create_subscription(Marker, "/usv/hull", hull.append, LATCHED)
        assert spin_until(executor, lambda: hull, timeout=5.0)
    finally:
        executor.shutdown()
        plant.destroy_node()
        peer.destroy_node()
    assert sorted(tf) == [k * PERIOD_NS for k in range(11)]
    for stamp, message in tf.items():
        assert len(message.transforms) == 1
        t, o = message.transforms[0], odom[stamp]
        assert (t.header.frame_id, t.child_frame_id) == ("map", "base_link")
        p, q = o.pose.pose.position, o.pose.pose.orientation
        assert (t.transform.translation.x, t.transform.translation.y, t.transform.translation.z) == (p.x, p.y, 0.0)
        assert (t.transform.rotation.z, t.transform.rotation.w) == (q.z, q.w)
    assert tf[PERIOD_NS * 10].transforms[0].transform.translation.x != 10.0  # it moved
    radius = load_vessel_config(None).hull.radius
    m = hull[0]
    assert (m.header.frame_id, m.type, m.frame_locked) == ("base_link", Marker.CYLINDER, True)
    assert m.scale.x == m.scale.y == pytest.approx(2 * radius)
    assert len(hull) == 1
