# FROZEN reference oracle: flexrbo_ros/reliability/form.py as it was at c3f3c17 (the
# generator engine: one Python generator per start of each problem), before the batched
# engine replaced it. tests/reliability/test_form_oracle.py compares the engine with it
# bit for bit and bench/bench_reliability.py times it. Never edit it.
"""First-order reliability method (FORM) in standard-normal space, batched.

FORM finds the design point ``u* = argmin |u| s.t. g(u) = 0`` (paper Eq. 27) and
approximates ``P_f = Phi(-beta)`` (Eq. 26) with the signed index
``beta = sign(g(0)) |u*|``.

Two iterations are available:

``"hlrf"``
    Hasofer-Lind-Rackwitz-Fiessler: jump to the point of the linearised limit state
    nearest the origin, ``u_{k+1} = ((grad.u_k - g(u_k)) / |grad|^2) grad``. Fast, but may
    oscillate or diverge on strongly non-linear limit states.
``"ihlrf"`` (default)
    Improved HL-RF of Zhang & Der Kiureghian (1995): the HL-RF point only gives the search
    direction ``d = u_HLRF - u``; the step ``lambda`` is chosen by an Armijo backtracking
    on the merit function ``m(u) = |u|^2 / 2 + c |g(u)|`` with ``c > |u| / |grad g|``
    (here ``c = 2 max(|u|, |u_HLRF|) / |grad g|``, which is also positive at ``u = 0``).
    ``d`` is a descent direction of ``m`` (directional derivative ``u.d - c|g| < 0``
    away from the solution), which makes the iteration globally convergent. A step is
    accepted when ``m(u + lambda d) <= m(u) + 0.5 lambda (u.d - c|g|)``. The first trial
    is ``min(1, 2 lambda_prev)`` (so a curved limit state that needed short steps does not
    pay a rejected full step every iteration) and rejected trials are shortened by the
    safeguarded minimiser of the quadratic merit model (factor in ``[0.1, 0.5]``); on a
    nearly linear limit state every step is the full HL-RF step.

Gradients are finite differences with a per-variable step ``h_i = fd_step max(1, |u_i|)``
and the whole stencil (plus the centre when its value is not already known) is evaluated
in ONE call of ``g``; every line-search trial is one call (or ``line_search_points``
trials per call). When a line search fails with forward differences, the gradient at the
same point is re-estimated by central differences and the iteration goes on with them
(near the solution the ``O(fd_step)`` error of a forward gradient can spoil the HL-RF
direction for the merit function). Every evaluated point is counted. The iteration stops only when the
point is on the limit state (``|g(u)| <= tol |g(0)|``, or ``tol g_scale``) AND stationary
(``1 - |alpha.u| / |u| <= stationarity_tol`` with ``alpha = -grad/|grad|``, or
``|u| ~ 0``); otherwise ``converged`` is False with a ``message`` saying why.

Implementation: each start of each problem is a generator that yields the points it needs
and receives their values. :func:`form_batch` drives many of them and stacks their requests
into one call of the limit state per round, so a problem gets exactly the same iterates
whether it is solved alone (:func:`form`) or in a batch.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.special import ndtr  # Phi; what scipy.stats.norm.cdf/sf call, without their ~0.1 ms overhead

from flexrbo_ros.reliability.checks import count, limit_state_values
from flexrbo_ros.seeding import check_seed, generator
from flexrbo_ros.reliability.result import FormResult

__all__ = ["form", "form_batch"]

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

# status codes (see FormResult)
CONVERGED, MAX_ITER, BUDGET, NONFINITE, LINE_SEARCH, ZERO_GRAD, STALLED, BEYOND = range(8)

GBatch = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class _Options:
    method: str
    tol: float
    stationarity_tol: float
    max_iterations: int
    max_evaluations: int | None
    fd_step: float
    fd_scheme: str
    line_search_points: int
    g_scale: float | None
    step_tol: float
    recentre: bool
    beta_max: float | None
    speculative: bool = False
    projection: bool = False


@dataclass
class _Shared:
    """Per-problem data shared by its starts: g(0), set after the first call."""

    g0: float | None = None


@dataclass
class _Outcome:
    """What one start returns."""

    status: int
    message: str
    u: np.ndarray | None = None
    gu: float = float("nan")
    alpha: np.ndarray | None = None
    evaluations: int = 0
    calls: int = 0
    iterations: int = 0
    history: list[tuple[np.ndarray, float]] = field(default_factory=list)


# --------------------------------------------------------------------------- one start
def _stencil(u: np.ndarray, with_centre: bool, scheme: str, opt: _Options) -> tuple[np.ndarray, np.ndarray]:
    """Points of the finite-difference stencil at ``u`` (centre first if requested)."""
    dim = u.size
    h = opt.fd_step * np.maximum(1.0, np.abs(u))
    steps = np.diag(h)
    parts = [u[None, :]] if with_centre else []
    parts.append(u + steps)
    if scheme == "central":
        parts.append(u - steps)
    pts = np.concatenate(parts, axis=0)
    assert pts.shape == (dim * (2 if scheme == "central" else 1) + with_centre, dim)
    return pts, h


def _run_start(u0: np.ndarray, opt: _Options, shared: _Shared) -> Generator[np.ndarray, np.ndarray | None, _Outcome]:
    """One FORM start. Yields ``(m, dim)`` points, receives ``(m,)`` values or ``None``
    when the evaluation budget refuses the request; returns an :class:`_Outcome`."""
    dim = u0.size
    u = u0.astype(float).copy()
    gu: float | None = None  # g(u) if already known
    out = _Outcome(status=MAX_ITER, message="")
    last_alpha: np.ndarray | None = None
    last_u: np.ndarray | None = None
    last_g = float("nan")
    lam_prev = 1.0
    # forward differences are switched to central ones (for the rest of this start) when a
    # line search fails: near the solution the O(fd_step) error of a forward gradient can
    # make the HL-RF direction useless for the merit function (Dennis & Schnabel, 1983,
    # Sect. 5.6: switch to central differences when the forward ones stop making progress)
    scheme = opt.fd_scheme

    def finish(status: int, message: str) -> _Outcome:
        out.status, out.message = status, message
        out.u, out.gu, out.alpha = last_u, last_g, last_alpha
        return out

    def refused(npts: int) -> _Outcome:
        return finish(
            BUDGET,
            f"evaluation budget exhausted: the next call needs {npts} point(s), which would "
            f"exceed max_evaluations={opt.max_evaluations}; not converged",
        )

    # the stencil around an accepted trial point, evaluated with it (``speculative``)
    ahead: tuple[str, np.ndarray, np.ndarray] | None = None
    while True:
        # ---- value (if unknown) and finite-difference gradient at u, one call (none if
        # the stencil came with the trial point that was accepted)
        if ahead is not None and ahead[0] == scheme:
            h, vals = ahead[1], ahead[2]
        else:
            pts, h = _stencil(u, gu is None or opt.recentre, scheme, opt)
            vals = yield pts
            if vals is None:
                return refused(len(pts))
            out.evaluations += len(pts)
            out.calls += 1
        ahead = None
        if gu is None or opt.recentre:
            gu, vals = float(vals[0]), vals[1:]
        out.iterations += 1
        g0 = shared.g0
        if g0 is None or not math.isfinite(g0):
            return finish(NONFINITE, f"limit state is not finite at the mean point u=0 (g(0)={g0})")
        if not math.isfinite(gu) or not np.all(np.isfinite(vals)):
            return finish(
                NONFINITE,
                f"limit state returned a non-finite value at iteration {out.iterations} "
                f"(u={np.array2string(u, precision=4)}); not converged",
            )
        if scheme == "central":
            grad = (vals[:dim] - vals[dim:]) / (2.0 * h)
        else:
            grad = (vals - gu) / h
        out.history.append((u.copy(), gu))
        gnorm = float(np.linalg.norm(grad))
        last_u, last_g = u.copy(), gu
        if not (gnorm > 0.0 and math.isfinite(gnorm)):
            return finish(
                ZERO_GRAD,
                f"zero or non-finite gradient at iteration {out.iterations} ({scheme} differences, "
                f"u={np.array2string(u, precision=4)}): the limit state does not vary here, so "
                f"no design point can be found from this start; not converged",
            )
        last_alpha = -grad / gnorm

        if g0 == 0.0 and np.any(u != 0.0):
            # the mean point is on the limit state: it is the design point (beta = 0)
            u, gu = np.zeros(dim), 0.0
            continue

        # ---- stopping: on the limit state AND stationary
        unorm = float(np.linalg.norm(u))
        scale = opt.g_scale if opt.g_scale is not None else (abs(g0) if g0 != 0.0 else 1.0)
        on_surface = abs(gu) <= opt.tol * scale
        misalign = 0.0 if unorm <= U_TINY else 1.0 - abs(float(last_alpha @ u)) / unorm
        if on_surface and misalign <= opt.stationarity_tol:
            return finish(
                CONVERGED,
                f"converged: |g(u*)|/scale = {abs(gu) / scale:.2e} <= tol and "
                f"1 - |alpha.u*|/|u*| = {max(misalign, 0.0):.2e} <= stationarity_tol",
            )
        if out.iterations >= opt.max_iterations:
            return finish(
                MAX_ITER,
                f"maximum number of iterations ({opt.max_iterations}) reached without "
                f"convergence (|g|/|g(0)| = {abs(gu) / scale:.2e}, "
                f"1 - |alpha.u|/|u| = {misalign:.2e})",
            )

        # ---- stationary and just off the limit state: step onto the linearised surface
        # along the gradient alone, when the last step had to be shortened or this
        # iteration's first HL-RF trial is rejected. The HL-RF step would add a
        # tangential part of about |u| sqrt(2 misalign), which on a kinked limit state is
        # within the gradient's own error: the iterate zig-zags along the surface and the
        # merit line search shortens every step, so |g| shrinks only slowly.
        can_project = (opt.projection and opt.method != "hlrf" and misalign <= opt.stationarity_tol
                       and unorm > U_TINY and abs(gu) <= PROJECTION_BELOW * opt.tol * scale
                       and float(abs(gu) / gnorm) <= PROJECTION_MAX * max(1.0, unorm))

        def project() -> Generator[np.ndarray, np.ndarray | None, tuple | None]:
            """The projection's call: (u, g(u), stencil ahead) if |g| fell, None if not,
            () if the budget refuses the point."""
            p_u = u - (gu / gnorm**2) * grad
            spec = None
            if opt.speculative and not opt.recentre:
                spec, h_spec = _stencil(p_u, False, scheme, opt)
                pv = yield np.concatenate([p_u[None, :], spec], axis=0)
                if pv is None:  # over budget: the point alone
                    spec = None
                    pv = yield p_u[None, :]
            else:
                pv = yield p_u[None, :]
            if pv is None:
                return ()
            out.evaluations += len(pv)
            out.calls += 1
            g_p = float(pv[0])
            if not (math.isfinite(g_p) and abs(g_p) < abs(gu)):
                return None  # not linear even at this scale: the HL-RF line search goes on
            return p_u, g_p, None if spec is None else (scheme, h_spec, pv[1:])

        projected = None
        if can_project and lam_prev < 1.0:
            can_project = False  # once per iteration
            projected = yield from project()
            if projected == ():
                return refused(1)
            if projected is not None:
                u, gu, ahead = projected
                continue

        # ---- HL-RF point
        u_hl = ((float(grad @ u) - gu) / gnorm**2) * grad
        if opt.beta_max is not None and unorm > opt.beta_max and float(np.linalg.norm(u_hl)) > opt.beta_max:
            sf = float(ndtr(-opt.beta_max))
            side = "0" if g0 < 0 else "1"
            return finish(
                BEYOND,
                f"the design point lies beyond beta_max={opt.beta_max:g} (|u| = {unorm:.3g}, its "
                f"linearised estimate {float(np.linalg.norm(u_hl)):.3g}): the reliability is {side} "
                f"to within Phi(-beta_max) = {sf:.1e} under the linearisation of this search (FORM is "
                f"local: a nearer design point elsewhere is not excluded); not converged",
            )
        if opt.method == "hlrf":
            u, gu = u_hl, None
            continue

        # ---- iHLRF: Armijo line search on the merit function along d = u_hl - u
        d = u_hl - u
        c = MERIT_GAMMA * max(unorm, float(np.linalg.norm(u_hl))) / gnorm
        m0 = 0.5 * unorm**2 + c * abs(gu)
        slope = min(float(u @ d) - c * abs(gu), 0.0)  # grad g . d = -g(u)
        accepted = False
        g_before = gu
        trial = 0
        lam = min(1.0, LS_GROWTH * lam_prev)
        dnorm = float(np.linalg.norm(d))
        while trial < MAX_LINE_SEARCH and not accepted:
            if trial and lam * dnorm <= opt.step_tol * max(1.0, unorm):
                break  # shorter steps than step_tol cannot make progress
            n_try = min(opt.line_search_points, MAX_LINE_SEARCH - trial)
            if opt.speculative and (trial >= 2 or on_surface):
                # after two rejected trials (the second, from the quadratic model, is
                # usually accepted), or from the start when polishing on the limit state
                # (where full steps are mostly rejected): the next shorter trials (down to
                # step_tol) together, up to SPECULATIVE_TRIALS per call (one round instead
                # of one per trial)
                floor = opt.step_tol * max(1.0, unorm)
                to_floor = math.ceil(math.log(max(lam * dnorm / floor, 1.0)) / math.log(1 / ARMIJO_B)) + 1
                n_try = min(MAX_LINE_SEARCH - trial, SPECULATIVE_TRIALS, max(1, to_floor))
            lams = lam * ARMIJO_B ** np.arange(n_try)
            trial_pts = u + lams[:, None] * d
            spec = None
            if (opt.speculative and n_try == 1 and not opt.recentre and not on_surface
                    and abs(gu) <= SPECULATE_BELOW * scale):
                # the trial point with its own stencil: if it is accepted (most steps are),
                # the next gradient needs no call of its own (one round per iteration)
                spec, h_spec = _stencil(trial_pts[0], False, scheme, opt)
                tv = yield np.concatenate([trial_pts, spec], axis=0)
                if tv is None:  # over budget: the trial point alone
                    spec = None
                    tv = yield trial_pts
            else:
                tv = yield trial_pts
            if tv is None:
                return refused(len(trial_pts))
            out.evaluations += len(tv)
            out.calls += 1
            if spec is not None:
                tv, spec_vals = tv[:1], tv[1:]
            merit = 0.5 * np.sum(trial_pts**2, axis=1) + c * np.abs(tv)
            ok = np.isfinite(tv) & (merit <= m0 + ARMIJO_A * lams * slope)
            if np.any(ok):
                j = int(np.argmax(ok))  # largest accepted step
                u, gu = trial_pts[j].copy(), float(tv[j])
                lam_prev = float(lams[j])
                accepted = True
                if spec is not None:
                    ahead = (scheme, h_spec, spec_vals)
            elif n_try == 1 and np.isfinite(merit[0]):
                # safeguarded minimiser of the quadratic through m0, slope and m(lam)
                lo = lams[0]
                curv = merit[0] - m0 - slope * lo
                lam = lo * ARMIJO_B if curv <= 0 else min(max(-slope * lo * lo / (2.0 * curv), 0.1 * lo), ARMIJO_B * lo)
            else:
                lam = float(lams[-1]) * ARMIJO_B
            trial += n_try
            if not accepted and can_project:  # a rejected HL-RF trial at a stationary point
                can_project = False
                projected = yield from project()
                if projected == ():
                    return refused(1)
                if projected is not None:
                    break
        if projected:
            u, gu, ahead = projected
            continue
        # a shortened step that hardly moves: the merit function no longer decreases
        tiny = accepted and lam_prev < 1.0 and lam_prev * dnorm <= opt.step_tol * max(1.0, unorm)
        if (tiny or not accepted) and scheme == "forward":
            scheme = "central"  # retry with an O(fd_step^2) gradient
            continue
        if on_surface and (tiny or not accepted):
            return finish(
                STALLED,
                f"stalled on the limit state at iteration {out.iterations}: |g|/scale = "
                f"{abs(g_before) / scale:.2e} <= tol, but 1 - |alpha.u|/|u| = {misalign:.2e} > "
                f"stationarity_tol and the merit function no longer decreases (g is not smooth "
                f"or is noisy here at the scale of fd_step, e.g. a kink); beta is that of the last "
                f"iterate and may be inaccurate; not converged",
            )
        if tiny or not accepted:
            what = (f"no sufficient decrease of the merit function after {trial} trial steps"
                    if not accepted else
                    f"the accepted step is shorter than step_tol={opt.step_tol:g} (relative)")
            return finish(
                LINE_SEARCH,
                f"line search failed at iteration {out.iterations}: {what}, off the limit state "
                f"(|g|/scale = {abs(g_before) / scale:.2e} > tol); not converged",
            )


# --------------------------------------------------------------------------- one problem
def _beta_of(u: np.ndarray | None, g0: float | None) -> float:
    if u is None or g0 is None or not math.isfinite(g0):
        return float("nan")
    return float(np.sign(g0) * np.linalg.norm(u))


def _make_result(best: _Outcome, g0: float | None, opt: _Options, evaluations: int, calls: int,
                 iterations: int, starts: int, n_conv: int, message: str) -> FormResult:
    beta = _beta_of(best.u, g0)
    return FormResult(
        beta=beta,
        reliability=float(ndtr(beta)),
        failure_probability=float(ndtr(-beta)),
        design_point=None if best.u is None else best.u.copy(),
        importance_factors=None if best.alpha is None else best.alpha.copy(),
        evaluations=int(evaluations),
        iterations=int(iterations),
        converged=best.status == CONVERGED,
        message=message,
        method=opt.method,
        status=int(best.status),
        calls=int(calls),
        g0=float("nan") if g0 is None else float(g0),
        limit_state_value=float(best.gu),
        starts=starts,
        starts_converged=n_conv,
        history=best.history,
    )


def _run_problem(starts: np.ndarray, opt: _Options) -> Generator[np.ndarray, np.ndarray, FormResult]:
    """All starts of one problem; row 0 of ``starts`` is the primary start. Yields the
    stacked requests of its active starts (plus ``u = 0`` in the first call if no start is
    at the origin), enforcing the per-problem evaluation budget in start order."""
    n_starts, dim = starts.shape
    shared = _Shared()
    # the starts see g / s, s = g_scale or the largest |g| of the first call (the mean
    # point and the first stencil): the iteration is then the same for g in any units,
    # 1e-300 or 1e300 (|grad g|^2 no longer under- or overflows), also when g(0) is tiny
    # beside the gradient. Their tolerance scale is the same as unscaled: g_scale / s
    # = 1, or |g(0)| / s (their own |g(0)|).
    s, g0_raw = 1.0, None
    gens = [_run_start(u0, replace(opt, g_scale=None if opt.g_scale is None else 1.0), shared) for u0 in starts]
    pending: dict[int, np.ndarray] = {i: next(gen) for i, gen in enumerate(gens)}
    outcomes: list[_Outcome | None] = [None] * n_starts
    zero_from_primary = not np.any(starts[0] != 0.0)
    budget = opt.max_evaluations
    used = 0
    calls = 0
    first = True
    while pending:
        extra = 1 if (first and not zero_from_primary) else 0
        taken: list[int] = []
        parts: list[np.ndarray] = []
        size = extra
        for i in sorted(pending):
            req = pending[i]
            while req is not None and budget is not None and used + size + len(req) > budget:
                try:  # refused: the start stops, or asks for fewer points
                    req = gens[i].send(None)
                except StopIteration as stop:
                    outcomes[i] = stop.value
                    req = None
            if req is None:
                del pending[i]
                continue
            pending[i] = req
            taken.append(i)
            parts.append(req)
            size += len(req)
        if not taken:
            break
        if extra:
            parts.insert(0, np.zeros((1, dim)))
        vals = yield np.concatenate(parts, axis=0)
        used += size
        calls += 1
        if first:
            g0 = float(vals[0])  # u = 0 is row 0 either way
            finite = np.abs(vals[np.isfinite(vals)])
            if opt.g_scale is not None:
                s = opt.g_scale
            elif finite.size and finite.max() > 0.0:
                s = float(finite.max())
            shared.g0, g0_raw = g0 / s, g0
            vals = vals[extra:]
            first = False
        if s != 1.0:
            vals = vals / s
        offset = 0
        for i, req in zip(taken, parts[extra:]):
            v = vals[offset:offset + len(req)]
            offset += len(req)
            try:
                pending[i] = gens[i].send(v)
            except StopIteration as stop:
                outcomes[i] = stop.value
                del pending[i]

    done = [o for o in outcomes if o is not None]
    assert len(done) == n_starts
    conv = [i for i, o in enumerate(done) if o.status == CONVERGED]
    iterations = sum(o.iterations for o in done)
    if conv:
        best_i = min(conv, key=lambda i: float(np.linalg.norm(done[i].u)))
    else:
        best_i = 0
    best = done[best_i]
    message = best.message
    if n_starts > 1:
        if conv:
            message += f" (start {best_i} of {n_starts}: smallest |u*| of {len(conv)} converged starts)"
        else:
            message += f" (none of {n_starts} starts converged; primary start reported)"
    if used == 0 and best.status == BUDGET:
        message = (f"evaluation budget exhausted before the first call: max_evaluations="
                   f"{budget} is smaller than one gradient stencil; not converged")
    if s != 1.0:  # back to g's own units
        best.gu = best.gu * s
        best.history = [(u, gu * s) for u, gu in best.history]
    return _make_result(best, g0_raw, opt, used, calls, iterations, n_starts, len(conv), message)


# --------------------------------------------------------------------------- public API
def _options(method: str, tol: float, stationarity_tol: float, max_iterations: int,
             max_evaluations: int | None, fd_step: float, fd_scheme: str,
             line_search_points: int, g_scale: float | None, step_tol: float,
             recentre: bool, beta_max: float | None, speculative: bool = False,
             projection: bool = False) -> _Options:
    if method not in ("hlrf", "ihlrf"):
        raise ValueError(f"method must be 'hlrf' or 'ihlrf', not {method!r}")
    if fd_scheme not in ("forward", "central"):
        raise ValueError(f"fd_scheme must be 'forward' or 'central', not {fd_scheme!r}")
    for name, value in (("tol", tol), ("stationarity_tol", stationarity_tol), ("fd_step", fd_step)):
        if not (_real(name, value) > 0 and math.isfinite(value)):
            raise ValueError(f"{name} must be positive and finite, not {value!r}")
    max_iterations = count("max_iterations", max_iterations, 1)
    if max_evaluations is not None:
        max_evaluations = count("max_evaluations", max_evaluations, 0)
    line_search_points = count("line_search_points", line_search_points, 1)
    if beta_max is not None and not (_real("beta_max", beta_max) > 0):
        raise ValueError(f"beta_max must be positive or None, not {beta_max!r}")
    if not (_real("step_tol", step_tol) >= 0):
        raise ValueError(f"step_tol must be >= 0, not {step_tol!r}")
    if g_scale is not None and not (math.isfinite(_real("g_scale", g_scale)) and g_scale > 0):
        raise ValueError(f"g_scale must be positive and finite or None, not {g_scale!r}")
    return _Options(method, float(tol), float(stationarity_tol), int(max_iterations),
                    None if max_evaluations is None else int(max_evaluations),
                    float(fd_step), fd_scheme, int(line_search_points),
                    None if g_scale is None else float(g_scale), float(step_tol),
                    bool(recentre), None if beta_max is None else float(beta_max), bool(speculative),
                    bool(projection))


def _real(name: str, value: Any) -> float:
    """``value`` as a float; a bool, a string or anything else not a real number is one
    ValueError naming the option."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, not {value!r}")
    return float(value)


