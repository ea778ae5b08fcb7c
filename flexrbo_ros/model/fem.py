"""Finite-element matrices of the hub + flexible link + tip mass (Eqs. 3-10, D5-D6).

Coordinates ``q = [phi, u_1, theta_1, ..., u_n, theta_n]`` (``1 + 2n``): the hub angle and,
per node, the transverse deflection and slope in the rotating frame; the link is clamped to
the hub at node 0. Element integrals of Eq. 3 are evaluated by Gauss-Legendre quadrature
so that the mass per length ``rho A`` and the bending stiffness ``E I`` may vary along the
link (the KL random fields of Eqs. 13-18); with uniform properties the quadrature is exact
(the integrands are polynomials of degree <= 6 and ``n_gauss >= 4``).

Everything is batched: properties are given per sample as arrays of shape
``(S, n_elements, n_gauss)`` and the matrices come back with a leading sample axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

DEFAULT_GAUSS = 6


def hermite(xi: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite shape functions N (Eq. 2) and their second x-derivatives B at ``xi = x/l``.

    Returns two arrays of shape ``xi.shape + (4,)`` for ``[u_a, theta_a, u_b, theta_b]``.
    """
    xi = np.asarray(xi, dtype=float)[..., None]
    l = length
    N = np.concatenate(
        [1 - 3 * xi**2 + 2 * xi**3, l * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, l * (-(xi**2) + xi**3)],
        axis=-1,
    )
    B = np.concatenate([(-6 + 12 * xi) / l**2, (-4 + 6 * xi) / l, (6 - 12 * xi) / l**2, (-2 + 6 * xi) / l], axis=-1)
    return N, B


@dataclass(frozen=True)
class Mesh:
    """Quadrature mesh of ``n_elements`` equal elements on ``[0, length]``.

    ``x`` (E, G) global positions of the Gauss points [m], ``w`` (E, G) their weights [m];
    ``basis_*`` are the global matrices that each point contributes per unit ``rho A`` or
    ``E I``, so that assembly is one contraction per matrix.
    """

    length: float
    n_elements: int
    n_gauss: int
    x: np.ndarray
    w: np.ndarray
    basis_mass_hub: np.ndarray  # (E, G): w x^2                         -> m_phiphi
    basis_mass_coupling: np.ndarray  # (E, G, 2n): w x N                -> m_phipsi
    basis_mass_elastic: np.ndarray  # (E, G, 2n, 2n): w N^T N           -> M_psipsi
    basis_stiffness: np.ndarray  # (E, G, 2n, 2n): w B^T B               -> K_psipsi

    @property
    def n_dof(self) -> int:
        return 1 + 2 * self.n_elements

    @property
    def element_length(self) -> float:
        return self.length / self.n_elements

    @property
    def tip_index(self) -> int:
        """Index of the tip deflection u_n in q."""
        return self.n_dof - 2


@lru_cache(maxsize=64)
def mesh(length: float, n_elements: int, n_gauss: int = DEFAULT_GAUSS) -> Mesh:
    """The (cached) quadrature mesh and assembly bases."""
    l = length / n_elements
    gp, gw = np.polynomial.legendre.leggauss(n_gauss)
    xi = (gp + 1) / 2
    N, B = hermite(xi, l)  # (G, 4)
    x = (np.arange(n_elements)[:, None] + xi[None, :]) * l  # (E, G)
    w = np.broadcast_to(gw * l / 2, (n_elements, n_gauss)).copy()
    n_el = 2 * n_elements
    # local dof a of element e -> global elastic dof (node 0 is clamped: dropped)
    scatter = np.zeros((n_elements, 4, n_el))
    for e in range(n_elements):
        for a in range(4):
            g = 2 * (e - 1) + a  # element e spans nodes e and e+1; node k>=1 starts at 2(k-1)
            if g >= 0:
                scatter[e, a, g] = 1.0
    Ng = np.einsum("ga,eai->egi", N, scatter)  # (E, G, 2n)
    Bg = np.einsum("ga,eai->egi", B, scatter)
    basis_mass_hub = w * x**2
    basis_mass_coupling = (w * x)[..., None] * Ng
    basis_mass_elastic = w[..., None, None] * Ng[..., :, None] * Ng[..., None, :]
    basis_stiffness = w[..., None, None] * Bg[..., :, None] * Bg[..., None, :]
    for arr in (x, w, basis_mass_hub, basis_mass_coupling, basis_mass_elastic, basis_stiffness):
        arr.setflags(write=False)
    return Mesh(length, n_elements, n_gauss, x, w, basis_mass_hub, basis_mass_coupling, basis_mass_elastic, basis_stiffness)


@dataclass(frozen=True)
class Matrices:
    """Batched system matrices at ``q = 0`` (Eq. 10), leading axis = samples.

    ``M`` (S, d, d) mass [kg, kg m, kg m^2 blocks]; ``K`` (S, d, d) stiffness;
    ``M_elastic`` (S, 2n, 2n) the block ``M^psipsi`` (tip mass included) used by the
    nonlinear terms of D6: ``m_phiphi(psi) = M[0, 0] + psi^T M_elastic psi``.
    """

    M: np.ndarray
    K: np.ndarray
    mesh: Mesh

    @property
    def M_elastic(self) -> np.ndarray:
        return self.M[:, 1:, 1:]

    @property
    def n_samples(self) -> int:
        return self.M.shape[0]


def assemble(
    rho_a: np.ndarray, ei: np.ndarray, hub_inertia: np.ndarray, tip_mass: np.ndarray, m: Mesh
) -> Matrices:
    """Assemble M(q=0) and K for S samples (Eqs. 4-6 and 10 with D5's corrections).

    ``rho_a``, ``ei``: mass per length [kg/m] and bending stiffness [N m^2] at the Gauss
    points, broadcastable to (S, E, G); ``hub_inertia`` [kg m^2] and ``tip_mass`` [kg]: (S,).
    The tip mass adds ``m_p L^2`` to the hub term, ``m_p L`` to the hub/tip coupling and
    ``m_p`` to the tip deflection (D5).
    """
    hub_inertia = np.atleast_1d(np.asarray(hub_inertia, dtype=float))
    tip_mass = np.atleast_1d(np.asarray(tip_mass, dtype=float))
    S = np.broadcast_shapes(hub_inertia.shape, tip_mass.shape, np.shape(rho_a)[:1] or (1,), np.shape(ei)[:1] or (1,))[0]
    shape = (S, m.n_elements, m.n_gauss)
    rho_a = np.broadcast_to(rho_a, shape)
    ei = np.broadcast_to(ei, shape)
    d = m.n_dof
    L = m.length
    M = np.empty((S, d, d))
    M[:, 0, 0] = np.einsum("seg,eg->s", rho_a, m.basis_mass_hub) + hub_inertia + tip_mass * L**2
    coupling = np.einsum("seg,egi->si", rho_a, m.basis_mass_coupling)
    elastic = np.einsum("seg,egij->sij", rho_a, m.basis_mass_elastic)
    t = m.tip_index - 1  # index of u_n within psi
    coupling[:, t] += tip_mass * L
    elastic[:, t, t] += tip_mass
    M[:, 0, 1:] = coupling
    M[:, 1:, 0] = coupling
    M[:, 1:, 1:] = elastic
    K = np.zeros((S, d, d))
    K[:, 1:, 1:] = np.einsum("seg,egij->sij", ei, m.basis_stiffness)
    return Matrices(M=M, K=K, mesh=m)
