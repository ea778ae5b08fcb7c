"""Nonlinear dynamics of Eq. 9, ``M(q) q'' + C q' + K q + h(q, q') = [tau, 0, ...]``,
integrated for S samples at once.

Nonlinear terms (D6): ``m_phiphi(psi) = M[0, 0] + psi^T M_psipsi psi``,
``h_phi = 2 phi' psi^T M_psipsi psi'`` and ``h_psi = -phi'^2 M_psipsi psi``.

Scheme: the implicit midpoint rule (second order, A-stable, symplectic; exactly energy
conserving for the undamped linear part, so the stiff high modes neither blow up nor
get damped). Each step solves for the velocity increment ``dv`` with a *fixed* matrix
``A = M0 + dt/2 C + dt^2/4 K`` inverted once per sample, iterating the small nonlinear
terms (their relative size is ``phi'^2 / omega_1^2`` ~ 1e-5, so two or three sweeps reach
round-off), each sample until its own increment settles, so that a sample's result does
not depend on the samples integrated with it. One step is a handful of batched (S, d)
operations: no per-sample loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import manoeuvre as mv
from .modal import modal_damping_ratios, modes

DEFAULT_DT = 2.5e-4  #: [s] time step; ~25 steps per period of omega_1 ~ 500 rad/s


def damping_matrix(system) -> np.ndarray:
    """C (S, d, d) for the optional damping (D6): Rayleigh ``alpha M0 + beta K`` or modal
    ``M0 Phi diag(2 zeta omega) Phi^T M0``; zeros for ``none``."""
    mat = system.matrices
    d = system.params.damping
    if d.kind == "none":
        return np.zeros_like(mat.M)
    if d.kind == "rayleigh":
        return d.alpha * mat.M + d.beta * mat.K
    md = modes(mat, "free")
    zeta = modal_damping_ratios(md.omega, d)
    MP = mat.M @ md.shapes
    return np.einsum("sim,sm,sjm->sij", MP, 2 * zeta * md.omega, MP)


class MidpointIntegrator:
    """Implicit-midpoint stepper for the S samples of a :class:`~.dynamics.System`.

    ``step(q, v, tau, dt)`` advances states ``q, v`` (S, d) by ``dt`` [s] with the hub
    torque ``tau`` (S,) [N m] held at its mid-step value. The simulator node calls it in
    real time; :func:`integrate` calls it over a whole manoeuvre.
    """

    def __init__(self, system, dt: float = DEFAULT_DT, *, nonlinear: bool = True, tol: float = 1e-10, max_sweeps: int = 10):
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"time step must be a positive number of seconds, got {dt!r}")
        mat = system.matrices
        self.system = system
        self.dt = float(dt)
        self.M0 = mat.M
        self.Mpp = mat.M_elastic
        self.K = mat.K
        self.C = damping_matrix(system)
        self.nonlinear = nonlinear
        self.tol = tol
        self.max_sweeps = max_sweeps
        self.sweeps = 0  #: nonlinear sweeps of the last step (diagnostic)
        self._Ainv = np.linalg.inv(self.M0 + 0.5 * self.dt * self.C + 0.25 * self.dt**2 * self.K)

    @property
    def n_dof(self) -> int:
        return self.M0.shape[-1]

    def zeros(self) -> tuple[np.ndarray, np.ndarray]:
        S = self.M0.shape[0]
        return np.zeros((S, self.n_dof)), np.zeros((S, self.n_dof))

    def nonlinear_terms(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(dm, h): the extra hub mass ``psi^T M_psipsi psi`` (S,) and h(q, q') (S, d) of D6."""
        psi, psid = q[:, 1:], v[:, 1:]
        Mpsi = np.einsum("sij,sj->si", self.Mpp, psi)
        dm = np.einsum("si,si->s", psi, Mpsi)
        h = np.empty_like(q)
        h[:, 0] = 2.0 * v[:, 0] * np.einsum("si,si->s", psid, Mpsi)
        h[:, 1:] = -(v[:, :1] ** 2) * Mpsi
        return dm, h

    def energy(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Kinetic + strain energy [J], (S,): ``v^T M(q) v / 2 + q^T K q / 2``."""
        Mv = np.einsum("sij,sj->si", self.M0, v)
        T = 0.5 * np.einsum("si,si->s", v, Mv)
        if self.nonlinear:
            T = T + 0.5 * self.nonlinear_terms(q, v)[0] * v[:, 0] ** 2
        return T + 0.5 * np.einsum("si,sij,sj->s", q, self.K, q)

    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One implicit-midpoint step: returns the new (q, v)."""
        dt = self.dt
        qh = q + 0.5 * dt * v  # mid-point position before the increment
        base = -np.einsum("sij,sj->si", self.K, qh) - np.einsum("sij,sj->si", self.C, v)
        base[:, 0] += tau
        base *= dt
        dv = np.einsum("sij,sj->si", self._Ainv, base)
        self.sweeps = 0
        if self.nonlinear:
            # each sample sweeps until its own increment settles (its own scale): a
            # sample's result does not depend on the others integrated with it
            scale = np.max(np.abs(dv), axis=1) + np.max(np.abs(v), axis=1) * 1e-9 + 1e-300
            active = np.ones(len(dv), dtype=bool)
            for sweep in range(self.max_sweeps):
                qm = qh + 0.25 * dt * dv
                vm = v + 0.5 * dv
                dm, h = self.nonlinear_terms(qm, vm)
                rhs = base - dt * h
                rhs[:, 0] -= dm * dv[:, 0]
                new = np.einsum("sij,sj->si", self._Ainv, rhs)
                change = np.max(np.abs(new - dv), axis=1)
                dv = np.where(active[:, None], new, dv)
                self.sweeps = sweep + 1
                active &= change > self.tol * scale
                if not active.any():
                    break
        return q + dt * (v + 0.5 * dv), v + dv


@dataclass(frozen=True)
class NonlinearResponse:
    """Time histories of S samples on a uniform grid ``t`` (nt,) [s]: tip deflection
    ``u`` [m] and rate ``ud`` [m/s], hub angle ``phi`` [rad] and rate ``phid`` [rad/s],
    torque ``tau`` [N m] (each (S, nt)); ``q`` (S, nt, d) when kept."""

    t: np.ndarray
    u: np.ndarray
    ud: np.ndarray
    phi: np.ndarray
    phid: np.ndarray
    tau: np.ndarray
    q: np.ndarray | None = None

    def peak_abs_tip(self, t_start: float, t_end: float) -> tuple[np.ndarray, np.ndarray]:
        """``delta = max |u_tip|`` over the window (D8) and its time, (S,) each: the
        sampled maximum refined by the cubic Hermite interpolant of (u, u') on the
        neighbouring steps (fourth-order accurate, like the integrator's own states)."""
        t = self.t
        sel = np.nonzero((t >= t_start - 1e-12) & (t <= t_end + 1e-12))[0]
        a = np.abs(self.u[:, sel])
        j = np.argmax(a, axis=1)
        S = a.shape[0]
        best = a[np.arange(S), j]
        best_t = t[sel][j]
        h = t[1] - t[0]
        s = np.linspace(0.0, 1.0, 65)[None, :]
        H00, H10, H01, H11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        for off in (-1, 0):  # the two intervals around the sampled peak
            i0 = np.clip(sel[j] + off, sel[0], sel[-1] - 1)
            r = np.arange(S)
            u0, u1 = self.u[r, i0][:, None], self.u[r, i0 + 1][:, None]
            d0, d1 = self.ud[r, i0][:, None] * h, self.ud[r, i0 + 1][:, None] * h
            val = np.abs(H00 * u0 + H10 * d0 + H01 * u1 + H11 * d1)
            k = np.argmax(val, axis=1)
            v = val[r, k]
            tk = t[i0] + s[0, k] * h
            inside = (tk >= t_start) & (tk <= t_end) & (v > best)
            best = np.where(inside, v, best)
            best_t = np.where(inside, tk, best_t)
        return best, best_t


def integrate(system, *, dt: float = DEFAULT_DT, t_end: float | None = None, nonlinear: bool = True, keep_states: bool = False) -> NonlinearResponse:
    """Integrate the manoeuvre (D7) from rest over ``[0, t_end]`` (default ``T + t_r``)."""
    man = system.params.manoeuvre
    t_end = mv.window(man)[1] if t_end is None else float(t_end)
    n = int(np.ceil(t_end / dt - 1e-9))
    dt = t_end / n
    t = np.linspace(0.0, t_end, n + 1)
    integ = MidpointIntegrator(system, dt, nonlinear=nonlinear)
    tau_mid = mv.torque(man, t[:-1] + 0.5 * dt, system.torque_scale)
    tau_nodes = mv.torque(man, t, system.torque_scale)
    ti = system.matrices.mesh.tip_index
    S = system.matrices.n_samples
    u = np.empty((S, n + 1))
    ud = np.empty((S, n + 1))
    phi = np.empty((S, n + 1))
    phid = np.empty((S, n + 1))
    qs = np.empty((S, n + 1, integ.n_dof)) if keep_states else None
    q, v = integ.zeros()
    for k in range(n + 1):
        u[:, k], ud[:, k], phi[:, k], phid[:, k] = q[:, ti], v[:, ti], q[:, 0], v[:, 0]
        if keep_states:
            qs[:, k] = q
        if k < n:
            q, v = integ.step(q, v, tau_mid[:, k])
    return NonlinearResponse(t, u, ud, phi, phid, tau_nodes, qs)
