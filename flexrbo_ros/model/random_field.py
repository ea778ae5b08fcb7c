"""Karhunen-Loeve expansion of a Gaussian field with exponential covariance (Eqs. 13-16, D10).

``C(x1, x2) = exp(-|x1 - x2| / l_cor)`` (unit variance, Eq. 14) on a domain ``[0, a]``.
The analytic eigenpairs are those of the centred domain ``[-c, c]``, ``c = a/2``
(Ghanem & Spanos), shifted to ``[0, a]``; the printed Eqs. 15-16 have sign and
half-length slips, so this module writes them out for the centred domain:

- odd r:  ``1 - l_cor w tan(w c) = 0``,  ``w c`` in ``(k pi, k pi + pi/2)``,
  ``f = cos(w x') / sqrt(c + sin(2 w c)/(2 w))``
- even r: ``l_cor w + tan(w c) = 0``,    ``w c`` in ``(k pi - pi/2, k pi)``,
  ``f = sin(w x') / sqrt(c - sin(2 w c)/(2 w))``
- ``lambda = 2 l_cor / (1 + l_cor^2 w^2)``, with ``x' = x - c``.

:func:`nystrom_eigenpairs` solves the Fredholm equation numerically, as an independent
check of the analytic solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq


@dataclass(frozen=True)
class KLExpansion:
    """The first ``n`` KL terms of the exponential kernel on ``[0, length]``."""

    length: float  #: domain length a [m]
    correlation_length: float  #: l_cor [m]
    eigenvalues: np.ndarray  #: lambda_r [m], descending
    frequencies: np.ndarray  #: w_r [rad/m]
    parity: np.ndarray  #: 0 = cosine (odd r), 1 = sine (even r)
    norms: np.ndarray  #: alpha_r [1/sqrt(m)]

    def eigenfunctions(self, x: np.ndarray) -> np.ndarray:
        """``f_r(x)`` at positions x in [0, length]: shape x.shape + (n,), orthonormal."""
        xc = np.asarray(x, dtype=float)[..., None] - self.length / 2
        arg = self.frequencies * xc
        return self.norms * np.where(self.parity == 0, np.cos(arg), np.sin(arg))

    @property
    def variance_fraction(self) -> float:
        """Share of the field's variance the truncated expansion captures:
        ``sum(lambda_r) / length`` (the kernel's trace is the domain length)."""
        return float(np.sum(self.eigenvalues) / self.length)

    def field(self, x: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """Zero-mean unit-variance field ``sum_r sqrt(lambda_r) f_r(x) xi_r``:
        ``xi`` (S, n), x (...) -> (S, ...)."""
        basis = self.eigenfunctions(x) * np.sqrt(self.eigenvalues)  # (..., n)
        return np.tensordot(np.asarray(xi, float), np.moveaxis(basis, -1, 0), axes=(1, 0))


def kl_expansion(length: float, correlation_length: float, n_terms: int) -> KLExpansion:
    """Analytic KL eigenpairs (Eqs. 15-16, corrected as in the module docstring)."""
    if not (length > 0 and correlation_length > 0 and n_terms >= 1):
        raise ValueError("KL expansion needs length > 0, correlation_length > 0 and n_terms >= 1")
    c = length / 2
    lc = correlation_length
    eps = 1e-12
    freqs, parity = [], []
    k = 0
    while len(freqs) < n_terms:
        # cosine root in (k pi, k pi + pi/2) / c
        g = lambda w: 1 - lc * w * np.tan(w * c)  # noqa: E731
        freqs.append(brentq(g, (k * np.pi + eps) / c, (k * np.pi + np.pi / 2 - eps) / c, xtol=1e-15))
        parity.append(0)
        if len(freqs) == n_terms:
            break
        k += 1
        h = lambda w: lc * w + np.tan(w * c)  # noqa: E731
        freqs.append(brentq(h, (k * np.pi - np.pi / 2 + eps) / c, (k * np.pi - eps) / c, xtol=1e-15))
        parity.append(1)
    w = np.array(freqs)
    par = np.array(parity)
    lam = 2 * lc / (1 + lc**2 * w**2)
    s = np.sin(2 * w * c) / (2 * w)
    norms = 1 / np.sqrt(np.where(par == 0, c + s, c - s))
    order = np.argsort(-lam)
    return KLExpansion(length, lc, lam[order], w[order], par[order], norms[order])


def nystrom_eigenpairs(length: float, correlation_length: float, n_terms: int, n_points: int = 400):
    """Numerical solution of ``int C(x, y) f(y) dy = lambda f(x)`` on [0, length] by the
    Nystrom method with Gauss-Legendre nodes. Returns (eigenvalues (n,), nodes (p,),
    eigenfunctions at the nodes (p, n) normalised in L2)."""
    gp, gw = np.polynomial.legendre.leggauss(n_points)
    x = (gp + 1) * length / 2
    w = gw * length / 2
    C = np.exp(-np.abs(x[:, None] - x[None, :]) / correlation_length)
    sw = np.sqrt(w)
    lam, V = np.linalg.eigh(sw[:, None] * C * sw[None, :])
    order = np.argsort(-lam)[:n_terms]
    return lam[order], x, V[:, order] / sw[:, None]
