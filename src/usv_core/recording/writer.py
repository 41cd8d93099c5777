"""BagWriter: a rosbag2 bag (directory with metadata.yaml + one .mcap) written from raw CDR.

Crash safety: the MCAP is chunked, and the chunk in progress is closed and written to the file
(`mcap.writer.Writer.flush`) whenever `flush_period` seconds have passed since the last flush —
checked on every write and by `flush_if_due()`, which the recorder calls from a timer — so a
`kill -9` loses at most the last `flush_period` s of messages plus what the OS had not yet handed
over; `recover.py` turns the truncated file into a valid bag. A clean `close()` writes the MCAP
summary and metadata.yaml (atomically).

Never overwrites: the bag directory must not exist or be empty, and the MCAP file is opened in
exclusive-create mode.
"""
from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from mcap.writer import CompressionType, Writer as McapWriter

from usv_core.recording.errors import RecordingError
from usv_core.recording.metadata import (TopicRecord, bag_metadata, dump_qos_profiles,
                                         serialized_metadata, write_metadata)
from usv_core.recording.typedefs import MessageDefinitions

LOG = logging.getLogger(__name__)
LIBRARY = "usv_core.recording"
COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
MAX_FLUSH_PERIOD = 0.2  # s, the longest a message may wait in memory (crash safety)


def mcap_file_name(bag_dir: Path) -> str:
    """rosbag2's file naming: <bag name>_0.mcap."""
    return f"{bag_dir.name}_0.mcap"


def prepare_bag_dir(bag_dir: str | Path) -> Path:
    """Create the bag directory; RecordingError if it exists and is not empty (never overwrite)."""
    path = Path(bag_dir)
    if path.exists():
        if not path.is_dir():
            raise RecordingError(f"output {path} exists and is not a directory; refusing to overwrite it")
        if any(path.iterdir()):
            raise RecordingError(f"output {path} already exists and is not empty; refusing to overwrite a bag")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RecordingError(f"cannot create output directory {path}: {exc}") from None
    return path


class BagWriter:
    """Write raw CDR messages to a new rosbag2 MCAP bag at `bag_dir`."""

    def __init__(self, bag_dir: str | Path, *, flush_period: float = 0.1, compression: str = "zstd",
                 chunk_size: int = 4 * 1024 * 1024, definitions: MessageDefinitions | None = None,
                 custom_data: Mapping[str, str] | None = None,
                 monotonic: Callable[[], float] = time.monotonic):
        if not (0.0 < flush_period <= MAX_FLUSH_PERIOD):
            raise RecordingError(f"flush_period must be in (0, {MAX_FLUSH_PERIOD}] s, got {flush_period}")
        if compression not in COMPRESSION:
            raise RecordingError(f"compression must be one of {sorted(COMPRESSION)}, got {compression!r}")
        self.path = prepare_bag_dir(bag_dir)
        self.file_name = mcap_file_name(self.path)
        self.definitions = definitions or MessageDefinitions()
        self.flush_period = float(flush_period)
        self._custom_data = dict(custom_data or {})
        self._monotonic = monotonic
        try:
            self._stream = open(self.path / self.file_name, "xb")
        except OSError as exc:
            raise RecordingError(f"cannot create {self.path / self.file_name}: {exc}") from None
        self._mcap = McapWriter(self._stream, chunk_size=chunk_size, compression=COMPRESSION[compression])
        self._mcap.start(profile="ros2", library=LIBRARY)
        self._stream.flush()
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._topics: dict[str, TopicRecord] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self._last_flush = self._monotonic()
        self.flushes = 0
        self.closed = False

    # --- topics ---------------------------------------------------------------------------------------
    def add_topic(self, name: str, type_name: str, qos_profiles: Sequence[Mapping[str, Any]] = ()) -> int:
        """Register a topic (once); returns its channel id. RecordingError for an unknown type."""
        self._require_open()
        if name in self._channels:
            existing = self._topics[name]
            if existing.type != type_name:
                raise RecordingError(f"topic {name} is already recorded as {existing.type}, not {type_name}")
            return self._channels[name]
        definition = self.definitions.get(type_name)
        schema_id = self._schemas.get(type_name)
        if schema_id is None:
            schema_id = self._mcap.register_schema(type_name, definition.encoding, definition.text.encode())
            self._schemas[type_name] = schema_id
        qos = [dict(p) for p in qos_profiles]
        channel_id = self._mcap.register_channel(
            name, "cdr", schema_id,
            {"offered_qos_profiles": dump_qos_profiles(qos), "topic_type_hash": definition.rihs01})
        self._channels[name] = channel_id
        self._topics[name] = TopicRecord(name, type_name, definition.rihs01, qos)
        return channel_id

    @property
    def topics(self) -> dict[str, TopicRecord]:
        return dict(self._topics)

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self._topics.values())

    # --- messages ------------------------------------------------------------------------------------
    def write(self, topic: str, log_time_ns: int, data: bytes, publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message of a registered topic."""
        self._require_open()
        channel = self._channels.get(topic)
        if channel is None:
            raise RecordingError(f"topic {topic} was not added to the bag")
        record = self._topics[topic]
        self._mcap.add_message(channel, log_time=int(log_time_ns), data=data,
                               publish_time=int(publish_time_ns if publish_time_ns is not None else log_time_ns),
                               sequence=record.message_count)
        record.message_count += 1
        if self._start_ns is None or log_time_ns < self._start_ns:
            self._start_ns = int(log_time_ns)
        self._end_ns = max(self._end_ns, int(log_time_ns))
        self.flush_if_due()

    def flush_if_due(self) -> bool:
        """Flush when `flush_period` s have passed since the last flush; True if it flushed."""
        if self.closed or self._monotonic() - self._last_flush < self.flush_period:
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Close the chunk in progress and hand everything written so far to the OS."""
        self._require_open()
        self._mcap.flush()
        self._last_flush = self._monotonic()
        self.flushes += 1

    # --- closing -------------------------------------------------------------------------------------
    def metadata(self) -> dict[str, Any]:
        return bag_metadata([self.file_name], list(self._topics.values()), self._start_ns or 0, self._end_ns,
                            self._custom_data)

    def close(self) -> Path:
        """Finish the MCAP (summary, rosbag2 metadata record) and write metadata.yaml. Idempotent."""
        if self.closed:
            return self.path
        meta = self.metadata()
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": serialized_metadata(meta)})
        self._mcap.finish()
        self._stream.close()
        write_metadata(self.path, meta)
        self.closed = True
        LOG.info("closed bag %s: %d messages on %d topics", self.path, self.message_count, len(self._topics))
        return self.path

    def _require_open(self) -> None:
        if self.closed:
            raise RecordingError(f"bag {self.path} is closed")

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
