"""Argument checks shared by the reliability methods: one clear ValueError each."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from flexrbo_ros.seeding import check_seed

__all__ = ["GBatch", "count", "limit_state_values", "problem_points", "problem_seeds"]

#: K limit states in one function: ``g_batch(u, k_index) -> (N,)`` for ``u`` of shape
#: ``(N, dim)`` and the problem index ``k_index`` ``(N,)`` of each row
GBatch = Callable[[np.ndarray, np.ndarray], np.ndarray]

#: seeds that stand for one stream of draws (anything else is a sequence of per-problem seeds)
_ONE_SEED = (int, np.integer, np.random.SeedSequence, np.random.Generator, np.random.BitGenerator)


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


def problem_points(name: str, value: Any, K: int, dim: int) -> np.ndarray:
    """``value`` as K finite standard-normal points ``(K, dim)``: one ``(dim,)`` point for
    every problem (a read-only broadcast) or one row per problem."""
    points = np.asarray(value, dtype=float)
    if points.shape not in ((dim,), (K, dim)):
        raise ValueError(f"{name} must have shape ({dim},) or ({K}, {dim}), not {points.shape}")
    if not np.isfinite(points).all():
        raise ValueError(f"{name} must be finite")
    return np.broadcast_to(points, (K, dim))


def problem_seeds(seed: Any, K: int) -> tuple[list, bool]:
    """The seed of each of K problems and whether one seed is shared by all (common random
    numbers): one seed (an int, a SeedSequence, a Generator, a BitGenerator or None) or a
    sequence of K of them."""
    if seed is None or (isinstance(seed, _ONE_SEED) and not isinstance(seed, (bool, np.bool_))):
        return [check_seed(seed)] * K, True
    if isinstance(seed, (str, bytes, bool, np.bool_)):
        check_seed(seed)  # one clear error, not a sequence of characters
    try:
        seeds = list(seed)
    except TypeError:
        raise ValueError(f"seed must be an int, a numpy SeedSequence or Generator, or a sequence of K={K} of "
                         f"them, got {seed!r}") from None
    if len(seeds) != K:
        raise ValueError(f"seed must be one value or a sequence of K={K} seeds, got {len(seeds)}")
    return [check_seed(v, f"seed[{k}]") for k, v in enumerate(seeds)], False
