"""BagWriter / BagReader / message definitions (no ROS graph): round trips through both readers."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from usv_core.recording.errors import RecordingError
from usv_core.recording.metadata import qos_dict
from usv_core.recording.reader import BagReader
from usv_core.recording.typedefs import MessageDefinitions
from usv_core.recording.writer import BagWriter

TS = get_typestore(Stores.ROS2_JAZZY)
DEFS = MessageDefinitions()
HEADER = "std_msgs/msg/Header"
FAULT_STATUS = "usv_interfaces/msg/FaultStatus"


def header_cdr(i: int) -> bytes:
    Header, Time = TS.types[HEADER], TS.types["builtin_interfaces/msg/Time"]
    return bytes(TS.serialize_cdr(Header(stamp=Time(sec=i, nanosec=7), frame_id=f"f{i}"), HEADER))


def fault_cdr(lam: float) -> bytes:
    DEFS.get(FAULT_STATUS)  # registers the usv_interfaces types in DEFS.typestore
    ts = DEFS.typestore
    Status, Fault = ts.types[FAULT_STATUS], ts.types["usv_interfaces/msg/ThrusterFault"]
    Header, Time = ts.types[HEADER], ts.types["builtin_interfaces/msg/Time"]
    msg = Status(header=Header(stamp=Time(sec=1, nanosec=0), frame_id=""),
                 faults=[Fault(thruster=1, kind=1, effectiveness=lam, max_thrust=0.0)])
    return bytes(ts.serialize_cdr(msg, FAULT_STATUS))


@pytest.mark.parametrize("type_name", ["usv_interfaces/msg/FaultStatus", "usv_interfaces/msg/ThrusterCommand",
                                       "usv_interfaces/msg/ControllerStatus", "usv_interfaces/msg/CollisionStatus"])
def test_project_types_get_the_rosidl_type_hash(type_name):
    """Definitions parsed from the installed .msg files hash exactly like rosidl's generated .json."""
    pkg, _, name = type_name.split("/")
    jsons = [Path(p) / "share" / pkg / "msg" / f"{name}.json" for p in os.environ["AMENT_PREFIX_PATH"].split(":")]
    found = [p for p in jsons if p.is_file()]
    assert found, "usv_interfaces is not installed (run scripts/setup.sh)"
    hashes = json.loads(found[0].read_text())["type_hashes"]
    expected = next(h["hash_string"] for h in hashes if h["type_name"] == type_name)
    assert DEFS.get(type_name).rihs01 == expected


def test_unknown_type_is_a_clear_error(tmp_path):
    with pytest.raises(RecordingError, match="no message definition for nope_pkg/msg/Missing"):
        MessageDefinitions(search_prefixes=[tmp_path]).get("nope_pkg/msg/Missing")
    with pytest.raises(RecordingError, match="pkg/msg/Type"):
        DEFS.get("not-a-type")


