"""Exact response of the linearised model ``M(0) q'' + C q' + K q = f`` by modal
superposition (Eq. 9 linearised at q = 0; D6 damping optional).

Each mode obeys ``eta'' + 2 zeta w eta' + w^2 eta = b tau(t)`` with ``b`` its hub
participation. On every torque segment (constant + linear + sine, see
:mod:`.manoeuvre`) the modal solution is closed-form: particular + homogeneous part,
the latter fitted to the state carried over from the previous segment. The response can
therefore be evaluated, with its first two time derivatives, at any time and to machine
precision; the peak of ``|u_tip|`` is located on a coarse grid, scanned finely around
the highest candidates and evaluated exactly there (D8: "compute the peak precisely";
:meth:`LinearResponse.peak_abs_tip`, docs/model.md).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .manoeuvre import Segment
from .modal import Modes
from .parameters import ParameterError


@dataclass
class _SegmentCoefficients:
    seg: Segment
    # elastic modes, (S, m): particular A + B s + Im(Z e^{i W s}), homogeneous C, D
    A: np.ndarray
    B: np.ndarray
    Z: np.ndarray
    C: np.ndarray
    D: np.ndarray
    # rigid mode (S,): initial state and loads
    r_eta0: np.ndarray
    r_etad0: np.ndarray
    r_P: tuple[np.ndarray, np.ndarray, np.ndarray]
    # tip deflection collapsed over modes: a + b s + Im(z e^{iWs}) + sum_m e^{-sig s}(c cos + d sin)
    tip_a: np.ndarray | None = None
    tip_b: np.ndarray | None = None
    tip_z: np.ndarray | None = None
    tip_cd: tuple[np.ndarray, ...] | None = None  # (c0, d0, c1, d1, c2, d2), (S, m) each


#: most coarse-grid points per sample (8 per period of a 400 kHz mode over 1.5 s); beyond
#: it the peak search refuses (a clear error instead of an allocation of many GiB)
MAX_GRID_POINTS = 5_000_000
#: coarse-grid points per block; each block of a sample is one matrix product of this fixed
#: shape (BLAS rounding depends on the shape, so a fixed one keeps every sample's result
#: independent of the other samples of the call)
COARSE_BLOCK = 128
ROW_BLOCK = 128  #: samples searched together (their grids stay in cache; fastest measured)
GRID_ELEMENTS = 2_000_000  #: most coarse-grid values searched together (extreme frequencies)


class LinearResponse:
    """Closed-form modal response of S samples to a segmented torque or hub motion.

    ``modes``: free-hub modes (mode 0 rigid) for a hub driven by the torque
    ``scale * profile`` (``manoeuvre.drive = "feedforward"``), or clamped-hub modes with
    ``coupling`` for a hub that follows the profile as its acceleration exactly
    (``"prescribed"``); ``zeta`` (S, m) damping ratios; ``scale`` (S,) torque scale
    (nominal inertia, or 1 for a sampled torque [N m]; 1 for a prescribed motion);
    ``tip_index`` index of u_tip in the coordinates of ``modes`` (q, or psi when clamped).

    ``coupling`` (S, 2n) is ``m_psiphi`` [kg m, kg m^2], the hub/elastic column of
    ``M(q=0)``: row psi of Eq. 9 with the hub angle given is ``M_psipsi psi'' + K psi =
    -m_psiphi phi''``, and the elastic motion reacts on the hub with ``m_phipsi psi'' =
    sum_m reaction_m eta_m''`` (``reaction`` (S, m), zero for a torque-driven hub). With a
    prescribed hub the rigid coordinate is the hub angle itself, so :meth:`evaluate`
    (``hub=True``) and :meth:`hub_rate` give the prescribed slew.
    """

    def __init__(self, modes: Modes, zeta: np.ndarray, segments: list[Segment], scale: np.ndarray, tip_index: int,
                 coupling: np.ndarray | None = None):
        if (modes.hub == "clamped") != (coupling is not None):
            raise ValueError("a torque-driven hub needs the free-hub modes, a prescribed hub the clamped-hub modes "
                             "and the coupling m_psiphi")
        el = modes.elastic
        scale = np.asarray(scale, float)
        self.omega = modes.omega[:, el]
        self.zeta = zeta[:, el]
        self.sigma = self.zeta * self.omega
        self.omega_d = self.omega * np.sqrt(1 - self.zeta**2)
        self.tip_shape = modes.shapes[:, tip_index, el]
        if coupling is None:
            self.hub_shape = modes.shapes[:, 0, 1:]
            self.rigid_hub = modes.shapes[:, 0, 0]
            gain = modes.shapes[:, 0, :] * scale[:, None]
            self._gain = gain[:, 1:]
            self._rgain = gain[:, 0]
            self.reaction = np.zeros_like(self.omega)
        else:  # the hub follows the profile: its angle is the rigid coordinate, of unit gain
            self.hub_shape = np.zeros_like(self.omega)
            self.rigid_hub = np.ones(self.omega.shape[0])
            self.reaction = np.einsum("sdm,sd->sm", modes.shapes, coupling)
            self._gain = -self.reaction * scale[:, None]
            self._rgain = scale
        self.segments = segments
        self.starts = np.array([s.t0 for s in segments])
        S, m = self.omega.shape
        eta0 = np.zeros((S, m))
        etad0 = np.zeros((S, m))
        r0 = np.zeros(S)
        rd0 = np.zeros(S)
        self._coef: list[_SegmentCoefficients] = []
        for seg in segments:
            c = self._fit(seg, eta0, etad0, r0, rd0)
            self._coef.append(c)
            if np.isfinite(seg.t1):
                ds = np.full((S, 1), seg.t1 - seg.t0)
                eta0, etad0, _ = (x[:, 0, :] for x in self._modal(c, np.arange(S)[:, None], ds))
                r0, rd0 = (x[:, 0] for x in self._rigid(c, np.arange(S)[:, None], ds))
        # the tip coefficients of every segment stacked, (segments, S[, ...]): an exact
        # evaluation gathers each point's segment in one pass (see :meth:`_tip_at`)
        self._damped = bool(np.any(self.sigma))
        self._seg_freq = np.array([c.seg.freq if c.seg.amp else 0.0 for c in self._coef])
        self._tip_a = np.stack([c.tip_a for c in self._coef])
        self._tip_b = np.stack([c.tip_b for c in self._coef])
        self._tip_z = np.stack([c.tip_z for c in self._coef]).astype(complex)
        self._tip_cd = np.stack([np.stack(c.tip_cd, axis=1) for c in self._coef])  # (segments, S, 6, m)

    # -- construction -------------------------------------------------------------
    def _fit(self, seg, eta0, etad0, r0, rd0) -> _SegmentCoefficients:
        w, z = self.omega, self.zeta
        P0, P1, P2 = (self._gain * v for v in (seg.p0, seg.p1, seg.amp))
        B = P1 / w**2
        A = (P0 - 2 * z * w * B) / w**2
        W = seg.freq
        denom = w**2 - W**2 + 2j * z * w * W
        if seg.amp and np.any(np.abs(denom) < 1e-9 * w**2):
            raise ValueError("the torque frequency coincides with an undamped natural frequency (resonance)")
        Z = P2 * np.exp(1j * seg.phase) / denom if seg.amp else np.zeros_like(w, dtype=complex)
        C = eta0 - (A + Z.imag)
        D = (etad0 - (B + (1j * W * Z).imag) + self.sigma * C) / self.omega_d
        rP = tuple(self._rgain * v for v in (seg.p0, seg.p1, seg.amp))
        c = _SegmentCoefficients(seg, A, B, Z, C, D, r0, rd0, rP)
        phi = self.tip_shape
        c.tip_a, c.tip_b, c.tip_z = (np.sum(phi * x, axis=1) for x in (A, B, Z))
        sig, wd = self.sigma, self.omega_d
        c0, d0 = phi * C, phi * D
        c1, d1 = -sig * c0 + wd * d0, -sig * d0 - wd * c0
        c2, d2 = -sig * c1 + wd * d1, -sig * d1 - wd * c1
        c.tip_cd = (c0, d0, c1, d1, c2, d2)
        return c

    # -- evaluation ---------------------------------------------------------------
    def _modal(self, c: _SegmentCoefficients, rows, s, modes=slice(None)):
        """Modal eta, eta', eta'' at local times s for samples ``rows`` (same shape)."""
        W = c.seg.freq
        s3 = s[..., None]
        sig, wd = self.sigma[rows, modes], self.omega_d[rows, modes]
        e = np.exp(1j * W * s3) if c.seg.amp else None
        Z = c.Z[rows, modes]
        eta = c.A[rows, modes] + c.B[rows, modes] * s3
        etad = np.broadcast_to(c.B[rows, modes], eta.shape).copy()
        etadd = np.zeros_like(eta)
        if e is not None:
            eta += (Z * e).imag
            etad += (1j * W * Z * e).imag
            etadd += (-(W**2) * Z * e).imag
        C, D = c.C[rows, modes], c.D[rows, modes]
        decay = np.exp(-sig * s3) if np.any(self.sigma) else 1.0
        cs, sn = np.cos(wd * s3), np.sin(wd * s3)
        C1, D1 = -sig * C + wd * D, -sig * D - wd * C
        C2, D2 = -sig * C1 + wd * D1, -sig * D1 - wd * C1
        eta += decay * (C * cs + D * sn)
        etad += decay * (C1 * cs + D1 * sn)
        etadd += decay * (C2 * cs + D2 * sn)
        return eta, etad, etadd

    def _rigid(self, c: _SegmentCoefficients, rows, s):
        P0, P1, P2 = (p[rows] for p in c.r_P)
        eta = c.r_eta0[rows] + c.r_etad0[rows] * s + P0 * s**2 / 2 + P1 * s**3 / 6
        etad = c.r_etad0[rows] + P0 * s + P1 * s**2 / 2
        if c.seg.amp:
            W, th = c.seg.freq, c.seg.phase
            eta = eta + P2 * (s * np.cos(th) / W - (np.sin(W * s + th) - np.sin(th)) / W**2)
            etad = etad + P2 * (np.cos(th) - np.cos(W * s + th)) / W
        return eta, etad

    def _locate(self, t: np.ndarray) -> np.ndarray:
        return np.searchsorted(self.starts, t, side="right") - 1

    def _by_segment(self, tt: np.ndarray):
        """For each torque segment holding points of ``tt`` (R, k): its coefficients, the
        row and column indices of those points and their local times ``t - t0``."""
        seg_idx = self._locate(tt)
        for k, c in enumerate(self._coef):
            r, cols = np.nonzero(seg_idx == k)
            if r.size:
                yield c, r, cols, tt[r, cols] - c.seg.t0

    def evaluate(self, t, *, hub: bool = False) -> dict[str, np.ndarray]:
        """Tip deflection ``u`` [m] with ``ud`` [m/s], ``udd`` [m/s^2] (and with ``hub=True``
        the hub angle ``phi`` [rad], ``phid`` [rad/s]) at times ``t`` [s] >= 0.

        ``t`` is (nt,) shared by all samples or (S, k) per sample; results are (S, nt|k).
        """
        S = self.omega.shape[0]
        t = np.asarray(t, dtype=float)
        tt = np.broadcast_to(t, (S, t.shape[-1])) if t.ndim == 1 else t
        out = self._tip_at(tt, np.arange(S))
        if hub:
            out["phi"] = np.zeros(tt.shape)
            out["phid"] = np.zeros(tt.shape)
            for c, r, cols, s in self._by_segment(tt):
                eta, etad, _ = self._modal(c, r, s)
                hs = self.hub_shape[r]
                rg, rgd = self._rigid(c, r, s)
                out["phi"][r, cols] = np.einsum("qm,qm->q", hs, eta) + self.rigid_hub[r] * rg
                out["phid"][r, cols] = np.einsum("qm,qm->q", hs, etad) + self.rigid_hub[r] * rgd
        return out

    def hub_rate(self, t, *, block_elements: int = 250_000) -> np.ndarray:
        """Hub angular rate ``phi'`` [rad/s] at shared times ``t`` (nt,) [s] >= 0: (S, nt).

        The same closed form as :meth:`evaluate` with ``hub=True``, collapsed over the
        modes per segment (``sum_m psi_hub,m eta'_m`` with the particular part summed first),
        and nothing else computed; rows go in blocks of about ``block_elements``
        values of ``(rows, nt, modes)``, so the work stays in cache and grows linearly
        with S (the actuator power of a population needs only this)."""
        t = np.asarray(t, dtype=float).reshape(-1)
        S, m = self.omega.shape
        out = np.empty((S, t.size))
        seg_of = self._locate(t)
        damped = bool(np.any(self.sigma))
        step = max(1, int(block_elements // max(1, t.size * m)))
        for lo in range(0, S, step):
            rows = np.arange(lo, min(S, lo + step))
            hs = self.hub_shape[rows]
            sig, wd = self.sigma[rows], self.omega_d[rows]
            for k, c in enumerate(self._coef):
                cols = np.nonzero(seg_of == k)[0]
                if not cols.size:
                    continue
                s = t[cols] - c.seg.t0
                C, D = c.C[rows], c.D[rows]
                hc = hs * (-sig * C + wd * D)  # psi_hub * C1, (R, m)
                hd = hs * (-sig * D - wd * C)  # psi_hub * D1
                arg = wd[:, :, None] * s  # (R, m, n)
                term = hc[:, :, None] * np.cos(arg) + hd[:, :, None] * np.sin(arg)
                if damped:
                    term *= np.exp(-sig[:, :, None] * s)
                rate = term.sum(axis=1) + np.sum(hs * c.B[rows], axis=1)[:, None]
                if c.seg.amp:
                    W = c.seg.freq
                    hz = np.sum(hs * c.Z[rows], axis=1)  # (R,) complex
                    rate += (1j * W * hz[:, None] * np.exp(1j * W * s)).imag
                _, rgd = self._rigid(c, rows[:, None], s[None, :])
                out[lo:lo + len(rows), cols] = rate + self.rigid_hub[rows, None] * rgd
        return out

    def _tip_at(self, tt: np.ndarray, rows: np.ndarray, derivatives: bool = True) -> dict[str, np.ndarray]:
        """Exact tip u (and u', u'' if ``derivatives``) at per-sample times tt (R, k) of the
        samples ``rows`` (R,) (indices): each point takes its own segment's coefficients."""
        seg = self._locate(tt)
        g = np.asarray(rows)[:, None]
        s = tt - self.starts[seg]
        W = self._seg_freq[seg]
        ze = self._tip_z[seg, g] * np.exp(1j * W * s)
        s3 = s[..., None]
        arg = self.omega_d[g] * s3
        cs, sn = np.cos(arg), np.sin(arg)
        if self._damped:
            decay = np.exp(-self.sigma[g] * s3)
            cs, sn = cs * decay, sn * decay
        cd = self._tip_cd[seg, g, : 6 if derivatives else 2]  # (R, k, 6|2, m)
        out = {"u": self._tip_a[seg, g] + self._tip_b[seg, g] * s + np.vecdot(cd[..., 0, :], cs)
               + np.vecdot(cd[..., 1, :], sn) + ze.imag}
        if derivatives:
            out["ud"] = (self._tip_b[seg, g] + np.vecdot(cd[..., 2, :], cs) + np.vecdot(cd[..., 3, :], sn)
                         + (1j * W * ze).imag)
            out["udd"] = np.vecdot(cd[..., 4, :], cs) + np.vecdot(cd[..., 5, :], sn) + (-(W**2) * ze).imag
        return out


    # -- the vibration measure (D8): the peak search ---------------------------------
    def peak_abs_tip(
        self,
        t_start: float,
        t_end: float,
        *,
        points_per_period: float = 8.0,
        search_modes: int = 1,
        candidates: int = 4,
        local_points: int = 128,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``delta = max |u_tip(t)|`` over ``[t_start, t_end]`` [s] (D8) and its time [s], (S,) each.

        1. Coarse grid: each sample's own step, ``points_per_period`` points per period
           of its first mode (so a sample's result never depends on the other samples),
           restarted at every torque segment, the window end one more point; the
           torque's own terms and the first ``search_modes`` elastic modes, in float32.
           Every block of ``COARSE_BLOCK`` points is one matrix product of fixed shape.
        2. The ``candidates`` highest local maxima of the coarse ``|u|`` (distinct peaks:
           the accelerating and braking peaks of a slew are both considered).
        3. Each is scanned with ``local_points`` points over two grid cells inside its
           segment, all modes (float32; one matrix product per sample).
        4. The parabola through the best scan point and its neighbours gives the time;
           there ``|u_tip|`` is evaluated exactly (float64, all modes); ``delta`` is the
           largest of the candidates' values.
        ``delta`` is thus an exact value of the response, never above the true maximum.
        Against a dense reference it is within 9e-8 (relative) at worst and 4e-9 on
        average over 400 random samples of the default manoeuvre (docs/model.md), so
        finite differences of ``delta`` see the physics, not the grid. Windows whose
        maximum is set by the beating of several modes (the residual window, a
        bang-bang slew) need more modes and points on the coarse grid (docs/model.md).
        """
        _check_search_options(points_per_period, search_modes, candidates, local_points)
        if not t_end > t_start:
            raise ValueError(f"the peak search needs t_end > t_start, got [{t_start:g}, {t_end:g}] s")
        window = _window_segments(tuple(self.starts.tolist()), float(t_start), float(t_end))
        terms = self._peak_terms(window, min(search_modes, self.omega.shape[1]), candidates, local_points)
        h, n = self._coarse_step(t_start, t_end, points_per_period)
        S = len(h)
        step = int(max(1, min(ROW_BLOCK, GRID_ELEMENTS // n)))
        if S <= step:
            return self._peak_rows(slice(None), h, terms)
        best, best_t = np.empty(S), np.empty(S)
        for lo in range(0, S, step):
            sl = slice(lo, min(S, lo + step))
            best[sl], best_t[sl] = self._peak_rows(sl, h[sl], terms._replace(w=terms.w[sl], C=terms.C[:, sl]))
        return best, best_t

    def _peak_terms(self, window: _Window, search_modes: int, candidates: int, local_points: int) -> _Terms:
        """The tip deflection on each torque segment as one sum of complex exponentials,
        ``u(s) = a + b s + Re sum_K gamma_K exp((i w_K - sigma_K) s)`` in local time ``s``.
        ``Im(z e^{iWs}) = Re(-i z e^{iWs})`` and ``e^{-sigma s}(c cos + d sin) =
        Re((c - i d) e^{(i w - sigma) s})``; see :class:`_Terms`."""
        freqs, slot = _frequency_slots(tuple(self._seg_freq.tolist()))
        nF = len(freqs)
        G, S, _, m = self._tip_cd.shape
        o = 2 if self._tip_a.any() or self._tip_b.any() else 0
        w = np.empty((S, nF + m))
        w[:, :nF] = freqs
        w[:, nF:] = self.omega_d
        C = np.empty((G, S, o + nF + m), complex)
        if o:
            C[..., 0] = self._tip_a
            C[..., 1] = self._tip_b
        C[..., o:o + nF] = 0.0
        for g, f in enumerate(slot):
            if f >= 0:
                np.multiply(self._tip_z[g], -1j, out=C[g, :, o + f])
        np.multiply(self._tip_cd[:, :, 1, :], -1j, out=C[..., o + nF:])
        C[..., o + nF:] += self._tip_cd[:, :, 0, :]
        return _Terms(w, C, nF, o, window, search_modes, candidates, local_points)

    def _damping(self, rows: slice, s: np.ndarray, modes: slice, axis_k: int) -> np.ndarray:
        """``exp(-sigma s)`` of the elastic ``modes`` for local times ``s`` (R, n) [s]; the
        mode axis goes last (``axis_k=-1``) or second (``axis_k=1``)."""
        sig = self.sigma[rows, modes]
        return np.exp(-(sig[:, None, :] * s[..., None] if axis_k == -1 else sig[:, :, None] * s[:, None, :]))

    def _coarse_step(self, t_start: float, t_end: float, points_per_period: float) -> tuple[np.ndarray, float]:
        """Each sample's coarse-grid step [s], (S,): ``points_per_period`` per period of its
        first mode, and at least 16 cells over the window; and the most grid points of a sample."""
        h = np.minimum((2 * np.pi / points_per_period) / self.omega_d[:, 0], (t_end - t_start) / 16)
        n = (t_end - t_start) / h.min() + 1
        if n > MAX_GRID_POINTS:
            k = int(h.argmin())
            raise ValueError(
                f"the first natural frequency {self.omega_d[k, 0] / (2 * np.pi):.4g} Hz needs {int(n)} grid "
                f"points over the {t_end - t_start:g} s window (at most {MAX_GRID_POINTS}): the design and model "
                f"parameters are not those of a flexible manipulator this model describes")
        return h, n

    def _peak_rows(self, rows: slice, h: np.ndarray, terms: _Terms) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`peak_abs_tip` for the samples ``rows`` (coarse steps ``h`` (R,) [s], ``terms``
        of those rows): the values and times (R,) each."""
        a, s_blk, layout = self._coarse_grid(rows, h, terms)
        seg, s_c = _coarse_candidates(a, s_blk, h, layout, terms.candidates)
        s_b, Cc = self._scan(rows, h, terms, seg, s_c)
        v = self._exact_abs(rows, terms, Cc, s_b)
        r = _arange(len(h))[0]
        j = v.argmax(1)
        return v[r, j], terms.window[1][seg[r, j]] + s_b[r, j]

    def _coarse_grid(self, rows: slice, h: np.ndarray, terms: _Terms):
        """``|u|`` (float32) on the coarse grid of the samples ``rows``: (R, 1 + blocks B),
        a leading zero (so that the window start can be a local maximum) and zeros past
        each segment's end; the blocks' local start times (R, blocks) [s] and the layout."""
        w, C, nF, o, window, modes = terms[:6]
        R = len(h)
        cell = float(h.min()) * COARSE_BLOCK
        layout = _block_layout(tuple(int(x // cell) + 1 for x in window[7]), window)
        g_blk, lo_blk, jB, q, length = layout[1:]
        s_blk = lo_blk + jB * h[:, None]  # (R, blocks)
        kc = nF + modes
        X = C[g_blk, _arange(R)[0][:, None], :o + kc]  # (R, blocks, o + kc): [a + b s, b,] gamma e^{...s}
        if o:
            X[..., 0] += X[..., 1] * s_blk
        th = (w[:, None, :kc] * s_blk[:, :, None]).astype(np.float32)
        e = np.empty(th.shape, np.complex64)
        np.cos(th, out=e.real)
        np.sin(th, out=e.imag)
        if self._damped:  # the torque's own terms are undamped
            e[..., nF:] *= self._damping(rows, s_blk, slice(0, modes), -1)
        X[..., o:] *= e
        bh = h[:, None] * _arange(COARSE_BLOCK)[1]  # (R, B) offsets within a block [s]
        Y = np.empty((R, o + kc, COARSE_BLOCK), complex)
        if o:
            Y[:, 0] = 1.0
            Y[:, 1] = bh
        th = (w[:, :kc, None] * bh[:, None, :]).astype(np.float32)
        np.cos(th, out=Y.real[:, o:])
        np.sin(th, out=Y.imag[:, o:])
        if self._damped:
            Y[:, o + nF:] *= self._damping(rows, bh, slice(0, modes), 1)
        a = np.zeros((R, 1 + len(g_blk) * COARSE_BLOCK), np.float32)
        u = np.matmul(X[:, :, None, :], Y[:, None]).real[:, :, 0, :]  # one (1 x K) @ (K x B) per block
        np.abs(u, out=a[:, 1:].reshape(u.shape), where=q <= (length / h[:, None])[:, :, None])
        return a, s_blk, layout

    def _scan(self, rows: slice, h: np.ndarray, terms: _Terms, seg: np.ndarray, s_c: np.ndarray):
        """The best of ``local_points`` points over two coarse cells around each candidate
        (window segment ``seg``, local time ``s_c`` [s], (R, k)), all modes in float32,
        inside the candidate's segment: its local time (R, k) [s] and the candidates'
        coefficients (R, k, o + K)."""
        w, C, nF, o, window = terms[:5]
        g, slo, shi, shortest = window[0], window[4], window[5], window[6]
        L = terms.local_points
        R, k = s_c.shape
        K = w.shape[1]
        span = np.minimum(2 * h, shortest)[:, None]
        dt = span / (L - 1)
        s0 = np.minimum(np.maximum(s_c - 0.5 * span, slo[seg]), shi[seg] - span)  # scan starts
        Cc = C[g[seg], _arange(R)[0][:, None]]  # (R, k, o + K)
        th = w[:, None, :] * s0[:, :, None]
        G = np.empty(th.shape, complex)
        np.cos(th, out=G.real)
        np.sin(th, out=G.imag)
        if self._damped:
            G[..., nF:] *= self._damping(rows, s0, slice(None), -1)
        G *= Cc[..., o:]
        X = np.empty((R, k, o + 2 * K), np.float32)  # [a + b s0, b,] real parts, -imaginary parts
        if o:
            np.multiply(Cc[..., 1].real, s0, out=X[..., 0])
            X[..., 0] += Cc[..., 0].real
            X[..., 1] = Cc[..., 1].real
        X[..., o:o + K] = G.real
        np.negative(G.imag, out=X[..., o + K:])
        ldt = dt * _arange(L)[1]  # (R, L) offsets [s]
        T = np.empty((R, o + 2 * K, L), np.float32)
        if o:
            T[:, 0] = 1.0
            T[:, 1] = ldt
        th = (w[:, :, None] * ldt[:, None, :]).astype(np.float32)
        np.cos(th, out=T[:, o:o + K])
        np.sin(th, out=T[:, o + K:])
        if self._damped:
            d = self._damping(rows, ldt, slice(None), 1)
            T[:, o + nF:o + K] *= d
            T[:, o + K + nF:] *= d
        V = np.abs(np.matmul(X, T))  # (R, k, L): one (k x 2K) @ (2K x L) per sample
        return s0 + _vertex(V) * dt, Cc

    def _exact_abs(self, rows: slice, terms: _Terms, Cc: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Exact ``|u|`` (float64, all modes) at local times ``s`` (R, k) [s] of the segments
        whose coefficients are ``Cc`` (R, k, o + K)."""
        w, nF, o = terms.w, terms.nF, terms.o
        th = w[:, None, :] * s[:, :, None]
        e = np.empty(Cc.shape, complex)
        if o:
            e[..., 0] = 1.0
            e[..., 1] = s
        np.cos(th, out=e.real[..., o:])
        np.sin(th, out=e.imag[..., o:])
        if self._damped:
            e[..., o + nF:] *= self._damping(rows, s, slice(None), -1)
        return np.abs(np.vecdot(Cc.conj(), e).real)


class _Terms(NamedTuple):
    """A peak search's coefficients (:meth:`LinearResponse._peak_terms`) and settings."""

    w: np.ndarray  #: (S, K) [rad/s]: the torque's own frequencies (nF, undamped), then omega_d
    C: np.ndarray  #: (segments, S, o + K) complex: ``[a [m], b [m/s],] gamma_K [m]`` per segment
    nF: int  #: number of torque frequencies
    o: int  #: linear columns: 2 (``a + b s``), 0 when the torque has no constant or ramp part
    window: _Window
    search_modes: int
    candidates: int
    local_points: int


def _coarse_candidates(a, s_blk, h, layout, candidates):
    """The ``candidates`` highest local maxima of the coarse ``|u|`` ``a`` (R, 1 + N), as
    (window segment (R, k), local time (R, k) [s])."""
    M = a[:, 1:-1]
    score = M * (M >= np.maximum(a[:, :-2], a[:, 2:]))
    r = _arange(len(h))[0]
    picks = []
    for _ in range(candidates):  # k argmax passes: much faster than a partition here
        j = score.argmax(1)
        picks.append(j)
        score[r, j] = -1.0
    idx = np.array(picks).T
    blk = idx // COARSE_BLOCK
    return layout[0][blk], s_blk[r[:, None], blk] + (idx % COARSE_BLOCK) * h[:, None]


def _vertex(V: np.ndarray) -> np.ndarray:
    """Where the parabola through the highest of the samples ``V`` (R, k, L) and its two
    neighbours peaks, in units of the sample spacing (R, k); at either end, the end."""
    R, k, L = V.shape
    j = np.minimum(np.maximum(V.argmax(2), 1), L - 2)
    y = V[_arange(R)[0][:, None, None], _arange(k)[0][:, None], j[..., None] + _NEIGHBOURS]  # (R, k, 3)
    curv = y[..., 0] + y[..., 2] - 2 * y[..., 1]  # < 0 around a maximum
    off = np.divide(y[..., 0] - y[..., 2], 2 * curv, out=np.zeros(curv.shape, curv.dtype), where=curv < 0)
    return j + np.minimum(np.maximum(off, -1.0), 1.0)



def _check_search_options(points_per_period, search_modes, candidates, local_points) -> None:
    """One ParameterError naming a peak-search option that is out of range."""
    try:
        _check_search_options_cached(points_per_period, search_modes, candidates, local_points)
    except TypeError:  # an unhashable value: the same check, uncached, names it
        _check_search_options_cached.__wrapped__(points_per_period, search_modes, candidates, local_points)


@functools.lru_cache(maxsize=64)
def _check_search_options_cached(points_per_period, search_modes, candidates, local_points) -> None:
    for name, value, low, integer in (("points_per_period", points_per_period, 4.0, False),
                                      ("search_modes", search_modes, 1, True), ("candidates", candidates, 1, True),
                                      ("local_points", local_points, 3, True)):
        ok = isinstance(value, (int, np.integer)) if integer else isinstance(value, (int, float, np.number))
        if isinstance(value, bool) or not ok or not np.isfinite(value) or value < low:
            kind = "an integer" if integer else "a number"
            raise ParameterError(f"peak-search option {name} must be {kind} >= {low:g}, got {value!r}")


@functools.lru_cache(maxsize=64)
def _frequency_slots(seg_freq: tuple[float, ...]) -> tuple[tuple[float, ...], tuple[int, ...]]:
    """The distinct torque frequencies [rad/s] of the segments and each segment's index
    among them (-1: no sine term)."""
    freqs = tuple(sorted({f for f in seg_freq if f}))
    return freqs, tuple(freqs.index(f) if f else -1 for f in seg_freq)


class _Window(tuple):
    """The cached result of :func:`_window_segments`, hashed by identity (it holds arrays)."""

    __hash__ = object.__hash__
    __eq__ = object.__eq__


@functools.lru_cache(maxsize=64)
def _window_segments(starts: tuple[float, ...], t_start: float, t_end: float) -> _Window:
    """The torque segments overlapping ``[t_start, t_end]`` and one more, a one-point
    pseudo-segment at the window end (so that the end is a coarse-grid point): their
    indices ``g``, starts ``t0`` [s], coarse-grid bounds ``lo``, ``hi`` and scan bounds
    ``slo``, ``shi`` in local time [s], the shortest real segment's length [s] and the
    segments' lengths (a list) [s]."""
    ends = starts[1:] + (np.inf,)
    segs = [(g, max(t_start, a), min(t_end, b)) for g, (a, b) in enumerate(zip(starts, ends))
            if a < t_end and b > t_start]
    segs.append((segs[-1][0], t_end, t_end))
    g = np.array([x[0] for x in segs])
    t0 = np.array(starts)[g]
    lo = np.array([x[1] for x in segs]) - t0
    hi = np.array([x[2] for x in segs]) - t0
    slo = lo.copy()
    slo[-1] = slo[-2]  # the pseudo-segment is scanned as the last segment
    return _Window(_read_only(g, t0, lo, hi, slo, hi) + (float(np.min((hi - lo)[:-1])), (hi - lo).tolist()))


@functools.lru_cache(maxsize=64)
def _block_layout(counts: tuple[int, ...], window: _Window):
    """Blocks of ``COARSE_BLOCK`` points, ``counts[i]`` of them for window segment i: each
    block's window segment and torque segment, its segment's start ``lo`` [s], its first
    point's index ``j B`` within the segment (float), the points' indices within the
    segment (blocks, B) and the segment's length (blocks,) [s]."""
    g, lo, hi = window[0], window[2], window[3]
    seg = np.repeat(np.arange(len(counts)), counts)
    jB = np.concatenate([np.arange(c) for c in counts]) * COARSE_BLOCK
    q = (jB[:, None] + np.arange(COARSE_BLOCK)).astype(np.float32)
    return _read_only(seg, g[seg], lo[seg], jB.astype(float), q, (hi - lo)[seg])


@functools.lru_cache(maxsize=16)
def _arange(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``arange(n)`` as integers and as floats (cached, read-only)."""
    return _read_only(np.arange(n), np.arange(n, dtype=float))


def _read_only(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """The arrays, made read-only: they are cached and shared between calls."""
    for a in arrays:
        a.setflags(write=False)
    return arrays


_NEIGHBOURS = _read_only(np.array([-1, 0, 1]))[0]  #: offsets of a sample's neighbours
