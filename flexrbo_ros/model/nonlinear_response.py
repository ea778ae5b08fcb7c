"""Nonlinear dynamics of Eq. 9, ``M(q) q'' + C q' + K q + h(q, q') = [tau, 0, ...]``,
integrated for S samples at once.

Nonlinear terms (D6): ``m_phiphi(psi) = M[0, 0] + psi^T M_psipsi psi``,
``h_phi = 2 phi' psi^T M_psipsi psi'`` and ``h_psi = -phi'^2 M_psipsi psi``.

With a prescribed hub (``manoeuvre.drive = "prescribed"``) the hub angle is the slew
``phi_ref(t)`` and only the elastic rows are integrated, ``M_psipsi psi'' + C psi' + (K -
phi_ref'^2 M_psipsi) psi = -m_psiphi phi_ref''`` (h_psi of D6 with the rate given); the
hub row then gives the torque of that motion, ``tau = (m_phiphi + psi^T M_psipsi psi)
phi_ref'' + m_phipsi psi'' + 2 phi_ref' psi^T M_psipsi psi'``.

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


def damping_matrix(system, hub: str = "free") -> np.ndarray:
    """C for the optional damping (D6): Rayleigh ``alpha M0 + beta K`` or modal
    ``M0 Phi diag(2 zeta omega) Phi^T M0``; zeros for ``none``. ``hub="free"``: (S, d, d)
    of all of q; ``"clamped"``: (S, 2n, 2n) of the elastic coordinates with the modes of
    the clamped hub (a prescribed hub: no damping acts on the hub)."""
    mat = system.matrices
    d = system.params.damping
    M, K = (mat.M, mat.K) if hub == "free" else (mat.M_elastic, mat.K[:, 1:, 1:])
    if d.kind == "none":
        return np.zeros_like(M)
    if d.kind == "rayleigh":
        return d.alpha * M + d.beta * K
    md = modes(mat, hub)
    zeta = modal_damping_ratios(md.omega, d)
    MP = M @ md.shapes
    return np.einsum("sim,sm,sjm->sij", MP, 2 * zeta * md.omega, MP)


class _Midpoint:
    """Implicit midpoint steps of ``M x'' + C x' + K x = f(t) + n(x, x')`` for S samples
    with a fixed ``A = M + dt/2 C + dt^2/4 K``, inverted once; the small terms ``n`` are
    iterated, each sample until its own increment settles (its own scale), so that a
    sample's result does not depend on the others integrated with it."""

    def __init__(self, M, K, C, dt: float, nonlinear: bool, tol: float, max_sweeps: int):
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"time step must be a positive number of seconds, got {dt!r}")
        self.dt = float(dt)
        self.nonlinear = nonlinear
        self.tol = tol
        self.max_sweeps = max_sweeps
        self.sweeps = 0  #: nonlinear sweeps of the last step (diagnostic)
        self._Ainv = np.linalg.inv(M + 0.5 * self.dt * C + 0.25 * self.dt**2 * K)

    def _increment(self, qh: np.ndarray, v: np.ndarray, base: np.ndarray, rhs) -> np.ndarray:
        """The velocity increment ``dv`` of a step from the linear right-hand side
        ``base`` (S, d), iterating ``rhs(qm, vm, dv)`` at the mid-point when nonlinear."""
        dt = self.dt
        dv = np.einsum("sij,sj->si", self._Ainv, base)
        self.sweeps = 0
        if self.nonlinear:
            scale = np.max(np.abs(dv), axis=1) + np.max(np.abs(v), axis=1) * 1e-9 + 1e-300
            active = np.ones(len(dv), dtype=bool)
            for sweep in range(self.max_sweeps):
                qm = qh + 0.25 * dt * dv
                vm = v + 0.5 * dv
                new = np.einsum("sij,sj->si", self._Ainv, rhs(qm, vm, dv))
                change = np.max(np.abs(new - dv), axis=1)
                dv = np.where(active[:, None], new, dv)
                self.sweeps = sweep + 1
                active &= change > self.tol * scale
                if not active.any():
                    break
        return dv


class MidpointIntegrator(_Midpoint):
    """Implicit-midpoint stepper for the S samples of a :class:`~.dynamics.System`.

    ``step(q, v, tau, dt)`` advances states ``q, v`` (S, d) by ``dt`` [s] with the hub
    torque ``tau`` (S,) [N m] held at its mid-step value. The simulator node calls it in
    real time; :func:`integrate` calls it over a whole manoeuvre.
    """

    def __init__(self, system, dt: float = DEFAULT_DT, *, nonlinear: bool = True, tol: float = 1e-10, max_sweeps: int = 10):
        mat = system.matrices
        self.system = system
        self.M0 = mat.M
        self.Mpp = mat.M_elastic
        self.K = mat.K
        self.C = damping_matrix(system)
        super().__init__(self.M0, self.K, self.C, dt, nonlinear, tol, max_sweeps)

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

        def rhs(qm, vm, dv):
            dm, h = self.nonlinear_terms(qm, vm)
            out = base - dt * h
            out[:, 0] -= dm * dv[:, 0]
            return out

        dv = self._increment(qh, v, base, rhs)
        return q + dt * (v + 0.5 * dv), v + dv


