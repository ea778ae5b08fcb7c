"""Message objects from and to plain dicts: what ``rosidl_runtime_py`` does on a full ROS
install (it is not on PyPI). The functions only use the generated classes' own
``get_fields_and_field_types``: no rclpy import.
"""

from __future__ import annotations

import array
from typing import Any, Mapping

import numpy as np


def fill(msg: Any, fields: Mapping[str, Any]) -> Any:
    """Set ``msg``'s fields from a dict (nested dicts for nested messages); float lists
    are assigned whole (fast path of rclpy's array setters)."""
    types = msg.get_fields_and_field_types()
    for key, value in fields.items():
        if key not in types:
            raise KeyError(f"{type(msg).__name__} has no field {key!r}")
        if isinstance(value, dict):  # not typing.Mapping, whose isinstance check costs more than the copy
            fill(getattr(msg, key), value)
        elif types[key].startswith("sequence<double") and not isinstance(value, array.array):
            setattr(msg, key, array.array("d", [float(v) for v in value]))
        else:
            setattr(msg, key, value)
    return msg


def to_dict(msg: Any) -> Any:
    """A message as plain Python (its own field names; arrays as lists)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: to_dict(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple, array.array, np.ndarray)):
        return [to_dict(v) for v in msg]
    if isinstance(msg, np.generic):
        return msg.item()
    return msg
