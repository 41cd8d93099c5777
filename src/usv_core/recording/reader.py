"""Reading bags (rosbags AnyReader): topics with their QoS, raw or decoded messages in log-time order.

Types are rebuilt from the definitions stored in the bag, so project types (usv_interfaces) decode
without any installed package.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Iterator, Sequence

from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import ReaderError
from rosbags.typesys import Stores, get_typestore

from usv_core.recording.errors import RecordingError
from usv_core.recording.metadata import qos_dict


@dataclasses.dataclass(frozen=True)
class BagTopic:
    name: str
    type: str
    message_count: int
    qos_profiles: list[dict[str, Any]]  # rosbag2 v9 form (see metadata.qos_dict)
    type_hash: str = ""                 # RIHS01 type description hash as recorded ("" if none)


@dataclasses.dataclass(frozen=True)
class RawMessage:
    topic: str
    type: str
    log_time_ns: int
    data: bytes


def _qos_to_dict(q) -> dict[str, Any]:
    def ns(t) -> int:
        return int(t.sec) * 1_000_000_000 + int(t.nsec)
    return qos_dict(q.history.name.lower(), q.depth, q.reliability.name.lower(), q.durability.name.lower(),
                    q.liveliness.name.lower(), ns(q.deadline), ns(q.lifespan), ns(q.liveliness_lease_duration),
                    q.avoid_ros_namespace_conventions)


class BagReader:
    """`with BagReader(path) as bag:` topics(), raw(topics), decoded(topics)."""

    def __init__(self, bag_dir: str | Path):
        self.path = Path(bag_dir)
        if not (self.path / "metadata.yaml").is_file():
            raise RecordingError(f"{self.path} is not a rosbag2 bag (no metadata.yaml); if the recorder was "
                                 f"killed, run: python -m usv_core.recording.recover {self.path}")
        self._reader = AnyReader([self.path], default_typestore=get_typestore(Stores.ROS2_JAZZY))

    def __enter__(self) -> "BagReader":
        try:
            self._reader.open()
        except (AnyReaderError, ReaderError) as exc:
            raise RecordingError(f"cannot read bag {self.path}: {exc}") from None
        except Exception as exc:  # noqa: BLE001 - a damaged file fails in the decoders' own errors
            raise RecordingError(f"cannot read bag {self.path}: corrupt ({type(exc).__name__}: {exc})") from exc
        return self

    def __exit__(self, *exc) -> None:
        self._reader.close()

    @property
    def start_time_ns(self) -> int:
        return self._reader.start_time

    @property
    def end_time_ns(self) -> int:
        return self._reader.end_time

    def topics(self) -> dict[str, BagTopic]:
        out = {}
        for c in self._reader.connections:
            qos = [_qos_to_dict(q) for q in getattr(c.ext, "offered_qos_profiles", [])]
            prev = out.get(c.topic)
            count = c.msgcount + (prev.message_count if prev else 0)
            out[c.topic] = BagTopic(c.topic, c.msgtype, count, qos or (prev.qos_profiles if prev else []),
                                    c.digest if str(c.digest).startswith("RIHS01_") else "")
        return out

    def _connections(self, topics: Sequence[str] | None):
        if topics is None:
            return list(self._reader.connections)
        known = {c.topic for c in self._reader.connections}
        missing = [t for t in topics if t not in known]
        if missing:
            raise RecordingError(f"bag {self.path} has no topic(s) {missing}; it has {sorted(known)}")
        return [c for c in self._reader.connections if c.topic in set(topics)]

    def raw(self, topics: Sequence[str] | None = None) -> Iterator[RawMessage]:
        """Serialized messages of `topics` (None = all) in log-time order; RecordingError where the
        bag turns out to be damaged (after the messages before that point)."""
        for conn, t, data in self._messages(topics):
            yield RawMessage(conn.topic, conn.msgtype, t, bytes(data))

    def decode(self, raw: RawMessage) -> Any:
        """`raw` decoded with the bag's own definition of its type; RecordingError if it cannot be."""
        try:
            return self._reader.deserialize(raw.data, raw.type)
        except Exception as exc:  # noqa: BLE001 - a damaged message
            raise RecordingError(f"bag {self.path}: cannot decode a {raw.type} on {raw.topic} at "
                                 f"log time {raw.log_time_ns} ns: {type(exc).__name__}: {exc}") from exc

    def decoded(self, topics: Sequence[str] | None = None) -> Iterator[tuple[str, int, Any]]:
        """(topic, log time ns, message object) in log-time order; RecordingError as raw()."""
        for conn, t, data in self._messages(topics):
            yield conn.topic, t, self.decode(RawMessage(conn.topic, conn.msgtype, t, data))

    def _messages(self, topics):
        """The reader's messages; a damaged chunk (checksum, compression, record layout) fails in
        rosbags' or the decompressor's own exceptions: they become one RecordingError."""
        connections = self._connections(topics)
        last = None
        try:
            for conn, t, data in self._reader.messages(connections=connections):
                last = t
                yield conn, t, data
        except Exception as exc:  # noqa: BLE001 - see the docstring
            where = f"after log time {last} ns" if last is not None else "before its first message"
            raise RecordingError(f"bag {self.path} is corrupt {where}: {type(exc).__name__}: {exc}") from exc


def read_messages(bag_dir: str | Path, topic: str) -> list[tuple[int, Any]]:
    """All (log time ns, decoded message) of one topic."""
    with BagReader(bag_dir) as bag:
        return [(t, m) for _, t, m in bag.decoded([topic])]
