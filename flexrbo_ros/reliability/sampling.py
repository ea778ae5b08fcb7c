"""Sampling estimates of the failure probability in standard-normal space, vectorised.

- :func:`monte_carlo`: plain random sampling or Latin hypercube sampling (LHS) of
  ``N(0, I)``; the estimate is the failure fraction, the interval the Wilson score
  interval.
- :func:`importance_sampling`: sampling density ``N(center, I)`` (``center`` typically the
  FORM design point), weights ``phi(u) / phi(u - center)``.

``g`` maps an ``(n, dim)`` array to ``(n,)`` values (``g < 0`` is failure) and is called
once per batch of ``batch_size`` points (all at once by default). Results are
reproducible: the same ``seed`` gives the same samples, whatever ``batch_size``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.stats import norm

from flexrbo_ros.reliability.result import SamplingResult

__all__ = ["monte_carlo", "importance_sampling", "wilson_interval"]

#: two-sided 95 % standard-normal quantile
Z95 = float(norm.ppf(0.975))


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


def _evaluate(g: Callable, u: np.ndarray) -> np.ndarray:
    vals = np.asarray(g(u), dtype=float).reshape(-1)
    if vals.shape != (len(u),):
        raise ValueError(f"limit state returned {vals.size} values for {len(u)} points")
    return vals


def _batches(samples: int, batch_size: int | None) -> list[tuple[int, int]]:
    if batch_size is None or batch_size >= samples:
        return [(0, samples)]
    if batch_size < 1:
        raise ValueError("batch_size must be >= 1")
    return [(a, min(a + batch_size, samples)) for a in range(0, samples, batch_size)]


def _lhs_normal(rng: np.random.Generator, samples: int, dim: int) -> np.ndarray:
    """LHS of N(0, I): one point in each of ``samples`` equiprobable strata per dimension,
    strata randomly paired across dimensions, uniform within the stratum."""
    perm = np.argsort(rng.random((dim, samples)), axis=1).T  # (samples, dim) independent permutations
    uni = (perm + rng.random((samples, dim))) / samples
    tiny = np.finfo(float).tiny
    return norm.ppf(np.clip(uni, tiny, 1.0 - np.finfo(float).epsneg))


def _sampling_result(*, pf: float, se: float, ci: tuple[float, float], ci_method: str,
                     design_point, n: int, failures: int, calls: int, nonfinite: int,
                     method: str, seed, message: str) -> SamplingResult:
    pf = min(max(pf, 0.0), 1.0)
    ok = nonfinite == 0
    if not ok:
        message = (f"limit state returned {nonfinite} non-finite value(s); they were counted "
                   f"as failures (conservative). " + message)
    return SamplingResult(
        beta=float(norm.isf(pf)),
        reliability=1.0 - pf,
        failure_probability=pf,
        design_point=design_point,
        importance_factors=None,
        evaluations=int(n),
        iterations=int(calls),
        converged=ok,
        message=message,
        method=method,
        std_error=float(se),
        ci95=(float(ci[0]), float(ci[1])),
        reliability_ci95=(1.0 - float(ci[1]), 1.0 - float(ci[0])),
        samples=int(n),
        failures=int(failures),
        ci_method=ci_method,
        status=0 if ok else 3,
        seed=_seed_field(seed),
    )


class _MostProbable:
    """Tracks the failed sample nearest the origin across batches."""

    def __init__(self) -> None:
        self.r2 = math.inf
        self.u: np.ndarray | None = None

    def update(self, u: np.ndarray, failed: np.ndarray) -> None:
        if not np.any(failed):
            return
        uf = u[failed]
        r2 = np.einsum("ij,ij->i", uf, uf)
        j = int(np.argmin(r2))
        if r2[j] < self.r2:
            self.r2, self.u = float(r2[j]), uf[j].copy()


def monte_carlo(g: Callable[[np.ndarray], np.ndarray], dim: int, samples: int, *,
                seed=None, sampling: str = "lhs", batch_size: int | None = None) -> SamplingResult:
    """Monte Carlo estimate of ``P_f = P[g(U) < 0]``, ``U ~ N(0, I_dim)``.

    Parameters
    ----------
    sampling
        ``"lhs"`` (default): Latin hypercube in standard-normal space (stratified
        uniforms per dimension, independent random permutations, ``norm.ppf``);
        ``"random"``: plain independent ``N(0, I)`` samples.
    seed
        Seed of ``numpy.random.default_rng``; the same seed gives identical results.
    batch_size
        Points per call of ``g`` (default: all samples in one call).

    Notes
    -----
    ``std_error = sqrt(p (1 - p) / n)`` and ``ci95`` is the Wilson score interval
    (``ci_method="wilson"``). For LHS these are the plain-MC formulas: LHS never has a
    larger variance than plain MC with one sample fewer (Owen 1997) and has a much smaller
    one for monotone limit states, so they are conservative for LHS.
    """
    if sampling not in ("lhs", "random"):
        raise ValueError(f"sampling must be 'lhs' or 'random', not {sampling!r}")
    dim, samples = int(dim), int(samples)
    if dim < 1 or samples < 1:
        raise ValueError("dim and samples must be >= 1")
    rng = np.random.default_rng(seed)
    batches = _batches(samples, batch_size)
    all_u = _lhs_normal(rng, samples, dim) if sampling == "lhs" else None
    failures = 0
    nonfinite = 0
    mpp = _MostProbable()
    for a, b in batches:
        # plain MC draws batch by batch: the stream, hence the samples, do not depend on batch_size
        u = all_u[a:b] if all_u is not None else rng.standard_normal((b - a, dim))
        vals = _evaluate(g, u)
        bad = ~np.isfinite(vals)
        failed = bad | (vals < 0.0)
        nonfinite += int(np.count_nonzero(bad))
        failures += int(np.count_nonzero(failed))
        mpp.update(u, failed)
    pf = failures / samples
    se = math.sqrt(pf * (1.0 - pf) / samples)
    ci = wilson_interval(failures, samples)
    method = "lhs" if sampling == "lhs" else "mcs"
    return _sampling_result(
        pf=pf, se=se, ci=ci, ci_method="wilson", design_point=mpp.u, n=samples,
        failures=failures, calls=len(batches), nonfinite=nonfinite, method=method, seed=seed,
        message=f"{method}: {failures} failures in {samples} samples",
    )


def importance_sampling(g: Callable[[np.ndarray], np.ndarray], dim: int, center, samples: int,
                        *, seed=None, batch_size: int | None = None) -> SamplingResult:
    """Importance-sampling estimate of ``P_f`` with sampling density ``N(center, I)``.

    ``P_f ~ mean(1[g(v) < 0] w(v))`` with ``w(v) = phi(v) / phi(v - center)
    = exp(|center|^2 / 2 - v.center)``. ``std_error`` is the sample standard deviation of
    the weighted indicators over ``sqrt(n)``; ``ci95`` is the normal approximation
    ``P_f +- 1.96 std_error`` clipped to ``[0, 1]`` (``ci_method="normal"``). With
    ``center`` at the FORM design point a few hundred samples usually give a coefficient of
    variation of a few percent even for ``P_f ~ 1e-5``.
    """
    dim, samples = int(dim), int(samples)
    if dim < 1 or samples < 2:
        raise ValueError("dim must be >= 1 and samples >= 2")
    c = np.asarray(center, dtype=float).reshape(-1)
    if c.shape != (dim,):
        raise ValueError(f"center must have shape ({dim},), not {c.shape}")
    rng = np.random.default_rng(seed)
    half_c2 = 0.5 * float(c @ c)
    batches = _batches(samples, batch_size)
    count = 0
    mean = 0.0
    m2 = 0.0  # sum of squared deviations (Chan et al. merge of batch statistics)
    failures = 0
    nonfinite = 0
    mpp = _MostProbable()
    for a, b in batches:
        v = c + rng.standard_normal((b - a, dim))
        vals = _evaluate(g, v)
        bad = ~np.isfinite(vals)
        failed = bad | (vals < 0.0)
        nonfinite += int(np.count_nonzero(bad))
        failures += int(np.count_nonzero(failed))
        mpp.update(v, failed)
        terms = np.where(failed, np.exp(half_c2 - v @ c), 0.0)
        nb = len(terms)
        mb = float(terms.mean())
        m2b = float(np.sum((terms - mb) ** 2))
        delta = mb - mean
        tot = count + nb
        mean += delta * nb / tot
        m2 += m2b + delta * delta * count * nb / tot
        count = tot
    pf = mean
    se = math.sqrt(m2 / (count - 1) / count)
    ci = (max(0.0, pf - Z95 * se), min(1.0, pf + Z95 * se))
    cov = se / pf if pf > 0 else math.inf
    return _sampling_result(
        pf=pf, se=se, ci=ci, ci_method="normal", design_point=mpp.u, n=samples,
        failures=failures, calls=len(batches), nonfinite=nonfinite, method="is", seed=seed,
        message=f"is: {failures} failures in {samples} samples, coefficient of variation {cov:.3g}",
    )
