# FROZEN reference oracle, never edited: the FORM engine of flexrbo_ros/reliability/form.py
# at c3f3c17 (one Python generator per start of each problem), which the batched engine
# replaced. Each definition's syntax tree is that of c3f3c17 without its docstring (written
# out by ast.unparse, so that no line repeats the live code), its constants one tuple
# assignment; the option checks (_options, _real, check_options) are the live ones, which
# only validate and normalise the options.
# tests/reliability/test_form_oracle.py compares the engines bit for bit;
# bench/bench_reliability.py times this one beside the new one.
from __future__ import annotations
import inspect
import math
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any
import numpy as np
from scipy.special import ndtr
from flexrbo_ros.reliability.checks import count, limit_state_values
from flexrbo_ros.seeding import check_seed, generator
from flexrbo_ros.reliability.result import FormResult
from flexrbo_ros.reliability.form import _options, _real, check_options
__all__ = ['form', 'form_batch']
ARMIJO_A, ARMIJO_B, MERIT_GAMMA, MAX_LINE_SEARCH, LS_GROWTH, SPECULATE_BELOW, SPECULATIVE_TRIALS, U_TINY, PROJECTION_BELOW, PROJECTION_MAX = (0.5, 0.5, 2.0, 16, 2.0, 0.1, 4, 1e-12, 3.0, 0.05)
CONVERGED, MAX_ITER, BUDGET, NONFINITE, LINE_SEARCH, ZERO_GRAD, STALLED, BEYOND = range(8)
GBatch = Callable[[np.ndarray, np.ndarray], np.ndarray]

@dataclass
class _Shared:
    g0: float | None = None

@dataclass
class _Outcome:
    status: int
    message: str
    u: np.ndarray | None = None
    gu: float = float('nan')
    alpha: np.ndarray | None = None
    evaluations: int = 0
    calls: int = 0
    iterations: int = 0
    history: list[tuple[np.ndarray, float]] = field(default_factory=list)

def _stencil(u: np.ndarray, with_centre: bool, scheme: str, opt: _Options) -> tuple[np.ndarray, np.ndarray]:
    dim = u.size
    h = opt.fd_step * np.maximum(1.0, np.abs(u))
    steps = np.diag(h)
    parts = [u[None, :]] if with_centre else []
    parts.append(u + steps)
    if scheme == 'central':
        parts.append(u - steps)
    pts = np.concatenate(parts, axis=0)
    assert pts.shape == (dim * (2 if scheme == 'central' else 1) + with_centre, dim)
    return (pts, h)

