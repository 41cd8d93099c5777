"""Recover a bag the recorder could not close (kill -9, power loss): `python -m
usv_core.recording.recover BAG_DIR [--delete-damaged]`.

What a killed BagWriter leaves is an MCAP without summary and footer (its last chunk possibly cut
off) and no metadata.yaml. Recovery scans the file record by record (mcap StreamReader, chunk CRCs
checked) up to the first incomplete or corrupt record, copies every schema, channel and message
found into a new, properly finished MCAP, and writes metadata.yaml from what it copied. The damaged
file is kept as `<name>.mcap.damaged` (or deleted with --delete-damaged). Only the chunk being
filled when the process died is lost: at most the writer's flush period (<= 0.2 s).

A bag whose MCAP is complete but whose metadata.yaml is missing gets its metadata.yaml rebuilt
without rewriting the MCAP; a complete bag is left alone.
"""
from __future__ import annotations

import argparse
import dataclasses
import logging
import os
import sys
from pathlib import Path

from mcap.records import Channel, Footer, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer as McapWriter

from usv_core.recording.errors import RecordingError
from usv_core.recording.metadata import (METADATA_FILE, TopicRecord, bag_metadata, load_qos_profiles,
                                         serialized_metadata, write_metadata)
from usv_core.recording.writer import LIBRARY

LOG = logging.getLogger(__name__)
DAMAGED_SUFFIX = ".damaged"


@dataclasses.dataclass
class RecoveryReport:
    bag_dir: Path
    action: str                    # "none" (bag complete) | "metadata" (rebuilt) | "rewritten"
    messages: int = 0              # messages in the recovered bag
    topics: dict[str, int] = dataclasses.field(default_factory=dict)  # topic -> messages
    start_ns: int = 0
    end_ns: int = 0                # log time of the last recovered message
    stop_reason: str = ""          # why the scan ended before a footer ("" = footer reached)
    damaged_file: Path | None = None

    def summary(self) -> str:
        if self.action == "none":
            return f"{self.bag_dir}: complete bag, nothing to recover ({self.messages} messages)"
        span = (self.end_ns - self.start_ns) * 1e-9
        text = (f"{self.bag_dir}: {self.action}; {self.messages} messages on {len(self.topics)} topics, "
                f"{span:.3f} s")
        if self.stop_reason:
            text += f"; scan stopped at: {self.stop_reason}"
        if self.damaged_file is not None:
            text += f"; damaged file kept as {self.damaged_file.name}"
        return text


class _Topics:
    """Channel/schema bookkeeping of a scan, for metadata.yaml."""

    def __init__(self):
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.counts: dict[int, int] = {}
        self.start_ns: int | None = None
        self.end_ns = 0

    def message(self, m: Message) -> None:
        self.counts[m.channel_id] = self.counts.get(m.channel_id, 0) + 1
        self.start_ns = m.log_time if self.start_ns is None else min(self.start_ns, m.log_time)
        self.end_ns = max(self.end_ns, m.log_time)

    def records(self) -> list[TopicRecord]:
        out = []
        for cid, ch in self.channels.items():
            schema = self.schemas.get(ch.schema_id)
            type_name = schema.name if schema is not None else ""
            out.append(TopicRecord(ch.topic, type_name, ch.metadata.get("topic_type_hash", ""),
                                   load_qos_profiles(ch.metadata.get("offered_qos_profiles", "")),
                                   self.counts.get(cid, 0)))
        return out


def _scan(path: Path, on_record=None) -> tuple[_Topics, bool, str]:
    """Read records of `path` until the footer or the first broken record.

    Returns (bookkeeping, footer_seen, stop_reason). `on_record(record)` sees every schema, channel
    and message in file order.
    """
    topics = _Topics()
    footer = False
    reason = ""
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, Schema):
                    topics.schemas[record.id] = record
                elif isinstance(record, Channel):
                    topics.channels[record.id] = record
                elif isinstance(record, Message):
                    if record.channel_id not in topics.channels:
                        reason = f"message on unknown channel {record.channel_id}"
                        break
                    topics.message(record)
                elif isinstance(record, Footer):
                    footer = True
                    continue
                else:
                    continue
                if on_record is not None:
                    on_record(record)
        except Exception as exc:  # noqa: BLE001 - any decoding failure marks the end of the usable data
            reason = (f"truncated or corrupt record after byte {stream.tell()} of {path.stat().st_size} "
                      f"({type(exc).__name__}: {exc})")
    return topics, footer, reason