def _starts(u0: np.ndarray, multistart: int, scale: float, seed) -> np.ndarray:
    multistart = count("multistart", multistart, 0)
    if multistart and not (math.isfinite(_real("multistart_scale", scale)) and scale > 0):
        raise ValueError(f"multistart_scale must be positive and finite, not {scale!r}")
    if multistart == 0:
        return u0[None, :]
    rng = generator(seed)
    extra = u0 + scale * rng.standard_normal((multistart, u0.size))
    return np.concatenate([u0[None, :], extra], axis=0)


def form_batch(
    g_batch: GBatch,
    dims_or_K: int | Sequence[int],
    dim: int | None = None,
    *,
    u0: np.ndarray | None = None,
    method: str = "ihlrf",
    tol: float = 1e-4,
    stationarity_tol: float = 1e-4,
    max_iterations: int = 100,
    max_evaluations: int | None = None,
    fd_step: float = 1e-3,
    fd_scheme: str = "forward",
    multistart: int = 0,
    multistart_scale: float = 1.0,
    seed=0,
    line_search_points: int = 1,
    g_scale: float | None = None,
    step_tol: float = 1e-6,
    recentre: bool = False,
    beta_max: float | None = None,
    speculative: bool = False,
    projection: bool = False,
) -> list[FormResult]:
    """FORM for K independent limit states at once, one stacked call per round.

    Parameters
    ----------
    g_batch
        ``g_batch(u, k_index) -> (N,)`` with ``u`` of shape ``(N, dim)`` in standard-normal
        space and ``k_index`` ``(N,)`` ints saying which problem each row belongs to. It is
        called once per round with the stencil / line-search points of all still active
        problems stacked (rows of a problem are contiguous, problems in increasing k).
    dims_or_K
        Either K (an int; then ``dim`` is required) or a sequence of the K problems'
        dimensions, which must all be equal because the rows share one array (pad with
        dummy variables otherwise).
    u0
        Start: ``None`` (origin), ``(dim,)`` for all problems or ``(K, dim)``.
    seed
        Seed of the multistart starts: one value used by every problem (so problem k
        gets the same starts as ``form(..., seed=seed)``) or a sequence of K seeds.
    max_evaluations
        Budget in points per problem.

    Other parameters are those of :func:`form`. Problems converge (or fail) independently
    and drop out; each result equals that of a separate :func:`form` call with
    ``g = lambda u: g_batch(u, full(len(u), k))``.
    """
    if isinstance(dims_or_K, (int, np.integer, float, bool, np.bool_)):
        K = count("K", dims_or_K, 0)
        if dim is None:
            raise ValueError("form_batch(g_batch, K, dim): dim is required when K is given")
    else:
        dims = [count("dim", d, 1) for d in dims_or_K]
        K = len(dims)
        if K and any(d != dims[0] for d in dims):
            raise ValueError("all problems of a batch must have the same dim (rows are stacked)")
        if dim is not None and K and dims[0] != dim:
            raise ValueError("dim disagrees with dims_or_K")
        dim = dims[0] if K else (dim or 1)
    dim = count("dim", dim, 1)
    opt = _options(method, tol, stationarity_tol, max_iterations, max_evaluations, fd_step,
                   fd_scheme, line_search_points, g_scale, step_tol, recentre, beta_max, speculative,
                   projection)
    if u0 is None:
        U0 = np.zeros((K, dim))
    else:
        U0 = np.asarray(u0, dtype=float)
        if U0.shape == (dim,):
            U0 = np.broadcast_to(U0, (K, dim))
        elif U0.shape != (K, dim):
            raise ValueError(f"u0 must have shape ({dim},) or ({K}, {dim}), not {U0.shape}")
        if not np.all(np.isfinite(U0)):
            raise ValueError("u0 must be finite")
    if isinstance(seed, (str, bytes, bool, np.bool_)):
        check_seed(seed)  # one clear error (not a sequence of characters or bytes)
    if seed is not None and not isinstance(seed, (int, np.integer, np.random.SeedSequence,
                                                   np.random.Generator, np.random.BitGenerator)):
        try:
            seeds = list(seed)
        except TypeError:
            raise ValueError(f"seed must be an int, a numpy SeedSequence or Generator, or a sequence of K={K} of "
                             f"them, got {seed!r}") from None
        if len(seeds) != K:
            raise ValueError(f"seed must be one value or a sequence of K={K} seeds")
    else:
        seeds = [seed] * K
    seeds = [check_seed(v) for v in seeds]

    problems = [_run_problem(_starts(U0[k].copy(), multistart, multistart_scale, seeds[k]), opt)
                for k in range(K)]
    results: list[FormResult | None] = [None] * K
    pending: dict[int, np.ndarray] = {}
    for k, p in enumerate(problems):
        try:
            pending[k] = next(p)
        except StopIteration as stop:
            results[k] = stop.value
    while pending:
        ks = sorted(pending)
        reqs = [pending[k] for k in ks]
        counts = [len(r) for r in reqs]
        pts = np.concatenate(reqs, axis=0)
        k_index = np.repeat(np.asarray(ks, dtype=int), counts)
        vals = limit_state_values(g_batch(pts, k_index), len(pts))
        offset = 0
        for k, n in zip(ks, counts):
            v = vals[offset:offset + n].copy()
            offset += n
            try:
                pending[k] = problems[k].send(v)
            except StopIteration as stop:
                results[k] = stop.value
                del pending[k]
    return [r for r in results]  # type: ignore[misc]


