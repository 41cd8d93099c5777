"""Parameters declared once: a config dataclass field carries name, description, unit, default
and range / choices, and everything else reads them from there.

    @dataclasses.dataclass(frozen=True)
    class MPCConfig:
        horizon: int = param(20, "Prediction horizon N", unit="steps", lo=1, hi=200)
        weights: MPCWeights = section(MPCWeights)

* the core validates a config against its fields (`check_params`, called by each config's
  `validate()`, which adds the rules that relate several fields);
* the nodes declare one ROS parameter per field (`usv_common.params.declare_config`), with the
  description, the range and the choices as the parameter descriptor, and build the config from
  the declared values;
* the docs' parameter tables are generated from the same fields (`param_rows`).

A field's type annotation is the parameter's type: bool, int, float, str, tuple[float, ...] (a
list of numbers) or tuple[str, ...]. A `section` field holds a nested config whose parameters are
named `<section>.<field>` (e.g. `mpc.weights.heading`); a flat section's keep their own names
(`section(CostWeights, flat=True)`: `omega1`, for a group whose public names have no prefix). Ranges are inclusive, as ROS 2's
parameter descriptors are; every float must be finite.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import typing
from typing import Any, Iterator

_SPEC = "param"
_SECTION = "section"
_FLAT = "flat"

#: Parameter kinds, from the field's type annotation.
KINDS = {bool: "bool", int: "int", float: "float", str: "str",
         tuple[float, ...]: "floats", tuple[str, ...]: "strs"}


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """What a parameter is: everything but its value."""

    description: str
    unit: str = ""                  # SI unit of the value ("" = none / not a quantity)
    lo: float | None = None         # inclusive lower bound (numbers)
    hi: float | None = None         # inclusive upper bound (numbers)
    choices: tuple[str, ...] = ()   # allowed values (strings)
    length: int | None = None       # required number of elements (lists)

    def problem(self, kind: str, value: Any) -> str | None:
        """Why `value` is not a valid value of this parameter (None if it is)."""
        if kind == "bool":
            return None if isinstance(value, bool) else f"must be true or false, got {value!r}"
        if kind in ("int", "float"):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    (kind == "int" and int(value) != value):
                return f"must be {'an integer' if kind == 'int' else 'a number'}, got {value!r}"
            if not math.isfinite(value):
                return f"must be finite, got {value}"
            if (self.lo is not None and value < self.lo) or (self.hi is not None and value > self.hi):
                return f"must be in {self.range_text()}, got {value:g}"
            return None
        if kind == "str":
            if not isinstance(value, str):
                return f"must be a string, got {value!r}"
            if self.choices and value not in self.choices:
                return f"must be one of {list(self.choices)}, got {value!r}"
            return None
        items = list(value) if isinstance(value, (list, tuple)) else None
        if items is None:
            return f"must be a list, got {value!r}"
        if self.length is not None and len(items) != self.length:
            return f"must have {self.length} elements, got {len(items)}"
        if kind == "floats" and not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                        and math.isfinite(v) for v in items):
            return f"must be finite numbers, got {items}"
        if kind == "strs" and not all(isinstance(v, str) for v in items):
            return f"must be strings, got {items}"
        return None

    def range_text(self) -> str:
        """The range as the docs and error messages write it: '[lo, hi] unit'."""
        lo = "-inf" if self.lo is None else number_text(self.lo)
        hi = "inf" if self.hi is None else number_text(self.hi)
        return f"[{lo}, {hi}]" + (f" {self.unit}" if self.unit else "")


def number_text(v: float) -> str:
    """A number as people write it: 1000, 0.001, 1e-06 -> 1e-6, 2147483647 as is."""
    if isinstance(v, int) or (float(v).is_integer() and abs(v) < 1e5):
        return str(int(v))
    text = f"{v:.6g}"
    mantissa, _, exponent = text.partition("e")
    return f"{mantissa}e{int(exponent)}" if exponent else text


def param(default, description: str, *, unit: str = "", lo: float | None = None,
          hi: float | None = None, choices: tuple[str, ...] = (), length: int | None = None):
    """A config field that is a parameter (see the module docstring)."""
    spec = ParamSpec(description, unit, lo, hi, tuple(choices), length)
    return dataclasses.field(default=default, metadata={_SPEC: spec})


def section(cls, flat: bool = False):
    """A config field holding the nested config `cls` (its parameters are `<field>.<name>`, or
    `<name>` when `flat`)."""
    return dataclasses.field(default_factory=cls, metadata={_SECTION: cls, _FLAT: flat})


def _section_prefix(f: dataclasses.Field, prefix: str) -> str:
    return prefix if f.metadata[_FLAT] else f"{prefix}{f.name}."


@dataclasses.dataclass(frozen=True)
class ParamField:
    """One parameter of a config class, with its full dotted name."""

    name: str        # e.g. "mpc.weights.heading"
    kind: str        # one of KINDS' values
    default: Any
    spec: ParamSpec


@functools.lru_cache(maxsize=None)
def _hints(cls) -> dict:
    return typing.get_type_hints(cls)


def param_fields(cls, prefix: str = "") -> Iterator[ParamField]:
    """Every parameter of config class `cls`, sections expanded, in declaration order."""
    hints = _hints(cls)
    for f in dataclasses.fields(cls):
        if _SECTION in f.metadata:
            yield from param_fields(f.metadata[_SECTION], _section_prefix(f, prefix))
        elif _SPEC in f.metadata:
            kind = KINDS.get(hints[f.name])
            if kind is None:
                raise TypeError(f"{cls.__name__}.{f.name}: unsupported parameter type {hints[f.name]}")
            yield ParamField(prefix + f.name, kind, f.default, f.metadata[_SPEC])


def config_from_values(cls, values: dict[str, Any], prefix: str = ""):
    """An instance of `cls` from flat `values` {dotted name: value}; missing names keep their
    defaults. (Unknown names are the caller's to refuse.) Lists become tuples."""
    kwargs = {}
    for f in dataclasses.fields(cls):
        name = prefix + f.name
        if _SECTION in f.metadata:
            kwargs[f.name] = config_from_values(f.metadata[_SECTION], values, _section_prefix(f, prefix))
        elif _SPEC in f.metadata and name in values:
            kwargs[f.name] = _typed(KINDS.get(_hints(cls)[f.name]), values[name])
    return cls(**kwargs)


def _typed(kind: str | None, value):
    """YAML / command-line values as the field's type: an integer for a float parameter becomes a
    float (a ROS message would serialise it as garbage), a list a tuple."""
    if kind == "float" and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if kind == "floats" and isinstance(value, (list, tuple)):
        return tuple(float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value)
    if isinstance(value, list):
        return tuple(value)
    return value


def load_config(cls, values: dict[str, Any], error: type[Exception], prefix: str = ""):
    """The validated config of flat `values` {dotted name: value} (a parameter file's section, a
    campaign's factors); `error` naming unknown names, and whatever `validate()` refuses."""
    known = [p.name for p in param_fields(cls, prefix)]
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise error(f"unknown parameter(s) {unknown} (known: {', '.join(known)})")
    return config_from_values(cls, values, prefix).validate()


def check_params(config, error: type[Exception], prefix: str = "") -> None:
    """Raise `error` naming the first parameter of `config` (sections included) whose value is
    outside its declared type, range, choices or length."""
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if _SECTION in f.metadata:
            check_params(value, error, _section_prefix(f, prefix))
        elif _SPEC in f.metadata:
            kind = KINDS[_hints(type(config))[f.name]]
            problem = f.metadata[_SPEC].problem(kind, value)
            if problem is not None:
                raise error(f"{prefix}{f.name} {problem}")


def param_rows(cls, prefix: str = "") -> list[tuple[str, str, str, str]]:
    """(name, default, range / choices, description) of each parameter: the docs' table rows."""
    rows = []
    for p in param_fields(cls, prefix):
        s = p.spec
        if p.kind in ("int", "float"):
            allowed = s.range_text() if (s.lo is not None or s.hi is not None) else s.unit
        elif s.choices:
            allowed = ", ".join(f"`{c}`" for c in s.choices)
        elif s.length is not None:
            allowed = f"{s.length} numbers" + (f" ({s.unit})" if s.unit else "")
        else:
            allowed = s.unit
        rows.append((p.name, _default_text(p.default), allowed, s.description))
    return rows


def _default_text(value) -> str:
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, tuple):
        return "`[" + ", ".join(_value_text(v) for v in value) + "]`"
    return f"`{_value_text(value)}`"


def _value_text(v) -> str:
    if isinstance(v, str):
        return f"'{v}'"
    if isinstance(v, float):
        text = number_text(v)
        return text + ".0" if text.lstrip("-").isdigit() else text
    return str(v)
