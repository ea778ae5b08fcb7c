"""Seeds: every random draw of the library comes from ``numpy.random.default_rng(seed)``.

:func:`generator` is the one place a seed becomes a Generator, so that a bad seed is
one clear ``ValueError`` wherever it is given (a string, a negative or fractional
number, a bool), never numpy's error from deep inside a sampler.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["generator", "check_seed"]

_NUMPY_SEEDS = (np.random.SeedSequence, np.random.BitGenerator, np.random.Generator)


def _is_entropy(value: Any) -> bool:
    return not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, np.integer)) and value >= 0


def check_seed(seed: Any, name: str = "seed") -> Any:
    """``seed`` unchanged when ``numpy.random.default_rng`` takes it as a seed: None, an
    int >= 0, a sequence of them, a SeedSequence, a BitGenerator or a Generator."""
    if seed is None or isinstance(seed, _NUMPY_SEEDS) or _is_entropy(seed):
        return seed
    if isinstance(seed, (list, tuple, np.ndarray)) and len(seed) and all(_is_entropy(v) for v in np.ravel(seed)):
        return seed
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
        raise ValueError(f"{name} must be >= 0, got {seed}")
    raise ValueError(f"{name} must be an integer >= 0 (or a numpy SeedSequence or Generator, or None), got {seed!r}")


def generator(seed: Any, name: str = "seed") -> np.random.Generator:
    """``numpy.random.default_rng(seed)`` after :func:`check_seed` (a Generator is
    returned as it is, as numpy does)."""
    return np.random.default_rng(check_seed(seed, name))