def _rewrite(src: Path, dst: Path) -> tuple[_Topics, str]:
    """Copy the readable part of `src` into a finished MCAP at `dst`."""
    with open(dst, "xb") as out:
        writer = McapWriter(out, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library=f"{LIBRARY} (recovered)")
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}
        pending_schemas: dict[int, Schema] = {}

        def copy(record):
            if isinstance(record, Schema):
                pending_schemas[record.id] = record
            elif isinstance(record, Channel):
                if record.id in channel_ids:
                    return
                sid = 0
                if record.schema_id:
                    if record.schema_id not in schema_ids:
                        s = pending_schemas[record.schema_id]
                        schema_ids[record.schema_id] = writer.register_schema(s.name, s.encoding, s.data)
                    sid = schema_ids[record.schema_id]
                channel_ids[record.id] = writer.register_channel(record.topic, record.message_encoding, sid,
                                                                 dict(record.metadata))
            elif isinstance(record, Message):
                writer.add_message(channel_ids[record.channel_id], record.log_time, record.data,
                                   record.publish_time, record.sequence)

        topics, _footer, reason = _scan(src, copy)
        meta = bag_metadata([src.name], topics.records(), topics.start_ns or 0, topics.end_ns)
        writer.add_metadata("rosbag2", {"serialized_metadata": serialized_metadata(meta)})
        writer.finish()
    return topics, reason


def recover_bag(bag_dir: str | Path, *, delete_damaged: bool = False) -> RecoveryReport:
    """Make `bag_dir` a valid rosbag2 bag again (see the module docstring)."""
    bag_dir = Path(bag_dir)
    if not bag_dir.is_dir():
        raise RecordingError(f"bag directory {bag_dir} does not exist")
    files = sorted(p for p in bag_dir.glob("*.mcap") if p.is_file())
    if not files:
        raise RecordingError(f"no .mcap file in {bag_dir}")
    if len(files) > 1:
        raise RecordingError(f"{bag_dir} holds {len(files)} .mcap files; recovery handles single-file bags")
    mcap = files[0]
    topics, footer, reason = _scan(mcap)
    has_meta = (bag_dir / METADATA_FILE).is_file()
    report = RecoveryReport(bag_dir, "none")
    if footer and has_meta:
        report.messages = sum(topics.counts.values())
    elif footer:
        report.action = "metadata"
    else:
        tmp = mcap.with_name(mcap.name + ".recovering")
        if tmp.exists():
            tmp.unlink()  # our own leftover from an interrupted recovery
        topics, reason = _rewrite(mcap, tmp)
        damaged = mcap.with_name(mcap.name + DAMAGED_SUFFIX)
        if damaged.exists():
            raise RecordingError(f"{damaged} already exists; move it away before recovering again")
        os.replace(mcap, damaged)
        os.replace(tmp, mcap)
        if delete_damaged:
            damaged.unlink()
        else:
            report.damaged_file = damaged
        report.action = "rewritten"
        report.stop_reason = reason
    if report.action != "none":
        records = topics.records()
        write_metadata(bag_dir, bag_metadata([mcap.name], records, topics.start_ns or 0, topics.end_ns,
                                             {"recovered_by": LIBRARY}))
        report.messages = sum(r.message_count for r in records)
    report.topics = {ch.topic: topics.counts.get(cid, 0) for cid, ch in topics.channels.items()}
    report.start_ns, report.end_ns = topics.start_ns or 0, topics.end_ns
    LOG.info(report.summary())
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m usv_core.recording.recover",
                                     description="Turn what a killed recorder left on disk into a valid bag.")
    parser.add_argument("bag_dir", type=Path, help="the bag directory (holding one .mcap)")
    parser.add_argument("--delete-damaged", action="store_true",
                        help="delete the damaged original instead of keeping it as *.mcap.damaged")
    args = parser.parse_args(argv)
    try:
        report = recover_bag(args.bag_dir, delete_damaged=args.delete_damaged)
    except RecordingError as exc:
        print(f"recover: {exc}", file=sys.stderr)
        return 1
    print(report.summary())
    return 0


if __name__ == "__main__":
    sys.exit(main())