def test_round_trip_through_rosbags_and_mcap(tmp_path):
    bag = tmp_path / "bag"
    with BagWriter(bag, definitions=DEFS) as w:
        w.add_topic("/h", HEADER, [qos_dict(depth=7)])
        w.add_topic("/usv/fault", FAULT_STATUS, [qos_dict(depth=1, durability="transient_local")])
        for i in range(500):
            w.write("/h", 1_000_000_000 + i * 1_000_000, header_cdr(i))
        w.write("/usv/fault", 1_200_000_000, fault_cdr(0.5))
    assert sorted(p.name for p in bag.iterdir()) == ["bag_0.mcap", "metadata.yaml"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap" and meta["message_count"] == 501
    assert meta["starting_time"]["nanoseconds_since_epoch"] == 1_000_000_000
    assert meta["duration"]["nanoseconds"] == 499_000_000
    by_name = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert by_name["/usv/fault"]["topic_metadata"]["offered_qos_profiles"][0]["durability"] == "transient_local"
    assert by_name["/h"]["message_count"] == 500

    # rosbags (its own reader, types from the bag's definitions)
    with AnyReader([bag]) as reader:
        msgs = [(c.topic, t, reader.deserialize(d, c.msgtype)) for c, t, d in reader.messages()]
    assert [m.frame_id for topic, _, m in msgs if topic == "/h"] == [f"f{i}" for i in range(500)]
    fault = next(m for topic, _, m in msgs if topic == "/usv/fault")
    assert fault.faults[0].effectiveness == 0.5 and fault.faults[0].kind == 1

    # mcap + mcap_ros2 (schemas are self-contained ros2msg text)
    with open(bag / "bag_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = [(ch.topic, m.log_time, d) for _, ch, m, d in reader.iter_decoded_messages()]
        summary = reader.get_summary()
    assert len(decoded) == 501
    assert [d.stamp.sec for topic, _, d in decoded if topic == "/h"] == list(range(500))
    assert next(d for topic, _, d in decoded if topic == "/usv/fault").faults[0].effectiveness == 0.5
    channels = {c.topic: c for c in summary.channels.values()}
    assert channels["/h"].metadata["topic_type_hash"] == DEFS.get(HEADER).rihs01
    assert "offered_qos_profiles" in channels["/h"].metadata

    # our reader
    with BagReader(bag) as r:
        topics = r.topics()
        assert topics["/h"].message_count == 500 and topics["/h"].qos_profiles[0]["depth"] == 7
        raw = list(r.raw(["/h"]))
    assert [m.data for m in raw] == [header_cdr(i) for i in range(500)]


def test_never_overwrites(tmp_path):
    bag = tmp_path / "bag"
    BagWriter(bag).close()
    with pytest.raises(RecordingError, match="refusing to overwrite"):
        BagWriter(bag)
    (tmp_path / "file").write_text("x")
    with pytest.raises(RecordingError, match="not a directory"):
        BagWriter(tmp_path / "file")
    empty = tmp_path / "empty"
    empty.mkdir()
    BagWriter(empty).close()  # an existing empty directory holds nothing to overwrite


def test_flush_period_bounds_the_unflushed_data(tmp_path):
    clock = [0.0]
    w = BagWriter(tmp_path / "bag", flush_period=0.2, monotonic=lambda: clock[0])
    w.add_topic("/h", HEADER)
    size0 = os.path.getsize(w.path / w.file_name)
    w.write("/h", 1, header_cdr(0))
    clock[0] = 0.1
    assert not w.flush_if_due()
    assert os.path.getsize(w.path / w.file_name) == size0  # still in the chunk in memory
    clock[0] = 0.2
    assert w.flush_if_due()  # due: the chunk is on disk now
    assert os.path.getsize(w.path / w.file_name) > size0
    clock[0] = 0.45
    w.write("/h", 2, header_cdr(1))  # a write after the period flushes by itself
    assert w.flushes == 2
    w.close()
    w.close()  # idempotent


@pytest.mark.parametrize("kwargs, match", [(dict(flush_period=0.5), "flush_period"),
                                           (dict(flush_period=0.0), "flush_period"),
                                           (dict(compression="gzip"), "compression")])
def test_invalid_writer_settings(tmp_path, kwargs, match):
    with pytest.raises(RecordingError, match=match):
        BagWriter(tmp_path / "bag", **kwargs)


def test_writing_an_unregistered_topic_or_after_close_fails(tmp_path):
    w = BagWriter(tmp_path / "bag")
    with pytest.raises(RecordingError, match="/nope was not added"):
        w.write("/nope", 1, b"")
    w.add_topic("/h", HEADER)
    with pytest.raises(RecordingError, match="already recorded as"):
        w.add_topic("/h", FAULT_STATUS)
    w.close()
    with pytest.raises(RecordingError, match="closed"):
        w.write("/h", 1, header_cdr(0))


def test_reader_explains_a_bag_without_metadata(tmp_path):
    (tmp_path / "bag").mkdir()
    with pytest.raises(RecordingError, match="recover"):
        BagReader(tmp_path / "bag")