def _run_start(u0: np.ndarray, opt: _Options, shared: _Shared) -> Generator[np.ndarray, np.ndarray | None, _Outcome]:
    dim = u0.size
    u = u0.astype(float).copy()
    gu: float | None = None
    out = _Outcome(status=MAX_ITER, message='')
    last_alpha: np.ndarray | None = None
    last_u: np.ndarray | None = None
    last_g = float('nan')
    lam_prev = 1.0
    scheme = opt.fd_scheme

    def finish(status: int, message: str) -> _Outcome:
        out.status, out.message = (status, message)
        out.u, out.gu, out.alpha = (last_u, last_g, last_alpha)
        return out

    def refused(npts: int) -> _Outcome:
        return finish(BUDGET, f'evaluation budget exhausted: the next call needs {npts} point(s), which would exceed max_evaluations={opt.max_evaluations}; not converged')
    ahead: tuple[str, np.ndarray, np.ndarray] | None = None
    while True:
        if ahead is not None and ahead[0] == scheme:
            h, vals = (ahead[1], ahead[2])
        else:
            pts, h = _stencil(u, gu is None or opt.recentre, scheme, opt)
            vals = (yield pts)
            if vals is None:
                return refused(len(pts))
            out.evaluations += len(pts)
            out.calls += 1
        ahead = None
        if gu is None or opt.recentre:
            gu, vals = (float(vals[0]), vals[1:])
        out.iterations += 1
        g0 = shared.g0
        if g0 is None or not math.isfinite(g0):
            return finish(NONFINITE, f'limit state is not finite at the mean point u=0 (g(0)={g0})')
        if not math.isfinite(gu) or not np.all(np.isfinite(vals)):
            return finish(NONFINITE, f'limit state returned a non-finite value at iteration {out.iterations} (u={np.array2string(u, precision=4)}); not converged')
        if scheme == 'central':
            grad = (vals[:dim] - vals[dim:]) / (2.0 * h)
        else:
            grad = (vals - gu) / h
        out.history.append((u.copy(), gu))
        gnorm = float(np.linalg.norm(grad))
        last_u, last_g = (u.copy(), gu)
        if not (gnorm > 0.0 and math.isfinite(gnorm)):
            return finish(ZERO_GRAD, f'zero or non-finite gradient at iteration {out.iterations} ({scheme} differences, u={np.array2string(u, precision=4)}): the limit state does not vary here, so no design point can be found from this start; not converged')
        last_alpha = -grad / gnorm
        if g0 == 0.0 and np.any(u != 0.0):
            u, gu = (np.zeros(dim), 0.0)
            continue
        unorm = float(np.linalg.norm(u))
        scale = opt.g_scale if opt.g_scale is not None else abs(g0) if g0 != 0.0 else 1.0
        on_surface = abs(gu) <= opt.tol * scale
        misalign = 0.0 if unorm <= U_TINY else 1.0 - abs(float(last_alpha @ u)) / unorm
        if on_surface and misalign <= opt.stationarity_tol:
            return finish(CONVERGED, f'converged: |g(u*)|/scale = {abs(gu) / scale:.2e} <= tol and 1 - |alpha.u*|/|u*| = {max(misalign, 0.0):.2e} <= stationarity_tol')
        if out.iterations >= opt.max_iterations:
            return finish(MAX_ITER, f'maximum number of iterations ({opt.max_iterations}) reached without convergence (|g|/|g(0)| = {abs(gu) / scale:.2e}, 1 - |alpha.u|/|u| = {misalign:.2e})')
        can_project = opt.projection and opt.method != 'hlrf' and (misalign <= opt.stationarity_tol) and (unorm > U_TINY) and (abs(gu) <= PROJECTION_BELOW * opt.tol * scale) and (float(abs(gu) / gnorm) <= PROJECTION_MAX * max(1.0, unorm))

        def project() -> Generator[np.ndarray, np.ndarray | None, tuple | None]:
            p_u = u - gu / gnorm ** 2 * grad
            spec = None
            if opt.speculative and (not opt.recentre):
                spec, h_spec = _stencil(p_u, False, scheme, opt)
                pv = (yield np.concatenate([p_u[None, :], spec], axis=0))
                if pv is None:
                    spec = None
                    pv = (yield p_u[None, :])
            else:
                pv = (yield p_u[None, :])
            if pv is None:
                return ()
            out.evaluations += len(pv)
            out.calls += 1
            g_p = float(pv[0])
            if not (math.isfinite(g_p) and abs(g_p) < abs(gu)):
                return None
            return (p_u, g_p, None if spec is None else (scheme, h_spec, pv[1:]))
        projected = None
        if can_project and lam_prev < 1.0:
            can_project = False
            projected = (yield from project())
            if projected == ():
                return refused(1)
            if projected is not None:
                u, gu, ahead = projected
                continue
        u_hl = (float(grad @ u) - gu) / gnorm ** 2 * grad
        if opt.beta_max is not None and unorm > opt.beta_max and (float(np.linalg.norm(u_hl)) > opt.beta_max):
            sf = float(ndtr(-opt.beta_max))
            side = '0' if g0 < 0 else '1'
            return finish(BEYOND, f'the design point lies beyond beta_max={opt.beta_max:g} (|u| = {unorm:.3g}, its linearised estimate {float(np.linalg.norm(u_hl)):.3g}): the reliability is {side} to within Phi(-beta_max) = {sf:.1e} under the linearisation of this search (FORM is local: a nearer design point elsewhere is not excluded); not converged')
        if opt.method == 'hlrf':
            u, gu = (u_hl, None)
            continue
        d = u_hl - u
        c = MERIT_GAMMA * max(unorm, float(np.linalg.norm(u_hl))) / gnorm
        m0 = 0.5 * unorm ** 2 + c * abs(gu)
        slope = min(float(u @ d) - c * abs(gu), 0.0)
        accepted = False
        g_before = gu
        trial = 0
        lam = min(1.0, LS_GROWTH * lam_prev)
        dnorm = float(np.linalg.norm(d))
        while trial < MAX_LINE_SEARCH and (not accepted):
            if trial and lam * dnorm <= opt.step_tol * max(1.0, unorm):
                break
            n_try = min(opt.line_search_points, MAX_LINE_SEARCH - trial)
            if opt.speculative and (trial >= 2 or on_surface):
                floor = opt.step_tol * max(1.0, unorm)
                to_floor = math.ceil(math.log(max(lam * dnorm / floor, 1.0)) / math.log(1 / ARMIJO_B)) + 1
                n_try = min(MAX_LINE_SEARCH - trial, SPECULATIVE_TRIALS, max(1, to_floor))
            lams = lam * ARMIJO_B ** np.arange(n_try)
            trial_pts = u + lams[:, None] * d
            spec = None
            if opt.speculative and n_try == 1 and (not opt.recentre) and (not on_surface) and (abs(gu) <= SPECULATE_BELOW * scale):
                spec, h_spec = _stencil(trial_pts[0], False, scheme, opt)
                tv = (yield np.concatenate([trial_pts, spec], axis=0))
                if tv is None:
                    spec = None
                    tv = (yield trial_pts)
            else:
                tv = (yield trial_pts)
            if tv is None:
                return refused(len(trial_pts))
            out.evaluations += len(tv)
            out.calls += 1
            if spec is not None:
                tv, spec_vals = (tv[:1], tv[1:])
            merit = 0.5 * np.sum(trial_pts ** 2, axis=1) + c * np.abs(tv)
            ok = np.isfinite(tv) & (merit <= m0 + ARMIJO_A * lams * slope)
            if np.any(ok):
                j = int(np.argmax(ok))
                u, gu = (trial_pts[j].copy(), float(tv[j]))
                lam_prev = float(lams[j])
                accepted = True
                if spec is not None:
                    ahead = (scheme, h_spec, spec_vals)
            elif n_try == 1 and np.isfinite(merit[0]):
                lo = lams[0]
                curv = merit[0] - m0 - slope * lo
                lam = lo * ARMIJO_B if curv <= 0 else min(max(-slope * lo * lo / (2.0 * curv), 0.1 * lo), ARMIJO_B * lo)
            else:
                lam = float(lams[-1]) * ARMIJO_B
            trial += n_try
            if not accepted and can_project:
                can_project = False
                projected = (yield from project())
                if projected == ():
                    return refused(1)
                if projected is not None:
                    break
        if projected:
            u, gu, ahead = projected
            continue
        tiny = accepted and lam_prev < 1.0 and (lam_prev * dnorm <= opt.step_tol * max(1.0, unorm))
        if (tiny or not accepted) and scheme == 'forward':
            scheme = 'central'
            continue
        if on_surface and (tiny or not accepted):
            return finish(STALLED, f'stalled on the limit state at iteration {out.iterations}: |g|/scale = {abs(g_before) / scale:.2e} <= tol, but 1 - |alpha.u|/|u| = {misalign:.2e} > stationarity_tol and the merit function no longer decreases (g is not smooth or is noisy here at the scale of fd_step, e.g. a kink); beta is that of the last iterate and may be inaccurate; not converged')
        if tiny or not accepted:
            what = f'no sufficient decrease of the merit function after {trial} trial steps' if not accepted else f'the accepted step is shorter than step_tol={opt.step_tol:g} (relative)'
            return finish(LINE_SEARCH, f'line search failed at iteration {out.iterations}: {what}, off the limit state (|g|/scale = {abs(g_before) / scale:.2e} > tol); not converged')

