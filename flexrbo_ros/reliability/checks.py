"""Argument checks shared by the reliability methods: one clear ValueError each."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["count", "limit_state_values"]


def count(name: str, value: Any, lo: int) -> int:
    """``value`` as an int >= ``lo``; a bool, a float (2.5, or even 3.0) or a string is
    refused rather than truncated."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer >= {lo}, got {value!r}")
    if value < lo:
        raise ValueError(f"{name} must be >= {lo}, got {value}")
    return int(value)


def limit_state_values(values: Any, n: int) -> np.ndarray:
    """The ``n`` values a limit state returned, as floats; booleans, complex numbers,
    objects and a wrong count are refused (``g`` must be a real function)."""
    arr = np.asarray(values)
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"limit state must return real numbers, got an array of dtype {arr.dtype}")
    arr = arr.astype(float, copy=False).reshape(-1)
    if arr.shape != (n,):
        raise ValueError(f"limit state returned {arr.size} values for {n} points")
    return arr
