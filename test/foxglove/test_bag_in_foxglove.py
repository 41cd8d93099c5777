"""A freshly recorded S5 bag (the test run's short mission) as Foxglove sees it: every message of
every channel decoded by Foxglove's own libraries, counts equal to metadata.yaml; one time base
(no wall-time stamps); and every topic and message path of config/foxglove/usv.json present."""
from __future__ import annotations

import json
import re

import pytest
import yaml
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.base import Nodetype

from conftest import REPO
from foxglove_js import run_js
from usv_core.recording.reader import BagReader
from usv_core.recording.typedefs import MessageDefinitions

LAYOUT = REPO / "config" / "foxglove" / "usv.json"
CONTROLLERS = ("traditional", "rbf_ftc")
#: Topics the layout shows once the node publishing them exists (their type is checked all the same).
NOT_YET_PUBLISHED = {"/usv/fault_estimate": "usv_interfaces/msg/FaultStatus"}
#: 1e6 s of sim time (11.6 days) is far beyond any run here; wall time is ~1.8e9 s since 1970.
SIM_TIME_LIMIT_NS = 10**15


def bag_dir(mission, controller):
    out_dir, proc = mission
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out_dir / f"s5-{controller}" / "bag"


@pytest.mark.slow
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_foxglove_libraries_decode_every_message_counts_equal_to_metadata(s5_mission, controller):
    bag = bag_dir(s5_mission, controller)
    (mcap,) = bag.glob("*.mcap")
    code, (result,), stderr = run_js("decode_bag.mjs", str(mcap))
    assert code == 0 and result["failed"] == 0, (stderr, {t: c["errors"] for t, c in result["channels"].items()})
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    expected = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert result["profile"] == "ros2"
    assert {t: c["count"] for t, c in result["channels"].items()} == {
        t: e["message_count"] for t, e in expected.items()}
    assert result["decoded"] == meta["message_count"] > 0
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    definitions = MessageDefinitions()
    for topic, c in result["channels"].items():
        type_name = expected[topic]["topic_metadata"]["type"]
        assert (c["schemaName"], c["schemaEncoding"], c["messageEncoding"]) == (type_name, "ros2msg", "cdr")
        rihs01 = (jazzy.hash_rihs01(type_name) if type_name in jazzy.fielddefs
                  else definitions.get(type_name).rihs01)
        assert c["metadata"]["topic_type_hash"] == expected[topic]["topic_metadata"]["type_description_hash"] \
            == rihs01, topic


def time_fields(msg, where=""):
    """(path, ns) of every builtin_interfaces/msg/Time inside a decoded message."""
    if getattr(msg, "__msgtype__", "") == "builtin_interfaces/msg/Time":
        yield where, msg.sec * 10**9 + msg.nanosec
        return
    if hasattr(msg, "__dataclass_fields__"):
        for name in msg.__dataclass_fields__:
            yield from time_fields(getattr(msg, name), f"{where}.{name}")
    elif isinstance(msg, (list, tuple)):
        for i, item in enumerate(msg[:50]):  # enough of a long path or tree
            yield from time_fields(item, f"{where}[{i}]")


@pytest.mark.slow
def test_one_time_base_no_wall_time_stamps(s5_mission):
    """Every stamp and every log time of the bag is sim time, the latched /map, /map_inflated,
    /usv/reference_path and /planner/tree included (published before the first /clock, they
    carry 0: "before the run", which is when they were made). The two topics ROS itself
    publishes for every node carry no header and are exempt, as in every ROS 2 installation:
    /rosout (rcl stamps log records with the system clock) and /parameter_events (rclpy stamps
    them with the node clock, which is the system clock for the clock source, the plant, and for
    every node while it declares use_sim_time)."""
    bag = bag_dir(s5_mission, "rbf_ftc")
    wall, seen = [], {}
    with BagReader(bag) as reader:
        for topic, log_ns, msg in reader.decoded():
            if not 0 <= log_ns < SIM_TIME_LIMIT_NS:
                wall.append((topic, "log time", log_ns))
            for where, ns in time_fields(msg):
                if topic in ("/rosout", "/parameter_events") and where == ".stamp":
                    continue
                seen.setdefault(topic, ns)
                if not 0 <= ns < SIM_TIME_LIMIT_NS:
                    wall.append((topic, where, ns))
    assert not wall, wall[:10]
    for latched in ("/map", "/map_inflated", "/usv/reference_path", "/planner/tree", "/usv/fault", "/usv/hull"):
        assert latched in seen, latched
    assert seen["/tf"] == 0 and seen["/usv/odom"] == 0


