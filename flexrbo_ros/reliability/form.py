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
direction for the merit function). Every evaluated point is counted. The iteration stops
only when the point is on the limit state (``|g(u)| <= tol |g(0)|``, or ``tol g_scale``)
AND stationary (``1 - |alpha.u| / |u| <= stationarity_tol`` with ``alpha = -grad/|grad|``,
or ``|u| ~ 0``); otherwise ``converged`` is False, ``status`` a
:class:`~flexrbo_ros.reliability.status.FormStatus` and ``message`` says why.

Implementation: every start of every problem is a lane of arrays
(:mod:`~flexrbo_ros.reliability.form_lanes`); :mod:`~flexrbo_ros.reliability.form_engine`
advances all of them together through the steps of
:mod:`~flexrbo_ros.reliability.hlrf`, one stacked call of the limit state per round.
Each lane's arithmetic is that of a scalar search, so a problem gets exactly the same
iterates whether it is solved alone (:func:`form`) or in a batch.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.special import ndtr  # Phi; what scipy.stats.norm.cdf/sf call, without their ~0.1 ms overhead

from flexrbo_ros.reliability.checks import GBatch, count, problem_points, problem_seeds
from flexrbo_ros.reliability.form_engine import Problems, run_rounds
from flexrbo_ros.reliability.form_lanes import Lanes, row_norms
from flexrbo_ros.reliability.hlrf import (PROJECTION_BELOW, PROJECTION_MAX, SPECULATE_BELOW,  # noqa: F401 (docs)
                                          SPECULATIVE_TRIALS)
from flexrbo_ros.reliability.result import FormResult
from flexrbo_ros.reliability.status import FormStatus, form_message, form_phrase, vector_text
from flexrbo_ros.options import check_choice
from flexrbo_ros.seeding import generator

#: the FORM variants: HL-RF and improved HL-RF (with a line search)
FORM_METHODS = ("hlrf", "ihlrf")
#: finite-difference schemes of the gradient
FD_SCHEMES = ("forward", "central")

__all__ = ["form", "form_batch", "FORM_OPTIONS", "check_options", "FormOptions"]


@dataclass(frozen=True)
class FormOptions:
    """The checked options of one FORM run (see :func:`form`)."""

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


def _options(method: str, tol: float, stationarity_tol: float, max_iterations: int,
             max_evaluations: int | None, fd_step: float, fd_scheme: str,
             line_search_points: int, g_scale: float | None, step_tol: float,
             recentre: bool, beta_max: float | None, speculative: bool = False,
             projection: bool = False) -> FormOptions:
    check_choice("method", method, FORM_METHODS)
    check_choice("fd_scheme", fd_scheme, FD_SCHEMES)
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
    return FormOptions(method, float(tol), float(stationarity_tol), max_iterations, max_evaluations,
                       float(fd_step), fd_scheme, line_search_points, None if g_scale is None else float(g_scale),
                       float(step_tol), bool(recentre), None if beta_max is None else float(beta_max),
                       bool(speculative), bool(projection))


