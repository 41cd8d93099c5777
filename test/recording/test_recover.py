"""Crash recovery of bags (no ROS graph): truncated MCAPs become valid bags holding a prefix."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader

from test_bag_writer import HEADER, header_cdr
from usv_core.recording.errors import RecordingError
from usv_core.recording.recover import main as recover_main, recover_bag
from usv_core.recording.reader import BagReader
from usv_core.recording.writer import BagWriter

N = 600


def _unclosed_bag(tmp_path, flush_every=50):
    """A writer with N messages written and flushed every `flush_every`; returns (writer, sizes
    after each flush: [(file size, messages on disk)])."""
    w = BagWriter(tmp_path / "live")
    w.add_topic("/h", HEADER)
    sizes = []
    for i in range(N):
        w.write("/h", 1_000_000_000 + i * 10_000_000, header_cdr(i))
        if (i + 1) % flush_every == 0:
            w.flush()
            sizes.append((os.path.getsize(w.path / w.file_name), i + 1))
    return w, sizes


def _crash_copy(w: BagWriter, dst, size: int):
    """What a kill -9 at file size `size` leaves: the MCAP cut at `size`, no metadata.yaml."""
    dst.mkdir()
    with open(w.path / w.file_name, "rb") as f:
        (dst / w.file_name).write_bytes(f.read(size))
    return dst


def _frame_ids(bag):
    with AnyReader([bag]) as reader:
        return [reader.deserialize(d, c.msgtype).frame_id for c, _, d in reader.messages()]


def test_a_bag_cut_right_after_a_flush_loses_nothing_flushed(tmp_path):
    w, sizes = _unclosed_bag(tmp_path)
    size, on_disk = sizes[5]
    bag = _crash_copy(w, tmp_path / "crashed", size)
    report = recover_bag(bag)
    assert report.action == "rewritten" and report.messages == on_disk
    assert _frame_ids(bag) == [f"f{i}" for i in range(on_disk)]
    assert (bag / (w.file_name + ".damaged")).is_file()
    w.close()


@pytest.mark.parametrize("seed", range(6))
def test_a_bag_cut_anywhere_recovers_to_a_valid_prefix(tmp_path, seed):
    w, sizes = _unclosed_bag(tmp_path)
    full = os.path.getsize(w.path / w.file_name)
    cut = int(np.random.default_rng(seed).integers(9, full))
    bag = _crash_copy(w, tmp_path / "crashed", cut)
    report = recover_bag(bag, delete_damaged=True)
    ids = _frame_ids(bag)
    assert ids == [f"f{i}" for i in range(len(ids))]  # a prefix, in order, nothing corrupted
    expected_min = max([n for s, n in sizes if s <= cut], default=0)
    assert len(ids) >= expected_min  # every chunk completely on disk is recovered
    assert report.messages == len(ids)
    assert sorted(p.name for p in bag.iterdir()) == [w.file_name, "metadata.yaml"]
    w.close()


def test_a_complete_bag_is_left_alone_and_missing_metadata_is_rebuilt(tmp_path):
    bag = tmp_path / "bag"
    with BagWriter(bag) as w:
        w.add_topic("/h", HEADER)
        for i in range(20):
            w.write("/h", i + 1, header_cdr(i))
    before = (bag / "bag_0.mcap").read_bytes()
    assert recover_bag(bag).action == "none"
    (bag / "metadata.yaml").unlink()
    report = recover_bag(bag)
    assert report.action == "metadata" and report.messages == 20
    assert (bag / "bag_0.mcap").read_bytes() == before
    with BagReader(bag) as r:
        assert r.topics()["/h"].message_count == 20


def test_errors_and_cli(tmp_path, capsys):
    with pytest.raises(RecordingError, match="does not exist"):
        recover_bag(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(RecordingError, match="no .mcap"):
        recover_bag(tmp_path / "empty")
    assert recover_main([str(tmp_path / "empty")]) == 1
    w, sizes = _unclosed_bag(tmp_path)
    bag = _crash_copy(w, tmp_path / "crashed", sizes[2][0])
    w.close()
    env = dict(os.environ)
    out = subprocess.run([sys.executable, "-m", "usv_core.recording.recover", str(bag)], env=env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "rewritten" in out.stdout and f"{sizes[2][1]} messages" in out.stdout
    assert _frame_ids(bag) == [f"f{i}" for i in range(sizes[2][1])]


def _chunks(data: bytes) -> list[tuple[int, int, int]]:
    """(start, end, uncompressed size) of the compressed records of each MCAP Chunk record
    (opcode 0x06: start/end time, uncompressed size and CRC, compression, records)."""
    chunks, offset = [], 8                                   # after the magic
    while offset + 9 <= len(data):
        opcode, length = data[offset], int.from_bytes(data[offset + 1:offset + 9], "little")
        body = offset + 9
        if opcode == 0x06:
            size = int.from_bytes(data[body + 16:body + 24], "little")
            name_len = int.from_bytes(data[body + 28:body + 32], "little")
            records = body + 32 + name_len + 8
            chunks.append((records, body + length, size))
        offset = body + length
    return chunks


def _silent_bit_flip(data: bytes, start: int, end: int, size: int) -> bytes:
    """`data` with one bit of the zstd data [start, end) flipped such that zstd still
    decompresses it to `size` bytes, but different ones: only the chunk's CRC can tell."""
    import zstandard
    original = zstandard.ZstdDecompressor().decompress(data[start:end], max_output_size=size)
    for pos in range(start + (end - start) // 2, end):
        for bit in range(8):
            flipped = bytearray(data)
            flipped[pos] ^= 1 << bit
            try:
                out = zstandard.ZstdDecompressor().decompress(bytes(flipped[start:end]), max_output_size=size)
            except zstandard.ZstdError:
                continue
            if len(out) == size and out != original:
                return bytes(flipped)
    raise AssertionError("no silent bit flip found")


def test_a_flipped_bit_in_a_chunk_ends_the_recovery_at_a_clean_prefix(tmp_path):
    """A chunk whose zstd data decompresses but to other bytes (one flipped bit) fails its CRC:
    recovery keeps the chunks before it, byte for byte, and nothing from it or after it."""
    from mcap.reader import make_reader
    w, sizes = _unclosed_bag(tmp_path)
    size, on_disk = sizes[-1]
    bag = _crash_copy(w, tmp_path / "crashed", size)
    w.close()
    mcap_file = bag / w.file_name
    data = mcap_file.read_bytes()
    chunks = _chunks(data)
    assert len(chunks) == on_disk // 50
    mcap_file.write_bytes(_silent_bit_flip(data, *chunks[4]))
    report = recover_bag(bag)
    with open(mcap_file, "rb") as f:
        recovered = [m.data for _, _, m in make_reader(f).iter_messages()]
    assert recovered == [header_cdr(i) for i in range(200)], f"recovered {len(recovered)} messages"
    assert report.messages == 200 and "crc" in report.stop_reason.lower(), report.stop_reason


def test_recovered_metadata_spans_the_recovered_messages(tmp_path):
    """metadata.yaml of a recovered bag: starting time = the first recovered message's log time,
    duration = last - first (messages every 10 ms from t = 1 s), for both a rewritten MCAP and a
    complete MCAP whose metadata.yaml was lost."""
    w, sizes = _unclosed_bag(tmp_path)
    size, on_disk = sizes[3]
    bag = _crash_copy(w, tmp_path / "crashed", size)
    w.close()
    report = recover_bag(bag)
    first, last = 1_000_000_000, 1_000_000_000 + (on_disk - 1) * 10_000_000
    assert (report.start_ns, report.end_ns) == (first, last)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["starting_time"]["nanoseconds_since_epoch"] == first
    assert info["duration"]["nanoseconds"] == last - first == (on_disk - 1) * 10_000_000
    assert info["files"][0]["duration"]["nanoseconds"] == last - first
    with BagReader(bag) as r:
        assert (r.start_time_ns, r.end_time_ns) == (first, last + 1)     # rosbags: the end is exclusive
    (bag / "metadata.yaml").unlink()
    assert recover_bag(bag).action == "metadata"
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert (info["starting_time"]["nanoseconds_since_epoch"], info["duration"]["nanoseconds"]) == (first, last - first)