#: the keyword options of :func:`form` and :func:`form_batch`
FORM_OPTIONS: tuple[str, ...] = tuple(
    name for name, p in inspect.signature(form_batch).parameters.items() if p.kind is p.KEYWORD_ONLY)


def check_options(options, where: str = "form", renamed: dict[str, str] | None = None) -> None:
    """One ValueError naming the unknown keyword options (and the known ones, under the
    names ``renamed`` gives them in ``where``)."""
    unknown = sorted(set(options) - set(FORM_OPTIONS))
    if unknown:
        names = [(renamed or {}).get(n, n) for n in FORM_OPTIONS]
        raise ValueError(f"{where}: unknown option{'s' if len(unknown) > 1 else ''} {', '.join(unknown)} "
                         f"(options: {', '.join(names)})")


def form(g: Callable[[np.ndarray], np.ndarray], dim: int, **options: Any) -> FormResult:
    """FORM design point and signed reliability index of ``g`` (paper Eqs. 26-27).

    ``options`` are the keyword options of :func:`form_batch` (the same defaults), one
    limit state instead of K.

    Parameters
    ----------
    g
        Limit state on standard-normal points: ``g(u) -> (n,)`` for ``u`` of shape
        ``(n, dim)``; ``g >= 0`` safe. Called once per iteration for the whole stencil
        and once per line-search call.
    u0
        Starting point (default the origin). ``g(0)`` is always evaluated (it fixes the
        sign of beta and the tolerance scale), in the first call.
    method
        ``"ihlrf"`` (default, merit-function line search) or ``"hlrf"``.
    tol, g_scale
        Limit-state tolerance: ``|g(u*)| <= tol * g_scale``; by default ``g_scale = |g(0)|``
        (1 if ``g(0) == 0``). Give the typical size of ``g`` as ``g_scale`` when ``g(0)``
        may be close to zero (a design near 50 % reliability).
    stationarity_tol
        ``1 - |alpha.u*| / |u*| <= stationarity_tol``.
    step_tol
        Stall test: on the limit state but not stationary, a line search that fails or
        accepts a step shorter than ``step_tol max(1, |u|)`` means the merit function no
        longer decreases (a kink or noise in ``g``). After switching forward to central
        differences once, FORM then stops with ``status=6`` and says so.
    recentre
        Evaluate the centre again with every stencil (one more point per iteration), so
        that the gradient and ``g(u)`` come from the same call. Use it when a value of
        ``g`` depends slightly on the other rows of its call (e.g. a time grid adapted
        to the whole batch), which otherwise shows up as noise in the differences.
    beta_max
        Far-tail cut-off (default None: none). When an iterate and its HL-RF estimate
        both lie beyond ``beta_max``, FORM stops with ``status=7``: along this search the
        reliability is 0 or 1 to within ``Phi(-beta_max)`` and more iterations would not
        change it (FORM is local: a nearer design point elsewhere, e.g. at a kink of the
        limit state, is not excluded).
    max_iterations
        Maximum number of iterations (gradient evaluations) per start.
    max_evaluations
        Budget in points (all starts together). Never exceeded: when the next call would
        exceed it, FORM stops with ``converged=False``, ``status=2`` and a message.
    fd_step, fd_scheme
        Finite-difference step ``h_i = fd_step max(1, |u_i|)``; ``"forward"`` needs
        ``dim`` (+1 for the centre) points per iteration, ``"central"`` ``2 dim`` (+1).
    multistart, multistart_scale, seed
        Number of extra starts drawn from ``N(u0, multistart_scale^2 I)`` with
        ``numpy.random.default_rng(seed)`` (default seed 0: reproducible); the converged start with the smallest
        ``|u*|`` is returned, evaluations and iterations are summed over starts.
    line_search_points
        iHLRF trial steps ``1, 1/2, 1/4, ...`` evaluated per call (default 1: fewest
        points; larger values: fewer calls).
    speculative
        Fewer calls (rounds) for a few more points. Near the limit state (``|g| <=
        SPECULATE_BELOW * scale``) each line-search trial point goes with the gradient
        stencil around it: when the trial is accepted, the rule on a nearly linear limit
        state, the next iteration needs no call of its own (same iterates); a rejected
        trial wastes its stencil (``dim`` or ``2 dim`` points, counted). Later
        backtracking trials (after two rejected ones, or all of them when polishing on
        the limit state) are evaluated up to :data:`SPECULATIVE_TRIALS` per call, halving
        the step each time. Worth it when a call costs more than its points (a
        vectorised or remote ``g``); default False (fewest points).
    projection
        iHLRF only. This step is taken when the iterate is already stationary and lies within
        :data:`PROJECTION_BELOW` ``tol * scale`` of the limit state, once the line search has
        had to shorten the previous step or rejects this iteration's first HL-RF trial. It
        goes along the gradient onto the linearised surface, ``u - g grad / |grad|^2``,
        instead of along the HL-RF direction. It is at
        most :data:`PROJECTION_MAX` ``max(1, |u|)`` long and goes with its stencil when
        ``speculative``. It is accepted when it lowers ``|g|``; otherwise the line search
        runs as usual. It helps on kinked or noisy limit states: there the HL-RF step's
        tangential part is within the gradient's error, so the iterate zig-zags along the
        surface while |g| shrinks slowly. Default False, which keeps the textbook iteration.

    Returns
    -------
    FormResult
        ``converged`` and ``message`` always say whether and why it stopped; non-finite
        values of ``g`` end the iteration with ``status=3`` rather than raising.
    """

    check_options(options)

    def g_batch(u: np.ndarray, k_index: np.ndarray) -> np.ndarray:
        return g(u)

    return form_batch(g_batch, 1, dim, **options)[0]


# help(form) shows its options with their defaults (those of form_batch)
form.__signature__ = inspect.Signature(
    [inspect.Parameter("g", inspect.Parameter.POSITIONAL_OR_KEYWORD),
     inspect.Parameter("dim", inspect.Parameter.POSITIONAL_OR_KEYWORD)]
    + [p for p in inspect.signature(form_batch).parameters.values() if p.kind is p.KEYWORD_ONLY],
    return_annotation="FormResult")
