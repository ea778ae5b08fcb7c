"""Sampling estimates of the failure probability in standard-normal space, vectorised.

- :func:`monte_carlo`: plain random sampling or Latin hypercube sampling (LHS, the
  paper's MCS) of ``N(0, I)``; the estimate is the failure fraction, the interval the
  Wilson score interval.
- :func:`importance_sampling`: sampling density ``N(center, I)`` (``center`` typically the
  FORM design point), weights ``phi(u) / phi(u - center)``.
- :func:`monte_carlo_batch`, :func:`importance_sampling_batch`: the same for K limit
  states at once (e.g. K designs of the manipulator); the points of all K problems are
  stacked into a few large calls ``g_batch(u, k_index)``, as in
  :func:`flexrbo_ros.reliability.form_batch`.

``g`` maps an ``(n, dim)`` array to ``(n,)`` values (``g < 0`` is failure). Every draw
comes from ``numpy.random.default_rng(seed)``; the same seed gives the same samples,
whatever ``batch_size``. In the batch functions one seed gives every problem the same
samples (common random numbers: problem k gets exactly the result of the single-problem
call with that seed, and differences between designs are not blurred by sampling noise);
a sequence of K seeds gives independent samples per problem.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy.stats import norm

from flexrbo_ros.reliability.checks import GBatch, count, limit_state_values, problem_points, problem_seeds
from flexrbo_ros.reliability.result import SamplingResult
from flexrbo_ros.reliability.status import SamplingStatus, sampling_message, sampling_phrase
from flexrbo_ros.options import check_choice
from flexrbo_ros.seeding import generator

__all__ = [
    "monte_carlo",
    "monte_carlo_batch",
    "importance_sampling",
    "importance_sampling_batch",
    "wilson_interval",
]

#: two-sided 95 % standard-normal quantile
Z95 = float(norm.ppf(0.975))
#: default maximum number of rows per call of the limit state in the batch functions
DEFAULT_BATCH_ROWS = 1 << 18
#: how the standard-normal samples are drawn: Latin hypercube or plain random
SAMPLINGS = ("lhs", "random")
#: default largest coefficient of variation of a converged estimate (OpenTURNS' default
#: MaximumCoefficientOfVariation of its simulation algorithms is the same 0.1)
DEFAULT_MAX_COV = 0.1
#: importance sampling: fewest samples in the estimated domain whose sample variance is
#: trusted (with 2 or 3 hits, equal weights gave a CoV of 7e-6 and an interval that
#: missed the truth: over 300 seeds, 94 % of such "converged" estimates missed)
IS_MIN_HITS = 30


def wilson_interval(failures: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion ``failures / n``.

    Unlike the Wald interval it stays inside ``[0, 1]``, is not degenerate at zero
    failures and has close to nominal coverage for small ``n p``.
    """
    if n <= 0:
        return (0.0, 1.0)
    p = failures / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    lo = 0.0 if failures == 0 else max(0.0, centre - half)
    hi = 1.0 if failures == n else min(1.0, centre + half)
    return (lo, hi)


def _seed_field(seed) -> int | None:
    return int(seed) if isinstance(seed, (int, np.integer)) else None


def _draws(make: Callable[[object], np.ndarray], seeds: list, shared: bool) -> Callable[[int], np.ndarray]:
    """``draws(k)``: problem k's standard-normal draws ``make(seed_k)``; with one shared
    seed, the first problem's draws serve every problem (common random numbers)."""
    cache: list[np.ndarray] = []

    def draws(k: int) -> np.ndarray:
        if cache:
            return cache[0]
        z = make(seeds[k])
        if shared:
            cache.append(z)
        return z

    return draws


def _lhs_normal(rng: np.random.Generator, samples: int, dim: int) -> np.ndarray:
    """LHS of N(0, I): one point in each of ``samples`` equiprobable strata per dimension,
    strata randomly paired across dimensions, uniform within the stratum."""
    perm = np.argsort(rng.random((dim, samples)), axis=1).T  # (samples, dim) independent permutations
    uni = (perm + rng.random((samples, dim))) / samples
    tiny = np.finfo(float).tiny
    return norm.ppf(np.clip(uni, tiny, 1.0 - np.finfo(float).epsneg))


def _check_max_cov(max_cov) -> float:
    if isinstance(max_cov, bool) or not isinstance(max_cov, (int, float, np.integer, np.floating)) \
            or not max_cov > 0:
        raise ValueError(f"max_cov must be a number > 0 (inf: no accuracy required), got {max_cov!r}")
    return float(max_cov)


