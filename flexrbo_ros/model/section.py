"""Cross-section properties of the rectangular link (decision D1)."""

from __future__ import annotations

import numpy as np


def area(thickness, width):
    """A = b h [m^2]."""
    return np.asarray(width) * np.asarray(thickness)


def second_moment(thickness, width, formula: str = "polar"):
    """Second moment of area I [m^4] used in the bending stiffness EI.

    ``polar`` (default, the formula the paper states for its results):
    ``I = b h (b^2 + h^2) / 12``; ``inplane``: ``h b^3 / 12`` (bending across the width);
    ``outofplane``: ``b h^3 / 12``.
    """
    h = np.asarray(thickness, dtype=float)
    b = np.asarray(width, dtype=float)
    if formula == "polar":
        return b * h * (b**2 + h**2) / 12.0
    if formula == "inplane":
        return h * b**3 / 12.0
    if formula == "outofplane":
        return b * h**3 / 12.0
    raise ValueError(f"unknown section formula {formula!r}; use polar, inplane or outofplane")
