"""Threads for large model calls: independent blocks of rows evaluated side by side.

A row of :func:`flexrbo_ros.model.dynamics.tip_vibration` never depends on the other
rows of its call (linear or nonlinear), so a large call can be cut into blocks evaluated
in threads. numpy releases the GIL inside its array loops, which is where a large call
spends its time; below :data:`MIN_ROWS_PER_THREAD` rows a block costs more in overhead
than it gains, so smaller calls are not cut. The results are the same bits whatever the
number of threads (``tests/model/test_parallel.py``).

How many threads: ``threads=`` of the call, else the process default
:func:`set_threads`, else the environment variable ``FLEXRBO_THREADS``, else the CPUs
this process may run on. Several processes sharing the cores (reliability workers)
should use one each; the reliability node sets that (parameter ``model_threads``).
"""

from __future__ import annotations

import concurrent.futures
import os
import threading
from collections.abc import Callable, Sequence
from typing import TypeVar

from .parameters import ParameterError

__all__ = ["MIN_ROWS_PER_THREAD", "default_threads", "set_threads", "blocks", "run_blocks"]

#: rows below which a call is not cut further among threads
MIN_ROWS_PER_THREAD = 128

_override: int | None = None
_pool: concurrent.futures.ThreadPoolExecutor | None = None
_pool_size = 0
_lock = threading.Lock()

T = TypeVar("T")


def _check(n, what: str) -> int:
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ParameterError(f"{what} must be an integer >= 1, got {n!r}")
    return n


def set_threads(n: int | None) -> None:
    """Process default of the model's threads (``None``: back to ``FLEXRBO_THREADS`` or
    the CPU count)."""
    global _override
    _override = None if n is None else _check(n, "threads")


def default_threads() -> int:
    """The threads a call uses when it does not say (see the module docstring)."""
    if _override is not None:
        return _override
    env = os.environ.get("FLEXRBO_THREADS", "").strip()
    if env:
        try:
            return _check(int(env), "FLEXRBO_THREADS")
        except ValueError:
            raise ParameterError(f"FLEXRBO_THREADS must be an integer >= 1, got {env!r}") from None
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def blocks(n_rows: int, threads: int, max_rows: int) -> list[slice]:
    """Row blocks of a call of ``n_rows``: at most ``max_rows`` each (memory), and about
    ``n_rows / threads`` when that is at least :data:`MIN_ROWS_PER_THREAD`."""
    size = min(max_rows, max(MIN_ROWS_PER_THREAD, -(-n_rows // _check(threads, "threads"))))
    return [slice(lo, min(n_rows, lo + size)) for lo in range(0, n_rows, size)]


def run_blocks(fn: Callable[[slice], T], parts: Sequence[slice], threads: int) -> list[T]:
    """``[fn(p) for p in parts]``, in up to ``threads`` threads when there are several parts."""
    threads = _check(threads, "threads")
    if threads == 1 or len(parts) < 2:
        return [fn(p) for p in parts]
    global _pool, _pool_size
    with _lock:
        if _pool is None or _pool_size < threads:
            old = _pool
            _pool = concurrent.futures.ThreadPoolExecutor(max_workers=threads, thread_name_prefix="flexrbo-model")
            _pool_size = threads
            if old is not None:
                old.shutdown(wait=False)
        pool = _pool
    # one task per thread, each taking every threads-th part: at most ``threads`` at once
    # even when the shared pool is larger (an earlier call asked for more)
    def worker(k: int) -> list[T]:
        return [fn(p) for p in parts[k::threads]]

    done = [f.result() for f in [pool.submit(worker, k) for k in range(min(threads, len(parts)))]]
    out: list[T] = [None] * len(parts)  # type: ignore[list-item]
    for k, results in enumerate(done):
        out[k::threads] = results
    return out