def _verdict(*, method: str, failures: int, samples: int, finding: str, nonfinite: int, informative: bool,
             few: str, cov: float, max_cov: float) -> tuple[SamplingStatus, str]:
    """Status and message (from the sampling message table) of an estimate described by
    ``finding``: not informative (no sample in the estimated domain), ``few`` (why its
    variance rests on too few samples) or a coefficient of variation above ``max_cov``
    mean not converged; non-finite values of g come first."""
    estimate = sampling_phrase("estimate", method=method, failures=failures, samples=samples, finding=finding)
    if not informative:
        status = SamplingStatus.NOT_INFORMATIVE
        message = sampling_message(status, estimate=estimate, reason="")
    elif few or not cov <= max_cov:
        status = SamplingStatus.COV_ABOVE_MAX
        message = sampling_message(status, estimate=estimate, reason=few or sampling_phrase("above", max_cov=max_cov),
                                   remedy="" if few or method == "is" else sampling_phrase("or is"))
    else:
        status, message = SamplingStatus.CONVERGED, sampling_message(SamplingStatus.CONVERGED, estimate=estimate)
    if nonfinite:
        return SamplingStatus.NON_FINITE, sampling_message(SamplingStatus.NON_FINITE, nonfinite=nonfinite,
                                                           estimate=message)
    return status, message


def _sampling_result(*, pf: float, se: float, ci: tuple[float, float], ci_method: str, design_point, n: int,
                     failures: int, calls: int, method: str, seed, status: SamplingStatus, message: str,
                     cov: float, max_cov: float, ps: float | None = None,
                     ps_ci: tuple[float, float] | None = None) -> SamplingResult:
    """``ps``/``ps_ci``: the safe probability and its interval when they were estimated
    directly (importance sampling of the safe domain): then ``reliability`` and ``beta``
    come from them, not from ``1 - pf`` (which loses a small ``ps`` to rounding)."""
    pf = min(max(pf, 0.0), 1.0)
    if ps is None:
        rel, beta, rel_ci = 1.0 - pf, float(norm.isf(pf)), (1.0 - float(ci[1]), 1.0 - float(ci[0]))
    else:
        rel, beta, rel_ci = float(ps), float(norm.ppf(ps)), (float(ps_ci[0]), float(ps_ci[1]))
    return SamplingResult(
        beta=beta, reliability=rel, failure_probability=pf, design_point=design_point, importance_factors=None,
        evaluations=int(n), iterations=int(calls), converged=status == SamplingStatus.CONVERGED, message=message,
        method=method, std_error=float(se), ci95=(float(ci[0]), float(ci[1])), reliability_ci95=rel_ci,
        samples=int(n), failures=int(failures), ci_method=ci_method, coefficient_of_variation=float(cov),
        max_cov=float(max_cov), status=status, seed=_seed_field(seed),
    )


def _most_probable(u: np.ndarray, failed: np.ndarray) -> np.ndarray | None:
    """The sample nearest the origin on the far side of the limit state: the failed one if
    the sample nearest the origin is safe (the usual case), else the safe one (the mean
    point fails); None if there is no such sample. An estimate of the FORM design point."""
    r2 = np.einsum("ij,ij->i", u, u)
    far = ~failed if failed[int(np.argmin(r2))] else failed
    if not np.any(far):
        return None
    idx = np.flatnonzero(far)
    return u[idx[int(np.argmin(r2[idx]))]].copy()


def _check_batch_size(batch_size: int | None) -> int | None:
    if batch_size is None:
        return None
    if int(batch_size) < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    return int(batch_size)


