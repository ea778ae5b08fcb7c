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


def design_mix(n: int, params, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """``n`` rows of (design, u) for per-run costs: designs uniform inside Table 6's
    bounds and u ~ N(0, I) of ``params``' uncertain inputs, both from ``default_rng(seed)``:
    (X (n, 3), U (n, dim))."""
    from flexrbo_ros.model.parameters import DESIGN_LOWER, DESIGN_UPPER
    from flexrbo_ros.model.uncertainty import UncertaintyModel

    rng = np.random.default_rng(seed)
    X = DESIGN_LOWER + (DESIGN_UPPER - DESIGN_LOWER) * rng.random((n, 3))
    return X, rng.standard_normal((n, UncertaintyModel(params).dim))


def keep_freed_memory() -> str:
    """Apply :func:`flexrbo_ros.allocator.keep_freed_memory`, as the nodes and the CLI do,
    and say so (a line for the bench's header)."""
    from flexrbo_ros.allocator import keep_freed_memory as keep

    on = keep()
    return ("allocator: freed memory kept for reuse (flexrbo_ros.allocator; FLEXRBO_KEEP_FREED_MEMORY=0 to compare)"
            if on else "allocator: glibc defaults (flexrbo_ros.allocator not applied)")
