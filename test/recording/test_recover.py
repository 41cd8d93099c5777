"""Crash recovery of bags (no ROS graph): truncated MCAPs become valid bags holding a prefix."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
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