def _beta_of(u: np.ndarray | None, g0: float | None) -> float:
    if u is None or g0 is None or (not math.isfinite(g0)):
        return float('nan')
    return float(np.sign(g0) * np.linalg.norm(u))

def _make_result(best: _Outcome, g0: float | None, opt: _Options, evaluations: int, calls: int, iterations: int, starts: int, n_conv: int, message: str) -> FormResult:
    beta = _beta_of(best.u, g0)
    return FormResult(beta=beta, reliability=float(ndtr(beta)), failure_probability=float(ndtr(-beta)), design_point=None if best.u is None else best.u.copy(), importance_factors=None if best.alpha is None else best.alpha.copy(), evaluations=int(evaluations), iterations=int(iterations), converged=best.status == CONVERGED, message=message, method=opt.method, status=int(best.status), calls=int(calls), g0=float('nan') if g0 is None else float(g0), limit_state_value=float(best.gu), starts=starts, starts_converged=n_conv, history=best.history)

def _run_problem(starts: np.ndarray, opt: _Options) -> Generator[np.ndarray, np.ndarray, FormResult]:
    n_starts, dim = starts.shape
    shared = _Shared()
    s, g0_raw = (1.0, None)
    gens = [_run_start(u0, replace(opt, g_scale=None if opt.g_scale is None else 1.0), shared) for u0 in starts]
    pending: dict[int, np.ndarray] = {i: next(gen) for i, gen in enumerate(gens)}
    outcomes: list[_Outcome | None] = [None] * n_starts
    zero_from_primary = not np.any(starts[0] != 0.0)
    budget = opt.max_evaluations
    used = 0
    calls = 0
    first = True
    while pending:
        extra = 1 if first and (not zero_from_primary) else 0
        taken: list[int] = []
        parts: list[np.ndarray] = []
        size = extra
        for i in sorted(pending):
            req = pending[i]
            while req is not None and budget is not None and (used + size + len(req) > budget):
                try:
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
        vals = (yield np.concatenate(parts, axis=0))
        used += size
        calls += 1
        if first:
            g0 = float(vals[0])
            finite = np.abs(vals[np.isfinite(vals)])
            if opt.g_scale is not None:
                s = opt.g_scale
            elif finite.size and finite.max() > 0.0:
                s = float(finite.max())
            shared.g0, g0_raw = (g0 / s, g0)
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
    iterations = sum((o.iterations for o in done))
    if conv:
        best_i = min(conv, key=lambda i: float(np.linalg.norm(done[i].u)))
    else:
        best_i = 0
    best = done[best_i]
    message = best.message
    if n_starts > 1:
        if conv:
            message += f' (start {best_i} of {n_starts}: smallest |u*| of {len(conv)} converged starts)'
        else:
            message += f' (none of {n_starts} starts converged; primary start reported)'
    if used == 0 and best.status == BUDGET:
        message = f'evaluation budget exhausted before the first call: max_evaluations={budget} is smaller than one gradient stencil; not converged'
    if s != 1.0:
        best.gu = best.gu * s
        best.history = [(u, gu * s) for u, gu in best.history]
    return _make_result(best, g0_raw, opt, used, calls, iterations, n_starts, len(conv), message)