# --- the layout -----------------------------------------------------------------------------------------
_STEP = re.compile(r"\.(\w+)|\[(\d+|:)\]|\{(\w+)==([^}]+)\}")


def layout_references() -> tuple[set[str], list[tuple[str, str]]]:
    """(topics the 3D and log panels draw, (topic, message path) of the plots and state panels)."""
    doc = json.loads(LAYOUT.read_text())
    topics, paths = set(), []
    for panel_id, config in doc["configById"].items():
        kind = panel_id.split("!")[0]
        if kind == "3D":
            topics |= set(config["topics"])
            topics.add("/tf")  # followTf base_link: the transform comes from /tf
        elif kind == "RosOut":
            topics.add(config["topicToRender"])
        elif kind in ("Plot", "StateTransitions"):
            for p in config["paths"]:
                topic, _, rest = p["value"].partition(".")
                paths.append((topic, "." + rest))
                if p.get("timestampMethod") == "headerStamp":  # plotted over the message's own stamp
                    paths.append((topic, ".header.stamp.sec"))
        else:
            raise AssertionError(f"{panel_id}: no check for this panel kind")
    return topics | {t for t, _ in paths}, paths


def leaf_type(typestore, type_name: str, path: str) -> str:
    """The type at the end of a Foxglove message path (`.field`, `[i]`, `[:]`, `{field==value}`)."""
    pos, node = 0, (Nodetype.NAME, type_name)
    while pos < len(path):
        m = _STEP.match(path, pos)
        assert m, f"cannot parse {path[pos:]!r} of {type_name}{path}"
        field, index, filter_field, _value = m.groups()
        if field is not None:
            assert node[0] == Nodetype.NAME, f"{type_name}{path}: .{field} of a non-message"
            fields = dict(typestore.fielddefs[node[1]][1])
            assert field in fields, f"{type_name}{path}: {node[1]} has no field {field!r} ({sorted(fields)})"
            node = fields[field]
        elif index is not None:
            assert node[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE), f"{type_name}{path}: index into a non-array"
            node = node[1][0]
        else:
            assert node[0] == Nodetype.NAME, f"{type_name}{path}: filter on a non-message"
            fields = dict(typestore.fielddefs[node[1]][1])
            assert filter_field in fields, f"{type_name}{path}: {node[1]} has no field {filter_field!r}"
        pos = m.end()
    assert node[0] == Nodetype.BASE, f"{type_name}{path} ends at {node}, not a number, bool or string"
    return node[1][0]


def test_layout_panels_are_all_laid_out():
    doc = json.loads(LAYOUT.read_text())

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(doc["layout"])) == sorted(doc["configById"])
    three_d = doc["configById"]["3D!chart"]
    assert three_d["followTf"] == "base_link"
    assert {"/map", "/map_inflated", "/usv/reference_path", "/controller/prediction", "/planner/tree",
            "/usv/hull"} <= set(three_d["topics"])


@pytest.mark.slow
def test_every_topic_and_message_path_of_the_layout_is_in_the_s5_bag(s5_mission):
    topics, paths = layout_references()
    with BagReader(bag_dir(s5_mission, "rbf_ftc")) as reader:
        recorded = {name: t for name, t in reader.topics().items() if t.message_count > 0}
    types = {t: recorded[t].type for t in recorded}
    missing = sorted(t for t in topics if t not in recorded and t not in NOT_YET_PUBLISHED)
    assert not missing, f"the layout names topics the S5 bag does not have: {missing}"
    definitions = MessageDefinitions()
    for topic, path in paths:
        type_name = types.get(topic) or NOT_YET_PUBLISHED[topic]
        definitions.get(type_name)  # registers it and its dependencies in the type store
        kind = leaf_type(definitions.typestore, type_name, path)
        assert kind in ("float64", "float32", "uint8", "int32", "bool", "string"), (topic, path, kind)
        if path.startswith(".header."):
            assert dict(definitions.typestore.fielddefs[type_name][1])["header"][1] == "std_msgs/msg/Header"
