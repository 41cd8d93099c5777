"""rosbag2 `metadata.yaml` (version 9, Jazzy) and the QoS profile dictionaries it holds."""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

BAG_FORMAT_VERSION = 9  # rosbag2 Jazzy
METADATA_FILE = "metadata.yaml"

#: Fields of one QoS profile as rosbag2 v9 writes them (names lower-case, durations {sec, nsec}).
QOS_KEYS = ("history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
            "liveliness_lease_duration", "avoid_ros_namespace_conventions")


def qos_dict(history: str = "keep_last", depth: int = 10, reliability: str = "reliable",
             durability: str = "volatile", liveliness: str = "automatic",
             deadline_ns: int = 0, lifespan_ns: int = 0, lease_ns: int = 0,
             avoid_ros_namespace_conventions: bool = False) -> dict[str, Any]:
    """One offered QoS profile in rosbag2 v9 form."""
    def duration(ns: int) -> dict[str, int]:
        return {"sec": int(ns // 1_000_000_000), "nsec": int(ns % 1_000_000_000)}
    return {"history": history, "depth": int(depth), "reliability": reliability, "durability": durability,
            "deadline": duration(deadline_ns), "lifespan": duration(lifespan_ns), "liveliness": liveliness,
            "liveliness_lease_duration": duration(lease_ns),
            "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions)}


def dump_qos_profiles(profiles: Sequence[Mapping[str, Any]]) -> str:
    """The YAML string rosbag2 stores in an MCAP channel's `offered_qos_profiles` metadata."""
    return yaml.safe_dump([dict(p) for p in profiles], default_flow_style=False, sort_keys=False).strip() \
        if profiles else ""


def load_qos_profiles(text: str | Sequence[Mapping[str, Any]] | None) -> list[dict[str, Any]]:
    """Inverse of dump_qos_profiles (also accepts the already-parsed list of metadata.yaml)."""
    if not text:
        return []
    items = yaml.safe_load(text) if isinstance(text, str) else text
    return [dict(p) for p in items or []]


@dataclasses.dataclass
class TopicRecord:
    """One topic of a bag as metadata.yaml lists it."""

    name: str
    type: str
    type_hash: str
    qos_profiles: list[dict[str, Any]]
    message_count: int = 0


def bag_metadata(files: Sequence[str], topics: Sequence[TopicRecord], start_ns: int, end_ns: int,
                 custom_data: Mapping[str, str] | None = None) -> dict[str, Any]:
    """The metadata.yaml mapping of a single-file MCAP bag."""
    count = sum(t.message_count for t in topics)
    if count == 0:
        start_ns = end_ns = 0
    duration = max(0, end_ns - start_ns)
    return {"rosbag2_bagfile_information": {
        "version": BAG_FORMAT_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start_ns},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type, "serialization_format": "cdr",
                                "offered_qos_profiles": [dict(p) for p in t.qos_profiles],
                                "type_description_hash": t.type_hash},
             "message_count": t.message_count}
            for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": list(files),
        "files": [{"path": f, "starting_time": {"nanoseconds_since_epoch": start_ns},
                   "duration": {"nanoseconds": duration}, "message_count": count} for f in files],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": "jazzy",
    }}


def write_metadata(bag_dir: str | Path, metadata: Mapping[str, Any]) -> Path:
    """Write metadata.yaml atomically (temporary file + rename)."""
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump(dict(metadata), default_flow_style=False, sort_keys=False))
    os.replace(tmp, path)
    return path


def serialized_metadata(metadata: Mapping[str, Any]) -> str:
    """The YAML text rosbag2 also stores inside the MCAP (metadata record 'rosbag2')."""
    return yaml.safe_dump(dict(metadata["rosbag2_bagfile_information"]), default_flow_style=False,
                          sort_keys=False).strip()
