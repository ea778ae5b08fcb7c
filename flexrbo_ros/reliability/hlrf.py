"""The steps of the (improved) HL-RF iteration of FORM (paper Eq. 27), on arrays of lanes.

Each step takes the index array of the lanes it applies to and advances all of them with
array operations (:mod:`flexrbo_ros.reliability.form_lanes` holds their state). A step
either stops a lane, gives it its next request (the points of the next round) or hands
it on to the next step. The arithmetic of each lane is exactly that of the scalar
iteration (Zhang & Der Kiureghian 1995 for iHLRF): Python's ``x ** 2`` of a float is
``pow(x, 2)`` of the C library, which differs from ``x * x`` in about one value in a
thousand, so the squares of norms are ``np.float_power(x, 2.0)`` (the same ``pow``); row
dot products and norms are :func:`~flexrbo_ros.reliability.form_lanes.row_dots` and
:func:`~flexrbo_ros.reliability.form_lanes.row_norms`.

Steps, in the order a round applies them:

- :func:`receive_projection`, :func:`receive_trials` -- values of projection points and
  line-search trials;
- :func:`continue_line_search`, :func:`end_line_search` -- the next trial or the verdict
  of the merit line search, with the switch to central differences;
- :func:`next_gradient` -- the stencil of a new iterate (none if it came ahead);
- :func:`gradient_step`, :func:`stopping_test` -- finite-difference gradient and the
  stopping test (on the limit state and stationary);
- :func:`hlrf_step` -- the HL-RF point, then the HL-RF step or the line search.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from flexrbo_ros.reliability.form_lanes import (GRADIENT, LS_PROJECTION, PROJECTION, TRIAL, Lanes, every, py_max,
                                                py_min, row_dots, row_norms, some)
from flexrbo_ros.reliability.status import FormStatus

if TYPE_CHECKING:
    from flexrbo_ros.reliability.form import FormOptions

#: Armijo sufficient-decrease factor and backtracking ratio (Zhang & Der Kiureghian 1995).
ARMIJO_A = 0.5
ARMIJO_B = 0.5
#: merit-function penalty factor: c = MERIT_GAMMA * max(|u|, |u_HLRF|) / |grad g| (> 1).
MERIT_GAMMA = 2.0
#: maximum number of line-search trials per iteration (smallest step B**(n-1)).
MAX_LINE_SEARCH = 16
#: first trial step of an iteration: min(1, LS_GROWTH * previous accepted step).
LS_GROWTH = 2.0
#: speculative line search: the stencil goes with a trial point only when |g(u)|/scale is
#: below this (near the limit state the HL-RF step is nearly exact and is accepted; far
#: from it, e.g. the first step from the origin, full steps are often rejected).
SPECULATE_BELOW = 0.1
#: speculative line search: trial steps per call after a rejected trial.
SPECULATIVE_TRIALS = 4
#: |u| below this counts as the origin for the stationarity test.
U_TINY = 1e-12
#: ``projection``: only within this many ``tol * scale`` of the limit state ...
PROJECTION_BELOW = 3.0
#: ... and for a normal step no longer than this times max(1, |u|) (a stationary iterate
#: that close to the limit state needs far less).
PROJECTION_MAX = 0.05

#: trial step factors B**j of one call: lam * B**j
_STEP_FACTORS = ARMIJO_B ** np.arange(MAX_LINE_SEARCH)
_LOG_INV_B = math.log(1 / ARMIJO_B)


# ------------------------------------------------------------------------------ requests
def _attach_stencil(st: Lanes, idx: np.ndarray, base: np.ndarray, attach, opt: FormOptions) -> None:
    """The finite-difference stencil around ``base`` goes with the request where ``attach``;
    steps ``h_i = fd_step max(1, |base_i|)``."""
    st.stencil[idx] = attach
    st.base[idx] = base
    st.h[idx] = opt.fd_step * np.maximum(1.0, np.abs(base))


def request_gradient(st: Lanes, idx: np.ndarray, opt: FormOptions) -> None:
    """The stencil at ``u``, after the centre when ``g(u)`` is unknown (or ``recentre``)."""
    if not idx.size:
        return
    st.phase[idx] = GRADIENT
    st.n_head[idx] = (~st.gu_known[idx]) | opt.recentre
    st.head[idx, 0] = st.u[idx]
    _attach_stencil(st, idx, st.u[idx], True, opt)


def request_projection(st: Lanes, idx: np.ndarray, phase: int, opt: FormOptions) -> None:
    """The projection onto the linearised surface along the gradient alone,
    ``u - g grad / |grad|^2`` (with its stencil when ``speculative``)."""
    if not idx.size:
        return
    st.can_project[idx] = False  # once per iteration
    gnorm2 = np.float_power(st.gnorm[idx], 2.0)
    point = st.u[idx] - (st.gu[idx] / gnorm2)[:, None] * st.grad[idx]
    st.phase[idx] = phase
    st.n_head[idx] = 1
    st.head[idx, 0] = point
    _attach_stencil(st, idx, point, opt.speculative and not opt.recentre, opt)


def _ceil_log_inv_b(r: np.ndarray) -> np.ndarray:
    """``math.ceil(math.log(r) / math.log(1 / ARMIJO_B))`` for ``r >= 1``, at most
    MAX_LINE_SEARCH (also for a non-finite ``r``). numpy's log differs from the C
    library's in the last bit for about 1 value in 2,000, which would matter only where
    the quotient is next to an integer; there (within 2,000 ulps of the powers of 2 up to
    2**19, tested) the two agree."""
    return np.ceil(np.fmin(np.log(r) / _LOG_INV_B, MAX_LINE_SEARCH)).astype(int)


def _trial_count(st: Lanes, idx: np.ndarray, opt: FormOptions) -> np.ndarray:
    """Trial steps of this call: ``line_search_points``; when ``speculative``, after two
    rejected trials or when polishing on the limit state, the shorter steps down to
    step_tol together (up to SPECULATIVE_TRIALS)."""
    left = MAX_LINE_SEARCH - st.trials[idx]
    n_try = np.minimum(opt.line_search_points, left)
    many = (st.trials[idx] >= 2) | st.on_surface[idx] if opt.speculative else None
    if many is None or not some(many):
        return n_try
    m = idx[many]
    floor = opt.step_tol * py_max(1.0, st.unorm[m])
    to_floor = _ceil_log_inv_b(py_max(st.lam[m] * st.dnorm[m] / floor, 1.0)) + 1
    n_try[many] = np.minimum(np.minimum(left[many], SPECULATIVE_TRIALS), np.maximum(1, to_floor))
    return n_try


def request_trials(st: Lanes, idx: np.ndarray, opt: FormOptions) -> None:
    """The next line-search trials ``u + lam B**j d``; when ``speculative``, a single
    trial near the limit state goes with its stencil (accepted, it needs no call of its
    own for the next gradient)."""
    if not idx.size:
        return
    n_try = _trial_count(st, idx, opt)
    w = int(n_try.max())
    lams = st.lam[idx, None] * _STEP_FACTORS[:w]
    st.phase[idx], st.n_head[idx], st.lams[idx, :w] = TRIAL, n_try, lams
    head = st.u[idx, None, :] + lams[:, :, None] * st.d[idx, None, :]
    st.head[idx, :w] = head
    spec = (opt.speculative and not opt.recentre) & (n_try == 1) & ~st.on_surface[idx] \
        & (np.abs(st.gu[idx]) <= SPECULATE_BELOW * st.scale[idx])
    _attach_stencil(st, idx, head[:, 0], spec, opt)


# ---------------------------------------------------------------------- gradient, stop
def gradient_step(st: Lanes, idx: np.ndarray, h: np.ndarray, vals: np.ndarray, opt: FormOptions) -> np.ndarray:
    """Finite-difference gradient at ``u`` from the stencil values ``vals`` (steps ``h``);
    stops lanes whose values are not finite or whose gradient is zero. Returns the lanes
    that go on to the stopping test (a mean point on the limit state restarts there)."""
    if not idx.size:
        return idx
    st.iterations[idx] += 1
    dim, central, gu = st.dim, st.central[idx], st.gu[idx]
    finite = np.isfinite(vals)
    finite[:, dim:] |= ~central[:, None]  # forward differences have dim values
    bad_g0, ok = ~np.isfinite(st.g0[idx]), np.isfinite(gu) & np.logical_and.reduce(finite, axis=1)
    if some(bad_g0) or not every(ok):
        st.finish(idx[bad_g0], FormStatus.NON_FINITE, flag=True)
        bad = ~ok & ~bad_g0
        st.finish(idx[bad], FormStatus.NON_FINITE, u=st.u[idx[bad]], flag=False)
        keep = ok & ~bad_g0
        idx, h, vals, central, gu = idx[keep], h[keep], vals[keep], central[keep], gu[keep]
    u = st.u[idx]
    grad = np.where(central[:, None], (vals[:, :dim] - vals[:, dim:]) / (2.0 * h), (vals[:, :dim] - gu[:, None]) / h)
    st.record(idx, u, gu)
    gnorm = row_norms(grad)
    st.last_u[idx], st.last_g[idx], st.has_last[idx] = u, gu, True
    flat = ~((gnorm > 0.0) & np.isfinite(gnorm))
    if some(flat):
        st.finish(idx[flat], FormStatus.ZERO_GRADIENT, u=u[flat], flag=central[flat])
        idx, u, grad, gnorm = idx[~flat], u[~flat], grad[~flat], gnorm[~flat]
    st.alpha[idx], st.has_alpha[idx] = -grad / gnorm[:, None], True
    st.grad[idx], st.gnorm[idx] = grad, gnorm
    # the mean point is on the limit state: it is the design point (beta = 0)
    at_mean = st.g0[idx] == 0.0
    if not some(at_mean):
        return idx
    at_mean &= np.logical_or.reduce(u != 0.0, axis=1)
    reset = idx[at_mean]
    st.u[reset], st.gu[reset], st.gu_known[reset] = 0.0, 0.0, True
    request_gradient(st, reset, opt)
    return idx[~at_mean]


def stopping_test(st: Lanes, idx: np.ndarray, opt: FormOptions) -> np.ndarray:
    """Stop where ``u`` is on the limit state (``|g| <= tol scale``) AND stationary
    (``1 - |alpha.u|/|u| <= stationarity_tol``), or at max_iterations. Returns the lanes
    that iterate on, with their projection test made (see :func:`projection_first`)."""
    if not idx.size:
        return idx
    u, g_abs, scale = st.u[idx], np.abs(st.gu[idx]), st.scale[idx]
    unorm = row_norms(u)
    on_surface = g_abs <= opt.tol * scale
    misalign = 1.0 - np.abs(row_dots(st.alpha[idx], u)) / unorm
    misalign[unorm <= U_TINY] = 0.0  # the origin: no direction to align
    done = on_surface & (misalign <= opt.stationarity_tol)
    limit = ~done & (st.iterations[idx] >= opt.max_iterations)
    if some(done) or some(limit):
        g_rel = g_abs / scale
        st.finish(idx[done], FormStatus.CONVERGED, g=g_rel[done], x=py_max(misalign[done], 0.0))
        st.finish(idx[limit], FormStatus.MAX_ITERATIONS, g=g_rel[limit], x=misalign[limit])
        go = ~(done | limit)
        idx, unorm, misalign, g_abs, scale, on_surface = (idx[go], unorm[go], misalign[go], g_abs[go], scale[go],
                                                          on_surface[go])
    st.unorm[idx], st.on_surface[idx], st.misalign[idx] = unorm, on_surface, misalign
    st.can_project[idx] = False
    if opt.projection and opt.method != "hlrf":
        st.can_project[idx] = ((misalign <= opt.stationarity_tol) & (unorm > U_TINY)
                               & (g_abs <= PROJECTION_BELOW * opt.tol * scale)
                               & (g_abs / st.gnorm[idx] <= PROJECTION_MAX * py_max(1.0, unorm)))
    return idx


def projection_first(st: Lanes, idx: np.ndarray, opt: FormOptions) -> np.ndarray:
    """Stationary and just off the limit state after a shortened step: project before
    the HL-RF step (its tangential part, on a kinked limit state within the gradient's
    own error, makes the iterate zig-zag). Returns the lanes that take the HL-RF step."""
    if not idx.size:
        return idx
    first = st.can_project[idx] & (st.lam_prev[idx] < 1.0)
    request_projection(st, idx[first], PROJECTION, opt)
    return idx[~first]


# -------------------------------------------------------------------------------- HL-RF
def hlrf_step(st: Lanes, idx: np.ndarray, opt: FormOptions) -> None:
    """The HL-RF point ``u_HL = ((grad.u - g) / |grad|^2) grad``: stop beyond beta_max,
    else jump there (``hlrf``) or search along ``d = u_HL - u`` (``ihlrf``)."""
    if not idx.size:
        return
    u, gu, grad, gnorm, unorm = st.u[idx], st.gu[idx], st.grad[idx], st.gnorm[idx], st.unorm[idx]
    u_hl = ((row_dots(grad, u) - gu) / np.float_power(gnorm, 2.0))[:, None] * grad
    hl_norm = row_norms(u_hl)
    if opt.beta_max is not None:
        far = (unorm > opt.beta_max) & (hl_norm > opt.beta_max)
        if some(far):
            st.finish(idx[far], FormStatus.BEYOND_BETA_MAX, x=unorm[far], y=hl_norm[far], flag=st.g0[idx[far]] < 0)
            near = ~far
            idx, u, gu, gnorm, unorm, u_hl, hl_norm = (idx[near], u[near], gu[near], gnorm[near], unorm[near],
                                                       u_hl[near], hl_norm[near])
    if opt.method == "hlrf":
        st.u[idx], st.gu_known[idx] = u_hl, False
        request_gradient(st, idx, opt)
    else:
        start_line_search(st, idx, u, gu, gnorm, unorm, u_hl, hl_norm, opt)


def start_line_search(st: Lanes, idx: np.ndarray, u: np.ndarray, gu: np.ndarray, gnorm: np.ndarray,
                      unorm: np.ndarray, u_hl: np.ndarray, hl_norm: np.ndarray, opt: FormOptions) -> None:
    """iHLRF: Armijo search on the merit function ``m(u) = |u|^2/2 + c |g(u)|``, ``c =
    MERIT_GAMMA max(|u|, |u_HL|) / |grad|``, along ``d = u_HL - u``; first step ``min(1,
    LS_GROWTH lam_prev)`` (the arrays are those of lanes ``idx``)."""
    if not idx.size:
        return
    d = u_hl - u
    c = MERIT_GAMMA * py_max(unorm, hl_norm) / gnorm
    st.d[idx], st.c[idx], st.dnorm[idx] = d, c, row_norms(d)
    st.m0[idx] = 0.5 * np.float_power(unorm, 2.0) + c * np.abs(gu)
    st.slope[idx] = py_min(row_dots(u, d) - c * np.abs(gu), 0.0)  # grad g . d = -g(u)
    st.accepted[idx], st.g_before[idx], st.trials[idx] = False, gu, 0
    st.lam[idx] = py_min(1.0, LS_GROWTH * st.lam_prev[idx])
    request_trials(st, idx, opt)


# -------------------------------------------------------------------------- line search
def receive_trials(st: Lanes, idx: np.ndarray, opt: FormOptions) -> np.ndarray:
    """Accept the longest trial with sufficient decrease ``m(u + lam d) <= m(u) + ARMIJO_A
    lam slope``, else shorten the step (:func:`_shorten`); a rejected trial at a
    stationary point asks for the projection. Returns the lanes whose search goes on."""
    if not idx.size:
        return idx
    n_try = st.n_head[idx]
    w = int(n_try.max())
    lams, pts, tv = st.lams[idx, :w], st.head[idx, :w], st.head_vals[idx, :w]
    merit = 0.5 * np.add.reduce(np.square(pts), axis=2) + st.c[idx, None] * np.abs(tv)  # np.sum's reduction
    ok = (np.arange(w) < n_try[:, None]) & np.isfinite(tv) \
        & (merit <= st.m0[idx, None] + ARMIJO_A * lams * st.slope[idx, None])
    hit = np.logical_or.reduce(ok, axis=1)
    a, j = idx[hit], ok.argmax(axis=1)[hit]
    st.u[a], st.gu[a], st.lam_prev[a] = pts[hit, j], tv[hit, j], lams[hit, j]
    st.gu_known[a], st.accepted[a] = True, True
    _keep_ahead(st, a[st.stencil[a]])
    st.trials[idx] += n_try
    if every(hit):
        return idx
    _shorten(st, idx[~hit], merit[~hit], lams[~hit], n_try[~hit])
    project = ~hit & st.can_project[idx]
    request_projection(st, idx[project], LS_PROJECTION, opt)
    return idx[~project]


def _shorten(st: Lanes, idx: np.ndarray, merit: np.ndarray, lams: np.ndarray, n_try: np.ndarray) -> None:
    """After a rejected single trial: the safeguarded minimiser of the quadratic through
    m(0), the slope and m(lam) (factor in [0.1, ARMIJO_B]); after several: B times the
    shortest."""
    quad = (n_try == 1) & np.isfinite(merit[:, 0])
    lo, m0, slope = lams[:, 0], st.m0[idx], st.slope[idx]
    curv = merit[:, 0] - m0 - slope * lo
    q = -slope * lo * lo / (2.0 * curv)
    step = np.where(curv <= 0, lo * ARMIJO_B, py_min(py_max(q, 0.1 * lo), ARMIJO_B * lo))
    last = lams[np.arange(len(idx)), n_try - 1] * ARMIJO_B
    st.lam[idx] = np.where(quad, step, last)


def _keep_ahead(st: Lanes, idx: np.ndarray) -> None:
    """The stencil that came with the accepted point serves the next gradient."""
    if not idx.size:
        return
    st.ahead[idx], st.ahead_central[idx] = True, st.central[idx]
    st.ahead_h[idx], st.ahead_vals[idx] = st.h[idx], st.stencil_vals[idx]


def receive_projection(st: Lanes, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The projection is taken when it lowers ``|g|``: (lanes that took it, lanes that
    did not)."""
    if not idx.size:
        return idx, idx
    g_p = st.head_vals[idx, 0]
    better = np.isfinite(g_p) & (np.abs(g_p) < np.abs(st.gu[idx]))
    b = idx[better]
    st.u[b], st.gu[b], st.gu_known[b] = st.head[b, 0], g_p[better], True
    _keep_ahead(st, b[st.stencil[b]])
    return b, idx[~better]


