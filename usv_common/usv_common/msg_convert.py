"""A message decoded with a bag's own definition -> the installed rclpy class, field by field.

For replaying a bag whose type has changed since it was recorded (its RIHS01 type hash differs
from the installed one's): fields with the same name are copied (nested messages and sequences of
them recursively), fields the bag does not have keep the installed class's default, fields the
installed class no longer has are dropped.
"""
from __future__ import annotations

import functools
import re

import numpy as np

from usv_common.topics import message_class

_NESTED = re.compile(r"^(?:sequence<)?([a-z0-9_]+)/([A-Za-z0-9_]+)(?:,\s*\d+)?>?(\[\d*\])?$")


@functools.lru_cache(maxsize=None)
def _element_class(type_string: str):
    """The message class of a field type string ('std_msgs/Header', 'sequence<pkg/Type>',
    'pkg/Type[3]'), None for a primitive or a string."""
    match = _NESTED.match(type_string)
    return message_class(f"{match.group(1)}/msg/{match.group(2)}") if match else None


def to_installed(decoded, cls):
    """An instance of the rclpy message class `cls` holding `decoded`'s fields (see the module)."""
    msg = cls()
    for name, type_string in cls.get_fields_and_field_types().items():
        if not hasattr(decoded, name):
            continue
        value = getattr(decoded, name)
        element = _element_class(type_string)
        if element is not None and isinstance(value, (list, tuple)):
            value = [to_installed(v, element) for v in value]
        elif element is not None:
            value = to_installed(value, element)
        elif isinstance(value, np.ndarray):
            value = value.tolist()
        setattr(msg, name, value)
    return msg
