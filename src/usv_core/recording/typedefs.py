"""Message definitions for bag schemas: rosbags' Jazzy type store, extended on demand with types
parsed from the `.msg` files of installed packages (`<prefix>/share/<pkg>/msg/<Type>.msg`, the
prefixes of AMENT_PREFIX_PATH by default), so project types such as usv_interfaces/msg/FaultStatus
get the same concatenated definition text and RIHS01 type hash that rosidl and rosbag2 produce.
"""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Iterable, Sequence

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import TypesysError

from usv_core.recording.errors import RecordingError


@dataclasses.dataclass(frozen=True)
class TypeDefinition:
    name: str      # pkg/msg/Type
    encoding: str  # "ros2msg"
    text: str      # the definition with its dependencies, as rosbag2 stores it in the MCAP schema
    rihs01: str    # RIHS01_<sha256>, the type description hash


def default_search_prefixes() -> list[Path]:
    """The install prefixes of AMENT_PREFIX_PATH (where `share/<pkg>/msg` lives)."""
    return [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]


def _split(type_name: str) -> tuple[str, str, str]:
    parts = type_name.split("/")
    if len(parts) == 2:  # "pkg/Type"
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts) or parts[1] != "msg":
        raise RecordingError(f"message type name must look like 'pkg/msg/Type', got {type_name!r}")
    return parts[0], parts[1], parts[2]


def _referenced(desc) -> Iterable[str]:
    """Type names a parsed field description refers to (rosbags' (Nodetype, payload) tuples)."""
    kind, payload = desc
    if isinstance(payload, str):
        if "/" in payload:
            yield payload
    elif isinstance(payload, tuple) and payload and isinstance(payload[0], tuple):
        yield from _referenced(payload[0])  # ARRAY / SEQUENCE: ((inner), size)


class MessageDefinitions:
    """Looks up (and caches) TypeDefinitions; raises RecordingError when a type is unknown."""

    def __init__(self, search_prefixes: Sequence[str | Path] | None = None):
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self._prefixes = [Path(p) for p in (search_prefixes if search_prefixes is not None
                                            else default_search_prefixes())]
        self._cache: dict[str, TypeDefinition] = {}

    def _msg_file(self, type_name: str) -> Path:
        pkg, sub, name = _split(type_name)
        for prefix in self._prefixes:
            path = prefix / "share" / pkg / sub / f"{name}.msg"
            if path.is_file():
                return path
        raise RecordingError(f"no message definition for {type_name}: {pkg}/{sub}/{name}.msg not found under "
                             f"share/ of {[str(p) for p in self._prefixes] or 'no prefixes (AMENT_PREFIX_PATH empty)'}")

    def _ensure_registered(self, type_name: str, _depth: int = 0) -> None:
        if type_name in self.typestore.fielddefs:
            return
        if _depth > 32:
            raise RecordingError(f"message definition of {type_name}: dependency chain too deep")
        path = self._msg_file(type_name)
        try:
            types = get_types_from_msg(path.read_text(), type_name)
        except (OSError, TypesysError) as exc:
            raise RecordingError(f"cannot parse {path} for {type_name}: {exc}") from None
        self.typestore.register(types)
        for _consts, fields in types.values():
            for _field_name, desc in fields:
                for dep in _referenced(desc):
                    self._ensure_registered(dep, _depth + 1)

    def get(self, type_name: str) -> TypeDefinition:
        """The definition of `type_name` ('pkg/msg/Type')."""
        cached = self._cache.get(type_name)
        if cached is not None:
            return cached
        _split(type_name)
        self._ensure_registered(type_name)
        try:
            text, _md5 = self.typestore.generate_msgdef(type_name, ros_version=2)
            rihs01 = self.typestore.hash_rihs01(type_name)
        except (TypesysError, KeyError) as exc:
            raise RecordingError(f"cannot build the definition of {type_name}: {exc}") from None
        definition = TypeDefinition(type_name, "ros2msg", text, rihs01)
        self._cache[type_name] = definition
        return definition

    def changed(self, type_name: str, recorded_hash: str) -> bool:
        """A bag recorded `type_name` with a RIHS01 hash that is not the installed type's (no
        hash recorded, or a type without a .msg to hash: False, nothing to tell)."""
        if not recorded_hash:
            return False
        try:
            return self.get(type_name).rihs01 != recorded_hash
        except RecordingError:
            return False
