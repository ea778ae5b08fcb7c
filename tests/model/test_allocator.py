"""flexrbo_ros.allocator: with freed memory kept, repeated model calls stop faulting
their pages in again (counted by the kernel, not timed)."""

import json
import os
import subprocess
import sys

import pytest

CHILD = r"""
import json, resource, sys
import numpy as np
from flexrbo_ros import allocator
applied = allocator.keep_freed_memory()
from flexrbo_ros.model.dynamics import tip_vibration
from flexrbo_ros.model.parameters import ManipulatorParameters
P = ManipulatorParameters().override({"uncertainty.correlation": "independent"})  # u = [u_E, u_rho, u_mp]
rng = np.random.default_rng(0)
X = np.broadcast_to([2e-5, 0.002, 0.027], (4096, 3))  # temporaries far above the mmap threshold
u = rng.normal(size=(4096, 3))
tip_vibration(X, P, u, threads=1)  # warm-up: the heap grows to its working size
r0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(3):
    tip_vibration(X, P, u, threads=1)
print(json.dumps({"applied": applied, "faults": (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - r0) / 3}))
"""


def _faults(keep: bool) -> dict:
    env = dict(os.environ, FLEXRBO_KEEP_FREED_MEMORY="1" if keep else "0")
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt")
def test_kept_memory_removes_the_page_faults_of_repeated_model_calls():
    default, kept = _faults(False), _faults(True)
    assert default["applied"] is False and kept["applied"] is True
    # the default allocator hands the large temporaries back and faults them in again
    assert default["faults"] > 1000, default
    assert kept["faults"] < default["faults"] / 20, (default, kept)


def test_the_environment_turns_it_off(monkeypatch):
    from flexrbo_ros import allocator

    monkeypatch.setattr(allocator, "_applied", None)
    monkeypatch.setenv("FLEXRBO_KEEP_FREED_MEMORY", "0")
    assert allocator.keep_freed_memory() is False
    monkeypatch.setattr(allocator, "_applied", None)  # leave no state behind for other tests