def _evaluate_stacked(g_batch: GBatch, K: int, samples: int, draw: Callable[[int], np.ndarray],
                      finish: Callable[[int, np.ndarray, np.ndarray, int], SamplingResult],
                      batch_rows: int) -> list[SamplingResult]:
    """Evaluate ``samples`` points of each of K problems, stacked problem after problem
    into calls of at most ``batch_rows`` rows. ``draw(k)`` gives problem k's points
    (called once, when the problem's first row is reached); ``finish(k, u, vals, calls)``
    makes its result as soon as its last row has been evaluated (then its points are
    released, so at most the problems of one call are held in memory)."""
    results: list[SamplingResult | None] = [None] * K
    total = K * samples
    points: dict[int, np.ndarray] = {}
    values: dict[int, np.ndarray] = {}
    calls = [0] * K
    for a in range(0, total, batch_rows):
        b = min(a + batch_rows, total)
        pieces: list[tuple[int, int, int]] = []  # (k, i0, i1)
        r = a
        while r < b:
            k, i0 = divmod(r, samples)
            i1 = min(samples, i0 + (b - r))
            pieces.append((k, i0, i1))
            r += i1 - i0
        for k, _, _ in pieces:
            if k not in points:
                u = np.asarray(draw(k), dtype=float)
                assert u.shape[0] == samples
                points[k], values[k] = u, np.empty(samples)
        u = np.concatenate([points[k][i0:i1] for k, i0, i1 in pieces], axis=0)
        k_index = np.concatenate([np.full(i1 - i0, k, dtype=int) for k, i0, i1 in pieces])
        vals = limit_state_values(g_batch(u, k_index), len(u))
        off = 0
        for k, i0, i1 in pieces:
            values[k][i0:i1] = vals[off:off + i1 - i0]
            off += i1 - i0
            calls[k] += 1
            if i1 == samples:
                results[k] = finish(k, points.pop(k), values.pop(k), calls[k])
    return results  # type: ignore[return-value]


def _check_dims(K: int, dim: int, samples: int, min_samples: int = 1) -> tuple[int, int, int]:
    return count("the number of problems K", K, 0), count("dim", dim, 1), count("samples", samples, min_samples)


# --------------------------------------------------------------------------- Monte Carlo
def monte_carlo_batch(g_batch: GBatch, K: int, dim: int, samples: int, *, seed=0,
                      sampling: str = "lhs", batch_size: int | None = None,
                      max_cov: float = DEFAULT_MAX_COV) -> list[SamplingResult]:
    """:func:`monte_carlo` for K limit states ``g_batch(u, k_index)`` at once.

    The ``K * samples`` points are stacked problem after problem (rows of a problem
    contiguous, k increasing) into calls of at most ``batch_size`` rows (default
    ``min(K * samples, 2**18)``). ``seed``: one value (the same samples for every problem,
    so result k equals ``monte_carlo(g_k, dim, samples, seed=seed)``) or K values.
    """
    check_choice("sampling", sampling, SAMPLINGS)
    K, dim, samples = _check_dims(K, dim, samples)
    max_cov = _check_max_cov(max_cov)
    batch_rows = _check_batch_size(batch_size) or min(max(K * samples, 1), DEFAULT_BATCH_ROWS)
    seeds, shared = problem_seeds(seed, K)
    method = "lhs" if sampling == "lhs" else "mcs"

    def make(s) -> np.ndarray:
        rng = generator(s)
        return _lhs_normal(rng, samples, dim) if sampling == "lhs" else rng.standard_normal((samples, dim))

    def finish(k: int, u: np.ndarray, vals: np.ndarray, calls: int) -> SamplingResult:
        return _monte_carlo_result(u, vals, method, seeds[k], calls, max_cov)

    return _evaluate_stacked(g_batch, K, samples, _draws(make, seeds, shared), finish, batch_rows)


def _failed(vals: np.ndarray) -> tuple[np.ndarray, int, int]:
    """Which samples fail (``g < 0``; a non-finite value counts as a failure), how many
    fail, and how many of the values are non-finite."""
    bad = ~np.isfinite(vals)
    failed = bad | (vals < 0.0)
    return failed, int(np.count_nonzero(failed)), int(np.count_nonzero(bad))


def _monte_carlo_result(u: np.ndarray, vals: np.ndarray, method: str, seed, calls: int,
                        max_cov: float) -> SamplingResult:
    """The failure fraction of the samples ``u`` (values ``vals``; a non-finite value
    counts as a failure), its Wilson interval and coefficient of variation."""
    samples = len(vals)
    failed, failures, nonfinite = _failed(vals)
    pf = failures / samples
    se = math.sqrt(pf * (1.0 - pf) / samples)
    rarer = min(failures, samples - failures)
    cov = se / (rarer / samples) if rarer else math.inf  # of the rarer of P_f and R
    finding = (sampling_phrase("cov", cov=cov) if rarer else
               sampling_phrase("no rarer", side="failed" if failures == 0 else "safe"))
    status, message = _verdict(method=method, failures=failures, samples=samples, finding=finding,
                               nonfinite=nonfinite, informative=True, few="", cov=cov,
                               max_cov=max_cov)
    return _sampling_result(pf=pf, se=se, ci=wilson_interval(failures, samples), ci_method="wilson",
                            design_point=_most_probable(u, failed), n=samples, failures=failures, calls=calls,
                            method=method, seed=seed, status=status, message=message, cov=cov, max_cov=max_cov)