def continue_line_search(st: Lanes, idx: np.ndarray, opt: FormOptions) -> np.ndarray:
    """The next trials while none is accepted, fewer than MAX_LINE_SEARCH were tried and
    the step is longer than step_tol; returns the lanes whose search has ended."""
    if not idx.size:
        return idx
    more = (st.trials[idx] < MAX_LINE_SEARCH) & ~st.accepted[idx] \
        & ~(st.lam[idx] * st.dnorm[idx] <= opt.step_tol * py_max(1.0, st.unorm[idx]))
    request_trials(st, idx[more], opt)
    return idx[~more]


def end_line_search(st: Lanes, idx: np.ndarray, opt: FormOptions) -> np.ndarray:
    """A failed search or a shortened step that hardly moves: forward differences switch
    to central ones (Dennis & Schnabel 1983, Sect. 5.6) and the iteration goes on; with
    central ones it stops, stalled on the limit state or failed off it. Returns the lanes
    that iterate on."""
    if not idx.size:
        return idx
    acc, lam_prev = st.accepted[idx], st.lam_prev[idx]
    tiny = acc & (lam_prev < 1.0) & (lam_prev * st.dnorm[idx] <= opt.step_tol * py_max(1.0, st.unorm[idx]))
    fail = tiny | ~acc
    switch = fail & ~st.central[idx]
    st.central[idx[switch]] = True
    stop = fail & ~switch
    g_rel = np.abs(st.g_before[idx]) / st.scale[idx]
    stalled = stop & st.on_surface[idx]
    st.finish(idx[stalled], FormStatus.STALLED, g=g_rel[stalled], x=st.misalign[idx[stalled]])
    failed = stop & ~st.on_surface[idx]
    st.finish(idx[failed], FormStatus.LINE_SEARCH, g=g_rel[failed], n=st.trials[idx[failed]], flag=tiny[failed])
    return idx[~stop]


def next_gradient(st: Lanes, idx: np.ndarray, opt: FormOptions) -> np.ndarray:
    """A new iterate: its stencil is requested, unless it came ahead with the point in
    the current scheme; returns those lanes (their gradient step is due now)."""
    if not idx.size:
        return idx
    use = st.ahead[idx] & (st.ahead_central[idx] == st.central[idx])
    st.ahead[idx] = False
    request_gradient(st, idx[~use], opt)
    return idx[use]
