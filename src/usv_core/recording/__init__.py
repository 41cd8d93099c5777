"""rosbag2-layout MCAP bags from raw CDR (no rclpy): writing, crash recovery, reading.

* typedefs.py — message definitions: the Jazzy type store plus types parsed from installed
  `share/<pkg>/msg/*.msg` files (e.g. usv_interfaces), with rosidl-equal RIHS01 hashes;
* writer.py   — BagWriter: chunked MCAP flushed at least every `flush_period` s, metadata.yaml on
  close, never overwrites;
* recover.py  — turns what a `kill -9` left on disk into a valid bag (`python -m
  usv_core.recording.recover BAG_DIR`);
* reader.py   — topic list and raw / decoded message iteration (rosbags AnyReader).
"""
from usv_core.recording.errors import RecordingError  # noqa: F401