def _real(name: str, value: Any) -> float:
    """``value`` as a float; a bool, a string or anything else not a real number is one
    ValueError naming the option."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, not {value!r}")
    return float(value)


def _start_points(u0: np.ndarray, multistart: int, scale: float, seeds: list, shared: bool) -> np.ndarray:
    """``(K, 1 + multistart, dim)`` starts: ``u0`` first, then ``u0 + scale z`` with ``z``
    from ``default_rng(seed)`` of each problem (one draw serves all when they share a seed
    that is not a stateful Generator or BitGenerator)."""
    multistart = count("multistart", multistart, 0)
    if multistart and not (math.isfinite(_real("multistart_scale", scale)) and scale > 0):
        raise ValueError(f"multistart_scale must be positive and finite, not {scale!r}")
    K, dim = u0.shape
    if multistart == 0 or K == 0:
        return u0[:, None, :].copy()
    if shared and not (seeds[0] is None or isinstance(seeds[0], (np.random.Generator, np.random.BitGenerator))):
        z = np.broadcast_to(generator(seeds[0]).standard_normal((multistart, dim)), (K, multistart, dim))
    else:
        z = np.stack([generator(s).standard_normal((multistart, dim)) for s in seeds])
    return np.concatenate([u0[:, None, :], u0[:, None, :] + scale * z], axis=1)


def form_batch(
    g_batch: GBatch,
    K: int,
    dim: int,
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
    K, dim
        Number of problems and of standard-normal variables (the same for all: the rows
        share one array; pad with dummy variables otherwise).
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
    K = count("K", K, 0)
    dim = count("dim", dim, 1)
    opt = _options(method, tol, stationarity_tol, max_iterations, max_evaluations, fd_step,
                   fd_scheme, line_search_points, g_scale, step_tol, recentre, beta_max, speculative,
                   projection)
    U0 = np.zeros((K, dim)) if u0 is None else problem_points("u0", u0, K, dim)
    seeds, shared = problem_seeds(seed, K)
    starts = _start_points(U0, multistart, multistart_scale, seeds, shared)
    if K == 0:
        return []
    lanes, problems = run_rounds(g_batch, starts, opt)
    return _results(lanes, problems, opt)


# ------------------------------------------------------------------------------ results
def _results(st: Lanes, pb: Problems, opt: FormOptions) -> list[FormResult]:
    """One FormResult per problem: its converged start with the smallest ``|u*|`` (else
    its primary start), counts summed over its starts, values back in g's units."""
    K, S = st.K, st.S
    conv = (st.status == FormStatus.CONVERGED).reshape(K, S)
    norms = row_norms(st.last_u).reshape(K, S)
    best = np.arange(K) * S + np.where(conv.any(axis=1), np.argmin(np.where(conv, norms, np.inf), axis=1), 0)
    known = st.has_last[best] & pb.has_g0 & np.isfinite(pb.g0)
    beta = np.where(known, np.sign(pb.g0) * norms.reshape(-1)[best], np.nan)
    g_last = st.last_g[best] * pb.s
    status = [FormStatus(v) for v in st.status[best].tolist()]
    messages = [_message(st, lane, status[k], opt, pb.used[k] == 0) for k, lane in enumerate(best.tolist())]
    columns = zip(best.tolist(), status, messages, beta.tolist(), ndtr(beta).tolist(), ndtr(-beta).tolist(),
                  pb.used.tolist(), st.iterations.reshape(K, S).sum(axis=1).tolist(), pb.calls.tolist(),
                  pb.g0.tolist(), g_last.tolist(), conv.sum(axis=1).tolist(), st.history(best), pb.s.tolist())
    return [FormResult(
        beta=b, reliability=r, failure_probability=f,
        design_point=st.last_u[lane].copy() if st.has_last[lane] else None,
        importance_factors=st.alpha[lane].copy() if st.has_alpha[lane] else None,
        evaluations=used, iterations=its, converged=stat == FormStatus.CONVERGED, message=msg, method=opt.method,
        status=stat, calls=calls, g0=g0, limit_state_value=g, starts=S, starts_converged=n_conv,
        history=list(zip(us, (gs * s).tolist())),
    ) for lane, stat, msg, b, r, f, used, its, calls, g0, g, n_conv, (us, gs), s in columns]


def _message(st: Lanes, lane: int, status: FormStatus, opt: FormOptions, first_call: bool) -> str:
    """The message of a problem's reported start (lane), from the FORM message table,
    with the multistart note when there are several starts."""
    flag, n = bool(st.note_flag[lane]), int(st.note_n[lane])
    fields: dict[str, Any] = dict(
        iteration=int(st.note_iteration[lane]), g_rel=float(st.note_g[lane]), misalign=float(st.note_x[lane]),
        npts=n, max_iterations=opt.max_iterations, max_evaluations=opt.max_evaluations,
        when=form_phrase("first call") if first_call else "", scheme="central" if flag else "forward")
    if status in (FormStatus.NON_FINITE, FormStatus.ZERO_GRADIENT):
        fields["u"] = vector_text(st.note_u[lane])
        fields["where"] = form_phrase("mean point", g0=float(st.g0[lane])) if flag else form_phrase("iterate", **fields)
    elif status == FormStatus.LINE_SEARCH:
        fields["reason"] = form_phrase("short step", step_tol=opt.step_tol) if flag else form_phrase("no decrease",
                                                                                                    trials=n)
    elif status == FormStatus.BEYOND_BETA_MAX:
        fields.update(beta_max=opt.beta_max, unorm=float(st.note_x[lane]), hl_norm=float(st.note_y[lane]),
                      side="0" if flag else "1", tail=float(ndtr(-opt.beta_max)))
    message = form_message(status, **fields)
    if st.S == 1:
        return message
    first = lane - lane % st.S
    converged = int(np.count_nonzero(st.status[first:first + st.S] == FormStatus.CONVERGED))
    return message + (form_phrase("best start", best=lane - first, starts=st.S, converged=converged) if converged
                      else form_phrase("no start", starts=st.S))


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
