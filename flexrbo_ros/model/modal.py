"""Natural frequencies, mode shapes and the FRF of Eq. 12, batched over samples."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fem import Matrices
from .parameters import Damping


@dataclass(frozen=True)
class Modes:
    """Mass-normalised modes of ``(K - w^2 M) phi = 0`` for S samples.

    ``omega`` (S, m) natural frequencies [rad/s], ascending; ``shapes`` (S, d, m) with
    ``shapes^T M shapes = I``. With a free hub (``hub="free"``) mode 0 is the rigid-body
    rotation (``omega = 0``); with ``hub="clamped"`` the hub row is removed and
    ``shapes`` has the elastic dofs only.
    """

    omega: np.ndarray
    shapes: np.ndarray
    hub: str

    @property
    def elastic(self) -> slice:
        """Slice of the elastic (non-rigid) modes."""
        return slice(1, None) if self.hub == "free" else slice(0, None)

    @property
    def omega_elastic(self) -> np.ndarray:
        return self.omega[:, self.elastic]


def generalized_eigh(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched symmetric-definite eigenproblem ``K v = lam M v`` via Cholesky of M."""
    L = np.linalg.cholesky(M)
    eye = np.broadcast_to(np.eye(M.shape[-1]), M.shape)
    Linv = np.linalg.solve(L, eye)
    A = Linv @ K @ np.swapaxes(Linv, -1, -2)
    A = 0.5 * (A + np.swapaxes(A, -1, -2))
    lam, V = np.linalg.eigh(A)
    return lam, np.swapaxes(Linv, -1, -2) @ V


def modes(mat: Matrices, hub: str = "free") -> Modes:
    """Modes of the linearised model at q = 0 (D4: free hub by default)."""
    if hub == "free":
        lam, V = generalized_eigh(mat.K, mat.M)
        lam[:, 0] = 0.0  # the rigid rotation: K has a zero row for phi
    elif hub == "clamped":
        lam, V = generalized_eigh(mat.K[:, 1:, 1:], mat.M_elastic)
    else:
        raise ValueError(f"hub must be 'free' or 'clamped', got {hub!r}")
    return Modes(omega=np.sqrt(np.clip(lam, 0.0, None)), shapes=V, hub=hub)


def modal_damping_ratios(omega: np.ndarray, damping: Damping) -> np.ndarray:
    """Damping ratio per mode: constant (modal) or ``alpha/(2w) + beta w/2`` (Rayleigh)."""
    if damping.kind == "none":
        return np.zeros_like(omega)
    if damping.kind == "modal":
        return np.full_like(omega, damping.zeta)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = damping.alpha / (2 * omega) + damping.beta * omega / 2
    zeta[omega == 0] = 0.0
    if np.any(zeta >= 1):
        raise ValueError("Rayleigh damping makes a mode critically damped or overdamped; reduce alpha/beta")
    return zeta


def frf(mat: Matrices, omega_grid: np.ndarray, damping: Damping | None = None, md: Modes | None = None) -> dict[str, np.ndarray]:
    """Receptances of Eq. 12, ``H(w) = [K - w^2 M + i w C]^-1``, from torque tau to
    tip deflection u_tip [m/(N m)] and to hub angle phi [rad/(N m)]; shape (S, len(w)).

    Evaluated by modal superposition (exact for the linear model); ``C`` is the optional
    modal/Rayleigh damping. The rigid-body mode contributes ``-1/(J w^2)`` to the hub term.
    """
    md = md or modes(mat, "free")
    zeta = modal_damping_ratios(md.omega, damping or Damping())
    w = np.asarray(omega_grid, dtype=float)[None, None, :]
    wi = md.omega[:, :, None]
    denom = wi**2 - w**2 + 2j * zeta[:, :, None] * wi * w
    phi_hub = md.shapes[:, 0, :, None]
    phi_tip = md.shapes[:, mat.mesh.tip_index, :, None]
    return {
        "tip": np.sum(phi_tip * phi_hub / denom, axis=1),
        "hub": np.sum(phi_hub * phi_hub / denom, axis=1),
    }
