"""Shared timing helper of the benchmarks (files starting with '_' are not run by make bench)."""

from __future__ import annotations

import time

import numpy as np


def best_of(f, repeat=3):
    """(fastest wall time [s] of ``repeat`` calls of ``f``, the result of that call)."""
    best, out = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        res = f()
        dt = time.perf_counter() - t
        if dt < best:
            best, out = dt, res
    return best, out
