"""Uncertain inputs x_u (Eq. 19, D9) and random fields (Eqs. 13-18, D10), mapped from
standard-normal space ``u`` to the FE properties of each sample.

- ``lumped`` (default, D9): with ``uncertainty.correlation = "independent"``
  ``u = [u_E, u_rho, u_mp]``, ``E = E0 (1 + delta_E u_E)``, ``rho = rho0 (1 + delta_rho
  u_rho)``, ``m_p = m_p0 (1 + delta_mp u_mp)``.
- ``field`` (D10): ``E(x) = E0 (1 + delta_E H_E(x))`` and ``rho(x) = rho0 (1 + delta_rho
  H_rho(x))`` with ``H`` the KL expansion of the unit exponential-kernel field over each
  element (``field_domain="element"``, independent per element: the paper's
  ``Omega_x = (0, l_j)``) or over the whole link (``"link"``); ``u = [xi_E..., xi_rho...,
  u_mp]``. The density field enters every density-dependent term (m_phiphi, m_phipsi,
  M_psipsi) through the quadrature of :mod:`.fem`.

With ``uncertainty.correlation = "common"`` (the default, docs/decisions.md; Eq. 19 read
literally: one ``xi(theta)`` for the three inputs) the lumped ``u`` is ``[xi]`` and ``E,
rho, m_p`` all take it; the fields share one set of KL coefficients, ``u = [xi...]``, and
the tip mass takes the field's value at the tip, ``m_p = m_p0 (1 + delta_mp H(L))``.

Gaussian inputs can become non-physical far in the tails (a 20 % tip mass is negative at
``u_mp < -5``): E and rho are floored at 1 % of their mean and m_p at 0, so a FORM
iteration that wanders there gets a finite answer.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.stats import norm, qmc

from .fem import Mesh, mesh
from .manoeuvre import rigid_inertia
from .parameters import UNCERTAINTY_MODES, ManipulatorParameters, ParameterError, check_choice
from .random_field import KLExpansion, kl_expansion
from ..seeding import generator
from .section import area, second_moment

FLOOR = 0.01  #: E and rho never fall below 1 % of their mean (physical values too)


@dataclass(frozen=True)
class Properties:
    """FE properties of N samples: ``rho_a`` [kg/m] and ``ei`` [N m^2] at the Gauss points
    (N, E, G); ``hub_inertia`` [kg m^2], ``tip_mass`` [kg] and the nominal rigid inertia
    ``nominal_inertia`` [kg m^2] used by the feed-forward torque, (N,) each."""

    rho_a: np.ndarray
    ei: np.ndarray
    hub_inertia: np.ndarray
    tip_mass: np.ndarray
    nominal_inertia: np.ndarray
    mesh: Mesh


class UncertaintyModel:
    """Maps standard-normal points to physical inputs for a given parameter set."""

    def __init__(self, params: ManipulatorParameters, mode: str = "lumped"):
        check_choice("uncertainty mode", mode, UNCERTAINTY_MODES)
        self.params = params
        self.mode = mode
        self.mesh = mesh(params.link.length, params.link.n_elements)

    @cached_property
    def kl(self) -> KLExpansion:
        unc = self.params.uncertainty
        domain = self.mesh.element_length if unc.field_domain == "element" else self.params.link.length
        return kl_expansion(domain, unc.correlation_length, unc.n_kl)

    @property
    def common(self) -> bool:
        """Whether the inputs share their standard normal variables (Eq. 19 literally)."""
        return self.params.uncertainty.correlation == "common"

    @property
    def n_fields(self) -> int:
        """Independent KL fields per property (one per element, or one for the link)."""
        return self.mesh.n_elements if self.params.uncertainty.field_domain == "element" else 1

    @property
    def dim(self) -> int:
        if self.mode == "lumped":
            return 1 if self.common else 3
        k = self.n_fields * self.params.uncertainty.n_kl
        return k if self.common else 2 * k + 1

    @property
    def names(self) -> list[str]:
        if self.mode == "lumped":
            return ["xi"] if self.common else ["youngs_modulus", "density", "tip_mass"]
        n = self.params.uncertainty.n_kl
        if self.common:
            return [f"xi_{f + 1}_{r + 1}" for f in range(self.n_fields) for r in range(n)]
        xi = [f"xi_{p}_{f + 1}_{r + 1}" for p in ("E", "rho") for f in range(self.n_fields) for r in range(n)]
        return xi + ["tip_mass"]

    def _variables(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The standard normal variables of E, rho and m_p in ``u`` (N, dim): (N,) each
        (lumped) or the KL coefficients (N, n_fields n_kl) of E and rho and m_p's (N,)
        (field). With a common variable the three are the same one (Eq. 19)."""
        if self.mode == "lumped":
            return (u[:, 0], u[:, 0], u[:, 0]) if self.common else (u[:, 0], u[:, 1], u[:, -1])
        k = self.n_fields * self.params.uncertainty.n_kl
        if self.common:
            m = self.mesh
            tip = np.full((m.n_elements, 1), m.length)  # the last row is the tip of the last element
            return u, u, self._field_multipliers(u, 1.0, tip)[:, -1, 0] - 1.0
        return u[:, :k], u[:, k : 2 * k], u[:, -1]

    def _field_multipliers(self, xi: np.ndarray, cov: float, x: np.ndarray | None = None) -> np.ndarray:
        """``1 + cov H(x)`` at positions x (E, G) along the link [m] (default: the Gauss
        points), shape (N, E, G), from xi (N, n_fields * n_kl). Row e of x lies in element e."""
        m = self.mesh
        x = m.x if x is None else x
        n = self.params.uncertainty.n_kl
        xi = xi.reshape(xi.shape[0], self.n_fields, n)
        if self.n_fields == 1:
            basis = self.kl.eigenfunctions(x) * np.sqrt(self.kl.eigenvalues)  # (E, G, n)
            H = np.einsum("egr,sr->seg", basis, xi[:, 0])
        else:
            x_local = x - (np.arange(m.n_elements) * m.element_length)[:, None]
            basis = self.kl.eigenfunctions(x_local) * np.sqrt(self.kl.eigenvalues)
            H = np.einsum("egr,ser->seg", basis, xi)
        return 1.0 + cov * H

    def properties(self, designs: np.ndarray, u: np.ndarray | None) -> Properties:
        """FE properties for designs (N, 3) (or (1, 3), broadcast) and u (N, dim) or None
        (the mean inputs)."""
        p = self.params
        designs = np.atleast_2d(np.asarray(designs, float))
        N = designs.shape[0] if u is None else max(designs.shape[0], np.shape(u)[0])
        designs = np.broadcast_to(designs, (N, 3))
        I_m, h, b = designs.T
        A = area(h, b)
        I = second_moment(h, b, p.link.section)
        E0, rho0, mp0 = p.material.youngs_modulus, p.material.density, p.tip.mass
        unc = p.uncertainty
        shape = (N, 1, 1)
        if u is None:
            e_mult = np.ones(shape)
            r_mult = np.ones(shape)
            mp = np.full(N, mp0)
        else:
            u = np.asarray(u, float)
            if u.shape != (N, self.dim):
                raise ValueError(f"u must have shape ({N}, {self.dim}), got {u.shape}")
            if not np.all(np.isfinite(u)):
                raise ParameterError("u (the standard-normal inputs) must be finite")
            xi_e, xi_r, xi_m = self._variables(u)
            if self.mode == "lumped":
                e_mult = (1 + unc.cov_youngs_modulus * xi_e).reshape(shape)
                r_mult = (1 + unc.cov_density * xi_r).reshape(shape)
            else:
                e_mult = self._field_multipliers(xi_e, unc.cov_youngs_modulus)
                r_mult = self._field_multipliers(xi_r, unc.cov_density)
            mp = np.maximum(mp0 * (1 + unc.cov_tip_mass * xi_m), 0.0)
            e_mult = np.maximum(e_mult, FLOOR)
            r_mult = np.maximum(r_mult, FLOOR)
        rho_a = (rho0 * A).reshape(shape) * r_mult
        ei = (E0 * I).reshape(shape) * e_mult
        J = rigid_inertia(I_m, rho0 * A, mp0, p.link.length)
        return Properties(rho_a, ei, I_m.copy(), mp, J, self.mesh)

    def physical(self, u: np.ndarray) -> tuple[list[str], np.ndarray]:
        """Physical values of standard-normal points u (N, dim): names and (N, k) values.

        Lumped: E [Pa], rho [kg/m^3], m_p [kg]. Field: E(x) and rho(x) at the element
        mid-points [Pa, kg/m^3] and m_p [kg]."""
        u = np.atleast_2d(np.asarray(u, float))
        p = self.params
        unc = p.uncertainty
        xi_e, xi_r, xi_m = self._variables(u)
        mp = p.tip.mass * np.maximum(1 + unc.cov_tip_mass * xi_m[:, None], 0.0)
        if self.mode == "lumped":
            E = p.material.youngs_modulus * np.maximum(1 + unc.cov_youngs_modulus * xi_e[:, None], FLOOR)
            rho = p.material.density * np.maximum(1 + unc.cov_density * xi_r[:, None], FLOOR)
            return ["youngs_modulus", "density", "tip_mass"], np.hstack([E, rho, mp])
        m = self.mesh
        mid = (np.arange(m.n_elements) + 0.5) * m.element_length
        E = p.material.youngs_modulus * np.maximum(self._field_multipliers(xi_e, unc.cov_youngs_modulus, mid[:, None])[:, :, 0], FLOOR)
        rho = p.material.density * np.maximum(self._field_multipliers(xi_r, unc.cov_density, mid[:, None])[:, :, 0], FLOOR)
        names = [f"youngs_modulus@x={x:.4g}" for x in mid] + [f"density@x={x:.4g}" for x in mid] + ["tip_mass"]
        return names, np.hstack([E, rho, mp])


def standard_normal_samples(n: int, dim: int, seed=None, method: str = "lhs") -> np.ndarray:
    """(n, dim) standard-normal points from a seeded generator: Latin Hypercube (the
    paper's MCS) via :class:`scipy.stats.qmc.LatinHypercube`, or plain random."""
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"number of samples must be a positive integer, got {n!r}")
    rng = generator(seed)
    if method == "lhs":
        return norm.ppf(qmc.LatinHypercube(d=dim, seed=rng).random(n))
    if method == "random":
        return rng.standard_normal((n, dim))
    raise ValueError(f"sampling method must be 'lhs' or 'random', got {method!r}")
