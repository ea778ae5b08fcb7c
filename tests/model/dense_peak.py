"""A dense reference for ``delta = max |u_tip(t)|`` over a window, independent of the peak
search of :meth:`LinearResponse.peak_abs_tip` (used as truth by the tests).

The tip deflection is summed mode by mode from the closed-form modal solution of each
torque segment (``A + B s + Im(Z e^{iWs}) + e^{-sigma s}(C cos w s + D sin w s)`` per
mode, times the mode's tip shape), not from the collapsed tip coefficients the search
uses. It is sampled on a uniform grid of ``points`` over the window (20 us for 1.5 s:
8 points per period of the highest FE mode here), the exponentials advanced by complex
multiplication (``np.cumprod``, round-off about 1e-11 after 75,000 steps); the highest
``refine`` local maxima of each sample are then refined by golden-section search on the
exact response over one grid step either side, and the window ends count too.
"""

from __future__ import annotations

import numpy as np

GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


def exact_tip(resp, rows: np.ndarray, t: np.ndarray) -> np.ndarray:
    """u_tip [m] of samples ``rows`` (R,) at times ``t`` (R, k) [s], summed mode by mode."""
    seg = np.searchsorted(resp.starts, t, side="right") - 1
    out = np.zeros(t.shape)
    for g, c in enumerate(resp._coef):
        r, j = np.nonzero(seg == g)
        if not r.size:
            continue
        rr = rows[r]
        s = (t[r, j] - c.seg.t0)[:, None]
        w, sig = resp.omega_d[rr], resp.sigma[rr]
        eta = c.A[rr] + c.B[rr] * s + np.exp(-sig * s) * (c.C[rr] * np.cos(w * s) + c.D[rr] * np.sin(w * s))
        if c.seg.amp:
            eta = eta + (c.Z[rr] * np.exp(1j * c.seg.freq * s)).imag
        out[r, j] = np.sum(resp.tip_shape[rr] * eta, axis=1)
    return out


def _dense_abs(resp, rows: np.ndarray, t: np.ndarray) -> np.ndarray:
    """|u_tip| of samples ``rows`` on the uniform grid ``t`` (n,) [s], (R, n)."""
    out = np.zeros((len(rows), t.size))
    dt = t[1] - t[0]
    for c in resp._coef:
        cols = np.nonzero((t >= c.seg.t0) & (t < c.seg.t1))[0]
        if not cols.size:
            continue
        s0 = t[cols[0]] - c.seg.t0
        k = np.arange(cols.size)
        s = s0 + k * dt
        for m in range(resp.omega.shape[1]):
            lam = -resp.sigma[rows, m] + 1j * resp.omega_d[rows, m]
            steps = np.empty((len(rows), cols.size), complex)
            steps[:, 0] = np.exp(lam * s0)
            steps[:, 1:] = np.exp(lam * dt)[:, None]
            e = np.cumprod(steps, axis=1)  # exp(lam s_k)
            eta = c.A[rows, m, None] + c.B[rows, m, None] * s + (c.C[rows, m, None] - 1j * c.D[rows, m, None]) * e
            if c.seg.amp:
                eta = eta + (c.Z[rows, m, None] * np.exp(1j * c.seg.freq * s)).imag
            out[:, cols] += resp.tip_shape[rows, m, None] * eta.real
    return np.abs(out)


def dense_peak(resp, t_start: float, t_end: float, points: int = 75_001, refine: int = 8,
               chunk: int = 20, iterations: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """(delta (S,) [m], its time (S,) [s]) of every sample of ``resp`` over the window."""
    S = resp.omega.shape[0]
    t = np.linspace(t_start, t_end, points)
    dt = t[1] - t[0]
    best, best_t = np.empty(S), np.empty(S)
    for lo in range(0, S, chunk):
        rows = np.arange(lo, min(S, lo + chunk))
        a = _dense_abs(resp, rows, t)
        peak = np.zeros(a.shape, bool)
        peak[:, 1:-1] = (a[:, 1:-1] >= a[:, :-2]) & (a[:, 1:-1] >= a[:, 2:])
        score = np.where(peak, a, -1.0)
        top = np.argsort(score, axis=1)[:, -refine:]
        a_lo = np.maximum(t[top] - dt, t_start)
        b_hi = np.minimum(t[top] + dt, t_end)
        t_best, v_best = _golden_max(resp, rows, a_lo, b_hi, iterations)
        ends = np.broadcast_to([t_start, t_end], (len(rows), 2))
        t_all = np.concatenate([t_best, ends], axis=1)
        v_all = np.concatenate([v_best, np.abs(exact_tip(resp, rows, np.ascontiguousarray(ends)))], axis=1)
        j = np.argmax(v_all, axis=1)
        best[rows], best_t[rows] = v_all[np.arange(len(rows)), j], t_all[np.arange(len(rows)), j]
    return best, best_t


def _golden_max(resp, rows, a, b, iterations):
    """Golden-section maximum of |u_tip| on the brackets [a, b] (R, k): (times, values)."""
    x1, x2 = b - GOLDEN * (b - a), a + GOLDEN * (b - a)
    f1, f2 = np.abs(exact_tip(resp, rows, x1)), np.abs(exact_tip(resp, rows, x2))
    for _ in range(iterations):
        left = f1 >= f2  # the maximum is in [a, x2]: x1 becomes the new x2
        a, b = np.where(left, a, x1), np.where(left, x2, b)
        keep, f_keep = np.where(left, x1, x2), np.where(left, f1, f2)
        new = np.where(left, b - GOLDEN * (b - a), a + GOLDEN * (b - a))
        f_new = np.abs(exact_tip(resp, rows, new))
        x1, f1 = np.where(left, new, keep), np.where(left, f_new, f_keep)
        x2, f2 = np.where(left, keep, new), np.where(left, f_keep, f_new)
    return np.where(f1 >= f2, x1, x2), np.maximum(f1, f2)