class PrescribedMidpointIntegrator(_Midpoint):
    """Implicit-midpoint stepper of the elastic coordinates psi (S, 2n) of a
    :class:`~.dynamics.System` whose hub follows a given motion (drive ``prescribed``).

    ``step(psi, v, rate, accel)`` advances ``psi, psi'`` by ``dt`` [s] with the hub rate
    [rad/s] and acceleration [rad/s^2] (S,) at the mid-step; :meth:`torque` is the hub
    torque [N m] that motion takes (see the module doc).
    """

    def __init__(self, system, dt: float = DEFAULT_DT, *, nonlinear: bool = True, tol: float = 1e-10, max_sweeps: int = 10):
        mat = system.matrices
        self.system = system
        self.J0 = mat.M[:, 0, 0]
        self.coupling = mat.M[:, 1:, 0]  #: m_psiphi (S, 2n)
        self.Mpp = mat.M_elastic
        self.K = mat.K[:, 1:, 1:]
        self.C = damping_matrix(system, "clamped")
        super().__init__(self.Mpp, self.K, self.C, dt, nonlinear, tol, max_sweeps)
        self._Minv = np.linalg.inv(self.Mpp)

    def zeros(self) -> tuple[np.ndarray, np.ndarray]:
        S, n = self.coupling.shape
        return np.zeros((S, n)), np.zeros((S, n))

    def _load(self, psi, v, rate, accel) -> np.ndarray:
        """``-m_psiphi phi'' - K psi - C psi'`` plus ``phi'^2 M_psipsi psi`` when nonlinear."""
        out = -self.coupling * accel[:, None] - np.einsum("sij,sj->si", self.K, psi) - np.einsum("sij,sj->si", self.C, v)
        if self.nonlinear:
            out += (rate**2)[:, None] * np.einsum("sij,sj->si", self.Mpp, psi)
        return out

    def step(self, psi, v, rate, accel) -> tuple[np.ndarray, np.ndarray]:
        """One implicit-midpoint step: returns the new (psi, psi')."""
        dt = self.dt
        qh = psi + 0.5 * dt * v
        base = dt * (-self.coupling * accel[:, None] - np.einsum("sij,sj->si", self.K, qh)
                     - np.einsum("sij,sj->si", self.C, v))

        def rhs(qm, vm, dv):
            return base + dt * (rate**2)[:, None] * np.einsum("sij,sj->si", self.Mpp, qm)

        dv = self._increment(qh, v, base, rhs)
        return psi + dt * (v + 0.5 * dv), v + dv

    def torque(self, psi, v, rate, accel) -> np.ndarray:
        """The hub torque [N m] (S,) at state (psi, psi') with the hub's rate and acceleration."""
        acc = np.einsum("sij,sj->si", self._Minv, self._load(psi, v, rate, accel))  # psi'' of row psi
        tau = self.J0 * accel + np.einsum("si,si->s", self.coupling, acc)
        if self.nonlinear:
            Mpsi = np.einsum("sij,sj->si", self.Mpp, psi)
            tau = tau + np.einsum("si,si->s", psi, Mpsi) * accel + 2.0 * rate * np.einsum("si,si->s", v, Mpsi)
        return tau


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
    """Integrate the manoeuvre (D7) from rest over ``[0, t_end]`` (default ``T + t_r``),
    the hub torque-driven or prescribed as ``manoeuvre.drive`` says."""
    man = system.params.manoeuvre
    t_end = mv.window(man)[1] if t_end is None else float(t_end)
    n = int(np.ceil(t_end / dt - 1e-9))
    dt = t_end / n
    t = np.linspace(0.0, t_end, n + 1)
    if man.drive == "prescribed":
        return _integrate_prescribed(system, t, nonlinear, keep_states)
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


def _integrate_prescribed(system, t: np.ndarray, nonlinear: bool, keep_states: bool) -> NonlinearResponse:
    """:func:`integrate` on the grid ``t`` with the hub along the slew: the elastic rows
    stepped with the hub's rate and acceleration at the mid-steps, the torque from the
    hub row at the grid points."""
    man = system.params.manoeuvre
    dt = t[1] - t[0]
    n = len(t) - 1
    integ = PrescribedMidpointIntegrator(system, dt, nonlinear=nonlinear)
    S = system.matrices.n_samples
    _, rate_mid, accel_mid = mv.reference_motion(man, t[:-1] + 0.5 * dt)
    angle, rate, accel = mv.reference_motion(man, t)
    ti = system.matrices.mesh.tip_index - 1  # u_tip in psi
    u = np.empty((S, n + 1))
    ud = np.empty((S, n + 1))
    tau = np.empty((S, n + 1))
    psis = np.empty((S, n + 1, integ.coupling.shape[1])) if keep_states else None
    psi, v = integ.zeros()
    for k in range(n + 1):
        u[:, k], ud[:, k] = psi[:, ti], v[:, ti]
        tau[:, k] = integ.torque(psi, v, np.full(S, rate[k]), np.full(S, accel[k]))
        if keep_states:
            psis[:, k] = psi
        if k < n:
            psi, v = integ.step(psi, v, np.full(S, rate_mid[k]), np.full(S, accel_mid[k]))
    phi = np.broadcast_to(angle, (S, n + 1)).copy()
    phid = np.broadcast_to(rate, (S, n + 1)).copy()
    qs = None if psis is None else np.concatenate([phi[:, :, None], psis], axis=2)
    return NonlinearResponse(t, u, ud, phi, phid, tau, qs)
