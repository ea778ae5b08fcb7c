"""Exact response of the linearised model ``M(0) q'' + C q' + K q = f`` by modal
superposition (Eq. 9 linearised at q = 0; D6 damping optional).

Each mode obeys ``eta'' + 2 zeta w eta' + w^2 eta = b tau(t)`` with ``b`` its hub
participation. On every torque segment (constant + linear + sine, see
:mod:`.manoeuvre`) the modal solution is closed-form: particular + homogeneous part,
the latter fitted to the state carried over from the previous segment. The response can
therefore be evaluated, with its first two time derivatives, at any time and to machine
precision; the peak of ``|u_tip|`` is located on a coarse grid and refined by Newton's
method on ``u_tip' = 0`` (D8: "compute the peak precisely").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .manoeuvre import Segment
from .modal import Modes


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


GRID_LADDER = 1.125  #: ratio between the coarse-grid sizes samples are rounded up to
#: most coarse-grid points per sample (8 per period of a 400 kHz mode over 1.5 s); beyond
#: it the peak search refuses (a clear error instead of an allocation of many GiB)
MAX_GRID_POINTS = 5_000_000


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

    def _tip_grid(self, grid: np.ndarray, rows: np.ndarray, n_modes: int) -> np.ndarray:
        """Approximate tip u on a shared sorted grid (R, nt) for the samples ``rows`` (R,),
        summing the first ``n_modes`` elastic modes in float32 (a coarse search only;
        :meth:`_tip_at` is exact)."""
        out = np.empty((len(rows), grid.size), dtype=np.float32)
        bounds = np.searchsorted(grid, np.append(self.starts, np.inf), side="left")
        modes = slice(0, min(n_modes, self.omega.shape[1]))
        g = rows[:, None]
        for k, c in enumerate(self._coef):
            j0, j1 = bounds[k], bounds[k + 1]
            if j1 <= j0:
                continue
            s = grid[j0:j1] - c.seg.t0
            u = self._tip_a[k, g] + self._tip_b[k, g] * s
            if c.seg.amp:
                z = self._tip_z[k, g]
                u += z.real * np.sin(c.seg.freq * s) + z.imag * np.cos(c.seg.freq * s)
            s32 = s.astype(np.float32)
            arg = self.omega_d[rows, modes, None].astype(np.float32) * s32  # (R, modes, nt)
            cd = self._tip_cd[k, rows, :2, modes].astype(np.float32)  # (R, 2, modes)
            term = cd[:, 0, :, None] * np.cos(arg) + cd[:, 1, :, None] * np.sin(arg)
            if self._damped:
                term *= np.exp(-(self.sigma[rows, modes, None] * s)).astype(np.float32)
            out[:, j0:j1] = u + term.sum(axis=1)
        return out

    # -- the vibration measure ------------------------------------------------------
    def peak_abs_tip(
        self,
        t_start: float,
        t_end: float,
        *,
        points_per_period: float = 8.0,
        search_modes: int = 2,
        candidates: int = 3,
        local_points: int = 12,
        newton_iterations: int = 4,
        grid_elements: int = 250_000,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``delta = max |u_tip(t)|`` over ``[t_start, t_end]`` (D8) and its time [s], (S,) each.

        1. A grid of at least ``points_per_period`` points per period of the sample's
           first mode (the same for every sample whatever else is in the call), summing the first ``search_modes`` elastic modes, brackets the ``candidates``
           highest local maxima of each sample.
        2. Each bracket (two grid cells) is scanned with ``local_points`` exact evaluations
           (all modes), and the best point is polished by Newton steps on ``u' = 0``,
           kept inside its sub-cell. The window ends are candidates too.
        The response is exact; the maximum found is not always to round-off: the highest
        FE modes ripple the crest (about 1e-5 relative), the polish may end on a crest
        next to the highest one, and four Newton steps can leave a step of up to 3e-5 s (a
        value error up to about 5e-9 m, |u"| dt^2 / 2). The tests bound the result against a brute-force
        scan of the exact response (docs/model.md gives the measured agreement). Samples are processed in blocks of about
        ``grid_elements`` grid values (cache-sized: larger blocks are slower, not faster).
        """
        S = self.omega.shape[0]
        k = candidates
        # each sample's grid depends on its own first frequency only (never on the other
        # samples of the call), rounded up a geometric ladder so that samples of similar
        # frequency share one grid and are evaluated together
        need = (t_end - t_start) * self.omega_d[:, 0] / (2 * np.pi) * points_per_period + 1
        step = np.ceil(np.log(np.maximum(need, 16.0) / 16.0) / np.log(GRID_LADDER))
        n_rows = np.ceil(16.0 * GRID_LADDER**step).astype(int) + 1
        if n_rows.max() > MAX_GRID_POINTS:
            k = int(np.argmax(n_rows))
            raise ValueError(
                f"the first natural frequency {self.omega_d[k, 0] / (2 * np.pi):.4g} Hz needs {int(n_rows[k])} grid "
                f"points over the {t_end - t_start:g} s window (at most {MAX_GRID_POINTS}): the design and model "
                f"parameters are not those of a flexible manipulator this model describes")
        # 1. per grid size: the coarse search -> k candidate times and the cell width
        cand = np.empty((S, k))
        cell = (t_end - t_start) / (n_rows - 1.0)
        for n in np.unique(n_rows):
            members = np.nonzero(n_rows == n)[0]
            self._candidates_on_grid(members, int(n), t_start, t_end, search_modes, k, grid_elements, cand)
        # 2. all samples at once, in cache-sized blocks: exact scan of each bracket, Newton
        best = np.empty(S)
        best_t = np.empty(S)
        block = max(1, int(grid_elements // (8 * k * local_points)))
        for lo in range(0, S, block):
            rows = np.arange(lo, min(S, lo + block))
            best[rows], best_t[rows] = self._refine(rows, cand[rows], cell[rows], t_start, t_end, local_points,
                                                    newton_iterations)
        return best, best_t

    def _candidates_on_grid(self, members, n, t_start, t_end, search_modes, k, grid_elements, cand) -> None:
        """The times of the ``k`` highest local maxima of |u_tip| on the coarse grid of
        ``n`` points (rows ``members``), written to ``cand[members]``."""
        grid = np.linspace(t_start, t_end, n)
        chunk = max(1, int(grid_elements // n))
        kk = min(k, n - 2)
        for lo in range(0, len(members), chunk):
            rows = members[lo : lo + chunk]
            R = len(rows)
            a = np.abs(self._tip_grid(grid, rows, search_modes))
            # the k highest local maxima of the coarse grid (distinct peaks, not k points
            # of one broad peak), ranked by the vertex of the parabola through each one
            # and its neighbours (nearly equal peaks are common: accelerating and braking
            # phases of a symmetric slew); the window ends count as local maxima
            is_peak = np.ones_like(a, dtype=bool)
            is_peak[:, 1:] &= a[:, 1:] >= a[:, :-1]
            is_peak[:, :-1] &= a[:, :-1] >= a[:, 1:]
            vertex = a.copy()
            left, mid, right = a[:, :-2], a[:, 1:-1], a[:, 2:]
            curv = 2 * mid - left - right
            with np.errstate(divide="ignore", invalid="ignore"):
                bump = np.where(curv > 0, (right - left) ** 2 / (8 * curv), 0.0)
            vertex[:, 1:-1] += np.minimum(bump, np.abs(right - left))
            vertex = np.where(is_peak, vertex, -1.0)
            idx = np.empty((R, k), dtype=np.intp)
            ar = np.arange(R)
            for c in range(kk):  # k argmax passes: much faster than argpartition here
                idx[:, c] = np.argmax(vertex, axis=1)
                vertex[ar, idx[:, c]] = -2.0
            idx[:, kk:] = idx[:, :1]  # (tiny grids only) repeat the best
            cand[rows] = grid[idx]

    def _refine(self, rows, cand, cell, t_start, t_end, local_points, newton_iterations):
        """Exact maximum of |u_tip| near the candidate times ``cand`` (R, k) of ``rows``
        (cell widths ``cell`` (R,)): a scan of ``local_points`` exact values over two cells
        around each, then Newton steps on ``u' = 0`` from the best point, kept inside its
        sub-cell; the window ends are candidates too. Returns (R,) values and times."""
        R = len(rows)
        ar = np.arange(R)
        unit = np.linspace(-1.0, 1.0, local_points)
        t = np.clip(cand[:, :, None] + cell[:, None, None] * unit, t_start, t_end).reshape(R, -1)
        val = np.abs(self._tip_at(t, rows, derivatives=False)["u"])
        j = np.argmax(val, axis=1)
        t_scan = t[ar, j][:, None]
        hs = (cell * (unit[1] - unit[0]))[:, None]
        t_lo, t_hi = np.maximum(t_scan - hs, t_start), np.minimum(t_scan + hs, t_end)
        tb = t_scan
        for _ in range(newton_iterations):
            r = self._tip_at(tb, rows)
            udd = np.where(r["udd"] != 0, r["udd"], 1.0)
            tb = np.clip(tb - r["ud"] / udd, t_lo, t_hi)
        t_all = np.concatenate([tb, t_scan, np.broadcast_to(np.array([t_start, t_end]), (R, 2))], axis=1)
        val = np.abs(self._tip_at(t_all, rows, derivatives=False)["u"])
        j = np.argmax(val, axis=1)
        return val[ar, j], t_all[ar, j]