def _starts(u0: np.ndarray, multistart: int, scale: float, seed) -> np.ndarray:
    multistart = count('multistart', multistart, 0)
    if multistart and (not (math.isfinite(_real('multistart_scale', scale)) and scale > 0)):
        raise ValueError(f'multistart_scale must be positive and finite, not {scale!r}')
    if multistart == 0:
        return u0[None, :]
    rng = generator(seed)
    extra = u0 + scale * rng.standard_normal((multistart, u0.size))
    return np.concatenate([u0[None, :], extra], axis=0)

def form_batch(g_batch: GBatch, dims_or_K: int | Sequence[int], dim: int | None=None, *, u0: np.ndarray | None=None, method: str='ihlrf', tol: float=0.0001, stationarity_tol: float=0.0001, max_iterations: int=100, max_evaluations: int | None=None, fd_step: float=0.001, fd_scheme: str='forward', multistart: int=0, multistart_scale: float=1.0, seed=0, line_search_points: int=1, g_scale: float | None=None, step_tol: float=1e-06, recentre: bool=False, beta_max: float | None=None, speculative: bool=False, projection: bool=False) -> list[FormResult]:
    if isinstance(dims_or_K, (int, np.integer, float, bool, np.bool_)):
        K = count('K', dims_or_K, 0)
        if dim is None:
            raise ValueError('form_batch(g_batch, K, dim): dim is required when K is given')
    else:
        dims = [count('dim', d, 1) for d in dims_or_K]
        K = len(dims)
        if K and any((d != dims[0] for d in dims)):
            raise ValueError('all problems of a batch must have the same dim (rows are stacked)')
        if dim is not None and K and (dims[0] != dim):
            raise ValueError('dim disagrees with dims_or_K')
        dim = dims[0] if K else dim or 1
    dim = count('dim', dim, 1)
    opt = _options(method, tol, stationarity_tol, max_iterations, max_evaluations, fd_step, fd_scheme, line_search_points, g_scale, step_tol, recentre, beta_max, speculative, projection)
    if u0 is None:
        U0 = np.zeros((K, dim))
    else:
        U0 = np.asarray(u0, dtype=float)
        if U0.shape == (dim,):
            U0 = np.broadcast_to(U0, (K, dim))
        elif U0.shape != (K, dim):
            raise ValueError(f'u0 must have shape ({dim},) or ({K}, {dim}), not {U0.shape}')
        if not np.all(np.isfinite(U0)):
            raise ValueError('u0 must be finite')
    if isinstance(seed, (str, bytes, bool, np.bool_)):
        check_seed(seed)
    if seed is not None and (not isinstance(seed, (int, np.integer, np.random.SeedSequence, np.random.Generator, np.random.BitGenerator))):
        try:
            seeds = list(seed)
        except TypeError:
            raise ValueError(f'seed must be an int, a numpy SeedSequence or Generator, or a sequence of K={K} of them, got {seed!r}') from None
        if len(seeds) != K:
            raise ValueError(f'seed must be one value or a sequence of K={K} seeds')
    else:
        seeds = [seed] * K
    seeds = [check_seed(v) for v in seeds]
    problems = [_run_problem(_starts(U0[k].copy(), multistart, multistart_scale, seeds[k]), opt) for k in range(K)]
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
    return [r for r in results]

def form(g: Callable[[np.ndarray], np.ndarray], dim: int, **options: Any) -> FormResult:
    check_options(options)

    def g_batch(u: np.ndarray, k_index: np.ndarray) -> np.ndarray:
        return g(u)
    return form_batch(g_batch, 1, dim, **options)[0]