def monte_carlo(g: Callable[[np.ndarray], np.ndarray], dim: int, samples: int, *,
                seed=0, sampling: str = "lhs", batch_size: int | None = None,
                max_cov: float = DEFAULT_MAX_COV) -> SamplingResult:
    """Monte Carlo estimate of ``P_f = P[g(U) < 0]``, ``U ~ N(0, I_dim)``: the failure
    probability integral of paper Eq. 26 by sampling, with Latin hypercube sampling as in
    the paper's MCS (Sect. 2.3) by default.

    Parameters
    ----------
    sampling
        ``"lhs"`` (default, the paper's MCS): Latin hypercube in standard-normal space
        (stratified uniforms per dimension, independent random permutations,
        ``norm.ppf``); ``"random"``: plain independent ``N(0, I)`` samples.
    seed
        Seed of ``numpy.random.default_rng`` (default 0); the same seed gives identical
        results.
    batch_size
        Points per call of ``g`` (default: all samples in one call).
    max_cov
        Largest coefficient of variation of a converged estimate (default 0.1): the
        result is not converged (``status`` 5) when that of the rarer of ``P_f`` and
        ``R`` is larger, e.g. with fewer than about 100 failures (or safe samples); with
        none it is infinite. ``math.inf`` accepts any estimate.

    Notes
    -----
    ``std_error = sqrt(p (1 - p) / n)``, ``coefficient_of_variation = std_error /
    min(p, 1 - p)`` and ``ci95`` is the Wilson score interval (``ci_method="wilson"``).
    For LHS these are the plain-MC formulas: LHS never has a larger variance than plain MC
    with one sample fewer (Owen 1997) and has a much smaller one for monotone limit
    states, so they are conservative for LHS.
    """
    batch_size = _check_batch_size(batch_size) or max(int(samples), 1)
    return monte_carlo_batch(lambda u, k: g(u), 1, dim, samples, seed=seed, sampling=sampling,
                             batch_size=batch_size, max_cov=max_cov)[0]


# --------------------------------------------------------------------- importance sampling
def importance_sampling_batch(g_batch: GBatch, K: int, dim: int, centers, samples: int, *,
                              seed=0, batch_size: int | None = None,
                              target: str | Sequence[str] = "failure",
                              max_cov: float = DEFAULT_MAX_COV) -> list[SamplingResult]:
    """:func:`importance_sampling` for K limit states at once; ``centers`` is ``(K, dim)``
    (or ``(dim,)`` for all), ``target`` one value or K values. Stacking and seeds as in
    :func:`monte_carlo_batch` (one seed: the same standard-normal draws shifted to each
    problem's centre)."""
    K, dim, samples = _check_dims(K, dim, samples, min_samples=2)
    max_cov = _check_max_cov(max_cov)
    C = problem_points("centers", centers, K, dim)
    targets = [target] * K if isinstance(target, str) else list(target)
    if len(targets) != K or any(t not in ("failure", "safe") for t in targets):
        raise ValueError("target must be 'failure' or 'safe' (one value or one per problem)")
    batch_rows = _check_batch_size(batch_size) or min(max(K * samples, 1), DEFAULT_BATCH_ROWS)
    seeds, shared = problem_seeds(seed, K)
    draws = _draws(lambda s: generator(s).standard_normal((samples, dim)), seeds, shared)

    def finish(k: int, v: np.ndarray, vals: np.ndarray, calls: int) -> SamplingResult:
        return _importance_result(v, vals, C[k], targets[k], seeds[k], calls, max_cov)

    return _evaluate_stacked(g_batch, K, samples, lambda k: C[k] + draws(k), finish, batch_rows)


def _weighted_probability(log_w: np.ndarray, counted: np.ndarray, hits: int) -> tuple[float, float, float]:
    """``(p, std_error, cov)`` of the mean of ``1[counted] w`` with ``w = exp(log_w)``,
    the weights taken relative to the largest one, so that their spread does not
    underflow where the estimate itself does not (|center| of about 20 to 38: w^2 < 1e-308)."""
    samples = len(log_w)
    top = float(np.max(log_w[counted])) if hits else 0.0
    scaled = np.where(counted, np.exp(log_w - top), 0.0)
    mean_s, std_s = float(scaled.mean()), float(scaled.std(ddof=1))
    with np.errstate(over="ignore", under="ignore", divide="ignore"):
        p = float(np.exp(np.log(mean_s) + top)) if mean_s > 0 else 0.0
        se = float(np.exp(np.log(std_s) + top)) / math.sqrt(samples) if std_s > 0 else 0.0
    cov = std_s / (mean_s * math.sqrt(samples)) if p > 0 else math.inf
    return p, se, cov


