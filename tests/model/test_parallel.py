"""Threads of large model calls: the same bits whatever the threads, and sane settings."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from flexrbo_ros.model import parallel
from flexrbo_ros.model.dynamics import tip_vibration
from flexrbo_ros.model.parameters import DESIGN_LOWER, DESIGN_UPPER, ManipulatorParameters, ParameterError

PARAMS = ManipulatorParameters().override({"uncertainty.correlation": "independent"})  # u = [u_E, u_rho, u_mp]


def _rows(n, seed):
    rng = np.random.default_rng(seed)
    return DESIGN_LOWER + (DESIGN_UPPER - DESIGN_LOWER) * rng.random((n, 3)), rng.standard_normal((n, 3))


def test_blocks_cover_the_rows_once_and_respect_both_limits():
    for n, threads, max_rows in [(1, 4, 4096), (300, 2, 4096), (15000, 2, 4096), (1000, 3, 256), (129, 2, 100)]:
        parts = parallel.blocks(n, threads, max_rows)
        covered = np.concatenate([np.arange(n)[p] for p in parts])
        np.testing.assert_array_equal(covered, np.arange(n))
        sizes = [p.stop - p.start for p in parts]
        assert max(sizes) <= max_rows
        if n >= 2 * parallel.MIN_ROWS_PER_THREAD and max_rows >= n // threads:
            assert len(parts) >= threads  # a large call is shared by every thread
        if n < 2 * parallel.MIN_ROWS_PER_THREAD and n <= max_rows:
            assert len(parts) == 1  # a small call is not cut


def test_run_blocks_keeps_order_and_never_exceeds_the_threads_asked_for():
    parallel.run_blocks(lambda p: p, [slice(0, 1), slice(1, 2)], 8)  # a larger pool exists now
    running, peak, lock = [0], [0], threading.Lock()

    def fn(p):
        with lock:
            running[0] += 1
            peak[0] = max(peak[0], running[0])
        time.sleep(0.01)
        with lock:
            running[0] -= 1
        return p.start

    parts = [slice(k, k + 1) for k in range(9)]
    assert parallel.run_blocks(fn, parts, 2) == list(range(9))
    assert peak[0] == 2
    assert parallel.run_blocks(fn, parts, 1) == list(range(9))


def test_linear_tip_vibration_is_the_same_bits_in_one_thread_or_several():
    designs, u = _rows(700, seed=3)
    one = tip_vibration(designs, PARAMS, u, threads=1)
    assert len(parallel.blocks(700, 3, 4096)) >= 3  # cut into one block per thread
    np.testing.assert_array_equal(tip_vibration(designs, PARAMS, u, threads=3), one)
    np.testing.assert_array_equal(tip_vibration(designs, PARAMS, u, threads=2, chunk=100), one)


def test_nonlinear_tip_vibration_is_the_same_bits_in_one_thread_or_several(monkeypatch):
    monkeypatch.setattr(parallel, "MIN_ROWS_PER_THREAD", 4)  # a few rows in several blocks
    designs, u = _rows(24, seed=4)
    one = tip_vibration(designs, PARAMS, u, fidelity="nonlinear", threads=1)
    assert len(parallel.blocks(24, 3, 256)) == 3
    np.testing.assert_array_equal(tip_vibration(designs, PARAMS, u, fidelity="nonlinear", threads=3), one)
    np.testing.assert_array_equal(tip_vibration(designs, PARAMS, u, fidelity="nonlinear", threads=2, chunk=5), one)


def test_thread_settings_and_their_errors(monkeypatch):
    try:
        parallel.set_threads(3)
        assert parallel.default_threads() == 3
        parallel.set_threads(None)
        monkeypatch.setenv("FLEXRBO_THREADS", "5")
        assert parallel.default_threads() == 5
        monkeypatch.setenv("FLEXRBO_THREADS", "many")
        with pytest.raises(ParameterError, match="FLEXRBO_THREADS"):
            parallel.default_threads()
        monkeypatch.delenv("FLEXRBO_THREADS")
        assert parallel.default_threads() >= 1
        for bad in (0, -1, 1.5, True, "2"):
            with pytest.raises(ParameterError, match="threads"):
                parallel.set_threads(bad)
        designs, u = _rows(3, 0)
        with pytest.raises(ParameterError, match="threads"):
            tip_vibration(designs, PARAMS, u, threads=0)
    finally:
        parallel.set_threads(None)
