"""Plain-Python, strict-JSON form of results (numpy arrays and scalars, tuples, nested
containers). Non-finite floats (``nan``, ``inf``) become ``None`` so that
``json.dumps(..., allow_nan=False)`` works; an unknown type is an error, never a silent
``repr``. Shared by the library's result objects and the command line.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np


def to_jsonable(value: Any) -> Any:
    """``value`` as dicts, lists, floats, ints, bools, strings and ``None``."""
    if isinstance(value, np.ndarray):
        return [to_jsonable(v) for v in value.tolist()]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise TypeError(f"cannot convert {type(value).__name__} to JSON")
