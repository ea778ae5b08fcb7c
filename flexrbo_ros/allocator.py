"""Keep freed memory in the process for reuse instead of handing it back to the OS.

The model allocates the same large temporaries on every call: peak-search grids,
modal coefficients, stacked FORM stencils. glibc's malloc serves an allocation above
its mmap threshold with fresh pages, and it trims the free top of the heap back to the
OS. Each call therefore faults its pages in again, and the kernel zeroes them again.
For one II-d generation of 45 designs that is about 9,000 minor page faults, and
about 15 % of the generation's time.

:func:`keep_freed_memory` raises both thresholds with ``mallopt``. The pages then stay
mapped and are reused. The cost is a resident size that stays at its peak, bounded by
``trim_threshold`` of free memory kept at the top of the heap (256 MiB by default).

The node executables, the ``flexrbo`` command and the benchmarks call it at start. A
library user may call it once. It changes the whole process, so importing
``flexrbo_ros`` never does it. ``FLEXRBO_KEEP_FREED_MEMORY=0`` in the environment
turns it off everywhere. Where the C library is not glibc, it does nothing.
"""

from __future__ import annotations

import ctypes
import os
import sys

__all__ = ["keep_freed_memory", "MMAP_THRESHOLD", "TRIM_THRESHOLD"]

M_TRIM_THRESHOLD = -1  #: mallopt parameter numbers (glibc <malloc.h>)
M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD = 32 * 2**20  #: [bytes] glibc's largest allowed mmap threshold on 64-bit
TRIM_THRESHOLD = 256 * 2**20  #: [bytes] free heap top kept before trimming

_applied: bool | None = None


def keep_freed_memory(mmap_threshold: int = MMAP_THRESHOLD, trim_threshold: int = TRIM_THRESHOLD) -> bool:
    """Serve allocations below ``mmap_threshold`` [bytes] from the heap, and keep up to
    ``trim_threshold`` [bytes] of its free top mapped (glibc ``mallopt``).

    Returns True if the settings are in force. It returns False if the environment
    turns them off (``FLEXRBO_KEEP_FREED_MEMORY=0``), if the C library is not glibc,
    or if glibc refuses a value. Calling it again does nothing new."""
    global _applied
    if _applied is not None:
        return _applied
    if os.environ.get("FLEXRBO_KEEP_FREED_MEMORY", "1").strip() == "0" or not sys.platform.startswith("linux"):
        _applied = False
        return _applied
    try:
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc (e.g. musl has no mallopt)
        _applied = False
        return _applied
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    _applied = bool(mallopt(M_MMAP_THRESHOLD, int(mmap_threshold))) and bool(mallopt(M_TRIM_THRESHOLD, int(trim_threshold)))
    return _applied