def _importance_result(v: np.ndarray, vals: np.ndarray, c: np.ndarray, target: str, seed, calls: int,
                       max_cov: float) -> SamplingResult:
    """The weighted estimate of the ``target`` domain's probability from the samples
    ``v`` around the centre ``c`` (a non-finite value counts as a failure), its normal
    interval and coefficient of variation."""
    samples = len(vals)
    failed, failures, nonfinite = _failed(vals)
    counted = failed if target == "failure" else ~failed
    log_w = 0.5 * float(c @ c) - v @ c
    hits = int(np.count_nonzero(counted))
    p, se, cov = _weighted_probability(log_w, counted, hits)
    # no sample in the domain, or all their weights underflow: the estimate 0 says nothing,
    # nor does a zero-width interval
    lo, hi = (max(0.0, p - Z95 * se), min(1.0, p + Z95 * se)) if hits and p > 0.0 else (math.nan, math.nan)
    if target == "failure":
        pf, ci, ps, ps_ci = p, (lo, hi), None, None
    else:
        pf, ci, ps, ps_ci = 1.0 - p, (1.0 - hi, 1.0 - lo), p, (lo, hi)
    if not hits:
        finding = sampling_phrase("no hit", target=target, p=p)
    elif p == 0.0:  # |center| so large that every weight underflows
        finding = sampling_phrase("underflow", hits=hits, target=target, log_w=float(np.max(log_w[counted])))
    else:
        finding = sampling_phrase("is cov", target=target, cov=cov)
    few = "" if hits >= IS_MIN_HITS else sampling_phrase("few", hits=hits, target=target, min_hits=IS_MIN_HITS)
    status, message = _verdict(method="is", failures=failures, samples=samples, finding=finding,
                               nonfinite=nonfinite, informative=hits > 0 and p > 0.0, few=few,
                               cov=cov, max_cov=max_cov)
    return _sampling_result(pf=pf, se=se, ci=ci, ci_method="normal", design_point=_most_probable(v, failed),
                            n=samples, failures=failures, calls=calls, method="is", seed=seed, status=status,
                            message=message, cov=cov, max_cov=max_cov, ps=ps, ps_ci=ps_ci)


def importance_sampling(g: Callable[[np.ndarray], np.ndarray], dim: int, center, samples: int,
                        *, seed=0, batch_size: int | None = None,
                        target: str = "failure", max_cov: float = DEFAULT_MAX_COV) -> SamplingResult:
    """Importance-sampling estimate of ``P_f`` (paper Eq. 26) with sampling density
    ``N(center, I)``, usually centred at FORM's design point (Eq. 27).

    ``P_f ~ mean(1[g(v) < 0] w(v))`` with ``w(v) = phi(v) / phi(v - center)
    = exp(|center|^2 / 2 - v.center)``. ``std_error`` is the sample standard deviation of
    the weighted indicators over ``sqrt(n)``; ``ci95`` is the normal approximation
    ``P_f +- 1.96 std_error`` clipped to ``[0, 1]`` (``ci_method="normal"``). With
    ``center`` at the exact design point of a linear limit state with ``P_f = 1e-5``, the
    coefficient of variation is about 0.16 with 200 samples, 0.10 with 500 and 0.05 with
    2,000 (median over 20 seeds): plain Monte Carlo would need about 4e7 samples for 0.05.

    ``target="safe"`` estimates the safe probability ``P_s`` the same way and reports
    ``P_f = 1 - P_s``: use it when the mean point fails (``beta < 0``, ``P_f > 1/2``),
    where the failure indicator weighted around the design point has a huge variance.

    ``coefficient_of_variation`` is ``std_error`` over the estimated probability; above
    ``max_cov`` (default 0.1), or with fewer than ``IS_MIN_HITS`` (30) samples in the
    estimated domain (whose sample variance is then no guide), the result is not
    converged (``status`` 5).
    """
    c = np.asarray(center, dtype=float).reshape(-1)
    if c.shape != (int(dim),):
        raise ValueError(f"center must have shape ({int(dim)},), not {c.shape}")
    batch_size = _check_batch_size(batch_size) or max(int(samples), 1)
    return importance_sampling_batch(lambda u, k: g(u), 1, dim, c[None, :], samples, seed=seed,
                                     batch_size=batch_size, target=target, max_cov=max_cov)[0]
