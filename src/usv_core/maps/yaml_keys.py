"""Typed access to the keys of a map or scenario YAML file; every error names file and key."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import yaml

from usv_core.maps.errors import MapDataError, MapMetadataError, MapNotFoundError, is_file

_MISSING = object()


def read_yaml_mapping(path: Path, what: str) -> dict:
    """The top-level mapping of the YAML file `path` (`what` names it in errors)."""
    if not is_file(path):
        raise MapNotFoundError(f"{what} {path} does not exist")
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise MapDataError(f"{what} {path} cannot be read: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise MapMetadataError(f"{what} {path} is not valid YAML: {exc}") from exc
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise MapMetadataError(f"{what} {path} is not valid YAML: {exc}") from exc
    except RecursionError:
        raise MapMetadataError(f"{what} {path} is not valid YAML: nested too deeply") from None
    if not isinstance(doc, dict):
        raise MapMetadataError(f"{what} {path} must be a mapping of keys, got {type(doc).__name__}")
    return doc


def _as_float(value) -> float:
    """float(value), with an integer too large for a float (YAML has arbitrary-precision
    integers) as infinity instead of an OverflowError."""
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


class Keys:
    """Reads keys of `doc` (from `source`), raising MapMetadataError('<source>: key ...')."""

    def __init__(self, doc: Mapping[str, Any], source: str, prefix: str = ""):
        self.doc, self.source, self.prefix = doc, source, prefix

    def _name(self, key: str) -> str:
        return f"{self.prefix}{key}"

    def fail(self, key: str, msg: str) -> MapMetadataError:
        return MapMetadataError(f"{self.source}: key '{self._name(key)}' {msg}")

    def _get(self, key: str, default):
        value = self.doc.get(key, _MISSING)
        if value is _MISSING or value is None:
            if default is _MISSING:
                raise MapMetadataError(f"{self.source}: missing key '{self._name(key)}'")
            return default
        return value

    def value(self, key: str):
        """The raw value of a required key."""
        return self._get(key, _MISSING)

    def number(self, key: str, default=_MISSING, *, lo: float = -math.inf, hi: float = math.inf,
               lo_open: bool = False) -> float:
        value = self._get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, got {value!r} ({type(value).__name__})")
        value = _as_float(value)
        if not math.isfinite(value):
            raise self.fail(key, f"must be finite, got {value}")
        if value < lo or value > hi or (lo_open and value == lo):
            bound = f"> {lo}" if lo_open else f">= {lo}"
            raise self.fail(key, f"must be {bound} and <= {hi}, got {value}")
        return value

    def string(self, key: str, default=_MISSING, choices=None) -> str:
        value = self._get(key, default)
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"must be a non-empty string, got {value!r}")
        if choices is not None and value not in choices:
            raise self.fail(key, f"must be one of {list(choices)}, got {value!r}")
        return value

    def numbers(self, key: str, length: int, default=_MISSING) -> list[float]:
        value = self._get(key, default)
        if not isinstance(value, (list, tuple)) or len(value) != length or any(
                isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(_as_float(v))
                for v in value):
            raise self.fail(key, f"must be a list of {length} finite numbers, got {value!r}")
        return [float(v) for v in value]

    def mapping(self, key: str) -> "Keys":
        value = self._get(key, _MISSING)
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a mapping, got {value!r}")
        return Keys(value, self.source, prefix=f"{self._name(key)}.")
