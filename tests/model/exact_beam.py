"""Exact natural frequencies of a hub + uniform Euler-Bernoulli beam + tip mass.

Derived independently of the FE code (used as truth by the tests). With the total
transverse displacement Y(x) = A cos bx + B sin bx + C cosh bx + D sinh bx,
b^4 = rho A w^2 / (E I), and the hub rigidly attached at x = 0:

- Y(0) = 0                                  (the link is pinned at the hub axis)
- -I_h w^2 Y'(0) = E I Y''(0)               (hub: I_h phi'' = E I w''(0), phi = Y'(0))
  (I_h = 0: pinned-free; I_h -> inf: clamped-free, Y'(0) = 0)
- Y''(L) = 0                                (no moment at the tip)
- E I Y'''(L) = -m_p w^2 Y(L)               (shear balances the tip mass inertia)

The frequencies are the roots of the 4x4 determinant, found by bracketing sign changes
of a scaled determinant on a fine grid and refining with brentq.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq


def _matrix(beta, L, EI, rhoA, hub_inertia, tip_mass, clamped):
    w2 = beta**4 * EI / rhoA
    c, s, ch, sh = np.cos(beta * L), np.sin(beta * L), np.cosh(beta * L), np.sinh(beta * L)
    rows = [[1.0, 0.0, 1.0, 0.0]]
    if clamped:
        rows.append([0.0, 1.0, 0.0, 1.0])  # Y'(0) = 0
    else:
        # I_h w^2 Y'(0) + EI Y''(0) = 0, divided by beta^2 EI
        k = hub_inertia * w2 / (beta * EI)
        rows.append([-1.0, k, 1.0, k])
    rows.append([-c, -s, ch, sh])  # Y''(L)/beta^2
    k = tip_mass * w2 / (EI * beta**3)
    rows.append([s + k * c, -c + k * s, sh + k * ch, ch + k * sh])  # Y'''/b^3 + m w^2 Y/(EI b^3)
    return np.array(rows)


def exact_frequencies(n, L, EI, rhoA, hub_inertia=0.0, tip_mass=0.0, clamped=False):
    """The first ``n`` non-zero natural frequencies [rad/s]."""

    def f(beta):
        A = _matrix(beta, L, EI, rhoA, hub_inertia, tip_mass, clamped)
        return np.linalg.det(A) / np.cosh(beta * L) ** 2

    grid = np.linspace(1e-3 / L, (n + 2) * np.pi / L, 20000 * (n + 2))
    vals = np.array([f(b) for b in grid])
    roots = []
    for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
        if np.sign(fa) != np.sign(fb):
            r = brentq(f, a, b, xtol=1e-14)
            # reject poles (the tan-like scaling never creates them, but be safe)
            if abs(f(r)) < 1e-6:
                roots.append(r)
        if len(roots) == n:
            break
    beta = np.array(roots)
    return beta**2 * np.sqrt(EI / rhoA)
