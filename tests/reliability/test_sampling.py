"""Monte Carlo, LHS and importance sampling against exact failure probabilities.

Truth: for the linear limit state ``g = beta - a.u / |a|`` with ``U ~ N(0, I)``,
``a.U / |a| ~ N(0, 1)``, so ``P_f = Phi(-beta)`` exactly, whatever the dimension.
Coverage is checked by repeating an estimate with many seeds (one batched call: each
replication is one "problem" of the batch API with its own seed) and counting how often
the stated 95 % interval contains the exact value.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.stats import binom, norm

from flexrbo_ros.reliability import (
    form,
    importance_sampling,
    importance_sampling_batch,
    monte_carlo,
    monte_carlo_batch,
    wilson_interval,
)

A = np.array([1.0, -2.0, 2.0])  # |A| = 3


def linear(beta):
    return lambda u: beta - u @ A / 3.0


def linear_batch(betas):
    betas = np.asarray(betas, dtype=float)
    return lambda u, k: betas[k] - u @ A / 3.0


def _coverage_bounds(reps: int, level: float = 0.95, alpha: float = 1e-3) -> tuple[float, float]:
    """Acceptance band for the observed coverage of `reps` independent intervals of
    nominal `level`: the central 1 - alpha range of Binomial(reps, level) / reps."""
    return binom.ppf(alpha / 2, reps, level) / reps, binom.ppf(1 - alpha / 2, reps, level) / reps


# ------------------------------------------------------------------------ Monte Carlo
@pytest.mark.parametrize("sampling", ["random", "lhs"])
def test_monte_carlo_estimates_the_exact_probability(sampling):
    beta = 1.5
    r = monte_carlo(linear(beta), 3, 20000, seed=3, sampling=sampling)
    exact = norm.sf(beta)
    assert r.converged and r.method == ("lhs" if sampling == "lhs" else "mcs")
    assert abs(r.failure_probability - exact) <= 4 * r.std_error
    assert r.ci95[0] <= exact <= r.ci95[1]
    assert r.reliability == pytest.approx(1 - r.failure_probability)
    assert r.reliability_ci95 == pytest.approx((1 - r.ci95[1], 1 - r.ci95[0]))
    assert r.evaluations == r.samples == 20000 and r.failures == round(r.failure_probability * 20000)
    assert r.beta == pytest.approx(norm.isf(r.failure_probability))
    # the most probable failed sample is a failed sample, no nearer than the exact beta
    assert linear(beta)(r.design_point[None, :])[0] < 0
    assert np.linalg.norm(r.design_point) >= beta


def test_wald_free_interval_with_no_failures():
    r = monte_carlo(linear(10.0), 3, 500, seed=0, sampling="random")
    assert r.failures == 0 and r.failure_probability == 0.0
    assert r.ci95[0] == 0.0 and 0.0 < r.ci95[1] < 0.01  # Wilson: about 3.8 / n
    assert r.design_point is None and math.isinf(r.beta)
    json.dumps(r.to_dict(), allow_nan=False)  # infinite beta becomes null


@pytest.mark.parametrize("failures, converged", [(100, True), (80, False), (900, True), (920, False)])
def test_converged_means_a_coefficient_of_variation_of_at_most_max_cov(failures, converged):
    """One-dimensional LHS puts exactly one sample in each of n equiprobable strata, so
    with the limit state on a stratum boundary exactly ``failures`` samples fail. The
    coefficient of variation of the rarer estimate is then exactly
    ``sqrt((1 - p) / (n p))`` with p the rarer share: 0.0949 at 100 of 1000 (converged at
    the default 0.1), 0.107 at 80 (not); 900 and 920 failures are the same with R rarer."""
    n = 1000
    c = norm.isf(failures / n)
    r = monte_carlo(lambda u: c - u[:, 0], 1, n, seed=5, sampling="lhs")
    assert r.failures == failures
    p = min(failures, n - failures) / n
    assert r.coefficient_of_variation == pytest.approx(math.sqrt((1 - p) / (n * p)), rel=1e-12)
    assert r.converged is converged and r.status == (0 if converged else 5)
    assert r.max_cov == 0.1
    if not converged:
        assert "coefficient of variation" in r.message and "not converged" in r.message
    # a looser requirement accepts it
    assert monte_carlo(lambda u: c - u[:, 0], 1, n, seed=5, sampling="lhs", max_cov=0.2).converged


def test_an_estimate_without_rare_samples_is_not_converged():
    """No failure in 15,000 samples (P_f = Phi(-10)), or no safe sample (its mirror), or 2
    samples: the estimate carries no accuracy (infinite or large coefficient of
    variation), so it is not converged; max_cov=inf accepts any estimate."""
    for beta in (10.0, -10.0):
        r = monte_carlo(linear(beta), 3, 15000, seed=0)
        assert r.failures == (0 if beta > 0 else 15000)
        assert math.isinf(r.coefficient_of_variation) and not r.converged and r.status == 5
        assert ("no failed sample" if beta > 0 else "no safe sample") in r.message
        json.dumps(r.to_dict(), allow_nan=False)  # the infinite CoV is null in JSON
        assert monte_carlo(linear(beta), 3, 15000, seed=0, max_cov=math.inf).converged
    for seed in range(5):
        assert not monte_carlo(linear(0.0), 3, 2, seed=seed).converged


def test_plain_mc_wilson_interval_covers_at_its_stated_rate():
    # 2000 replications of n = 200 samples, P_f = Phi(-1.2) = 0.115
    reps, n, beta = 2000, 200, 1.2
    res = monte_carlo_batch(linear_batch(np.full(reps, beta)), reps, 3, n,
                            seed=list(range(reps)), sampling="random")
    exact = norm.sf(beta)
    cover = np.mean([r.ci95[0] <= exact <= r.ci95[1] for r in res])
    lo, hi = _coverage_bounds(reps)
    # the Wilson interval's actual coverage at n p = 23 is within a percent of 95 %
    assert lo - 0.01 <= cover <= hi + 0.01, cover
    # and the standard error is the spread of the estimates
    est = np.array([r.failure_probability for r in res])
    assert est.std() == pytest.approx(math.sqrt(exact * (1 - exact) / n), rel=0.05)
    assert est.mean() == pytest.approx(exact, abs=4 * est.std() / math.sqrt(reps))


def test_lhs_intervals_are_conservative_and_lhs_has_less_variance():
    reps, n, beta = 1000, 200, 1.2
    gb = linear_batch(np.full(reps, beta))
    lhs = monte_carlo_batch(gb, reps, 3, n, seed=list(range(reps)), sampling="lhs")
    mc = monte_carlo_batch(gb, reps, 3, n, seed=list(range(reps)), sampling="random")
    exact = norm.sf(beta)
    cover = np.mean([r.ci95[0] <= exact <= r.ci95[1] for r in lhs])
    assert cover >= _coverage_bounds(reps)[0]  # at least the stated rate
    var_lhs = np.var([r.failure_probability for r in lhs])
    var_mc = np.var([r.failure_probability for r in mc])
    assert var_lhs < 0.8 * var_mc  # a monotone limit state: LHS stratification pays


def test_wilson_interval_known_values():
    # Wilson (1927) score interval, e.g. 0 of 10: (0, z^2 / (n + z^2)) = (0, 0.2775)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 1.959964**2 / (10 + 1.959964**2)), abs=1e-6)
    assert wilson_interval(10, 10)[1] == 1.0
    lo, hi = wilson_interval(50, 100)
    assert lo == pytest.approx(1 - hi) and lo == pytest.approx(0.40383, abs=1e-5)


# ------------------------------------------------------------------ batching and seeds
@pytest.mark.parametrize("sampling", ["random", "lhs"])
def test_batch_with_one_seed_equals_separate_calls_and_batch_size_does_not_matter(sampling):
    betas = [0.5, 1.0, -0.3, 2.0]
    calls = []

    def gb(u, k):
        calls.append(len(u))
        return linear_batch(betas)(u, k)

    batch = monte_carlo_batch(gb, 4, 3, 1000, seed=5, sampling=sampling, batch_size=700)
    assert calls == [700] * 5 + [500] and sum(calls) == 4000  # problems stacked across calls
    for k, b in enumerate(batch):
        single = monte_carlo(linear(betas[k]), 3, 1000, seed=5, sampling=sampling)
        bd, sd = b.to_dict(), single.to_dict()
        assert bd.pop("iterations") >= 1 and sd.pop("iterations") == 1  # calls differ
        assert bd == sd
        chunked = monte_carlo(linear(betas[k]), 3, 1000, seed=5, sampling=sampling, batch_size=137)
        assert chunked.failure_probability == single.failure_probability
        np.testing.assert_array_equal(chunked.design_point, single.design_point)
    assert batch[0].iterations == 2  # rows of problem 0 spread over two calls
    # common random numbers: a design that is safer everywhere fails on fewer samples
    assert batch[3].failures < batch[1].failures < batch[0].failures < batch[2].failures


def test_seed_sequence_gives_independent_samples():
    res = monte_carlo_batch(linear_batch([1.0, 1.0]), 2, 3, 2000, seed=[1, 2], sampling="random")
    assert res[0].failures != res[1].failures or not np.array_equal(res[0].design_point, res[1].design_point)
    again = monte_carlo_batch(linear_batch([1.0, 1.0]), 2, 3, 2000, seed=[1, 2], sampling="random")
    assert [r.to_dict() for r in res] == [r.to_dict() for r in again]


def test_non_finite_values_count_as_failures_and_are_reported():
    def g(u):
        out = 3.0 - u[:, 0]
        out[u[:, 1] > 2.0] = np.nan
        return out

    r = monte_carlo(g, 2, 5000, seed=0, sampling="random")
    assert not r.converged and r.status == 3 and "non-finite" in r.message
    assert r.failure_probability >= norm.sf(2.0) * 0.8  # the NaN region (P = 0.023) counted


# ----------------------------------------------------------------- importance sampling
def test_importance_sampling_at_the_design_point_is_accurate_for_rare_events():
    beta = 4.0
    center = beta * A / 3.0  # the exact design point
    r = importance_sampling(linear(beta), 3, center, 2000, seed=1)
    exact = norm.sf(beta)  # 3.2e-5: plain MC would need ~10^7 samples for 1 %
    assert r.method == "is" and r.ci_method == "normal"
    assert abs(r.failure_probability - exact) <= 4 * r.std_error
    assert r.std_error / exact < 0.05
    assert r.ci95[0] <= exact <= r.ci95[1]


def test_importance_sampling_intervals_cover_at_their_stated_rate():
    reps, n, beta = 1000, 400, 3.0
    centers = np.tile(beta * A / 3.0, (reps, 1))
    res = importance_sampling_batch(linear_batch(np.full(reps, beta)), reps, 3, centers, n,
                                    seed=list(range(reps)))
    exact = norm.sf(beta)
    cover = np.mean([r.ci95[0] <= exact <= r.ci95[1] for r in res])
    lo, hi = _coverage_bounds(reps)
    # a normal-approximation interval on skewed weights: allow 2 % below nominal
    assert lo - 0.02 <= cover <= hi, cover


def test_importance_sampling_of_the_safe_probability_when_the_mean_fails():
    beta = -2.5  # g(0) < 0: P_f = Phi(2.5) = 0.9938
    center = beta * A / 3.0
    r = importance_sampling(linear(beta), 3, center, 2000, seed=2, target="safe")
    exact = norm.sf(beta)
    assert abs(r.failure_probability - exact) <= 4 * r.std_error
    assert r.std_error < 0.05 * (1 - exact)
    assert r.ci95[0] <= exact <= r.ci95[1] and r.ci95[1] <= 1.0


def test_importance_sampling_of_a_tiny_safe_probability_keeps_it():
    """beta = -10: R = Phi(-10) = 7.6e-24 is estimated directly; 1 - (1 - R) would be 0."""
    beta = -10.0
    center = beta * A / 3.0
    r = importance_sampling(linear(beta), 3, center, 2000, seed=4, target="safe")
    exact = norm.cdf(beta)
    assert r.converged and r.reliability > 0
    assert abs(r.reliability - exact) <= 4 * r.std_error and r.std_error < 0.1 * exact
    assert r.reliability_ci95[0] <= exact <= r.reliability_ci95[1]
    assert r.beta == pytest.approx(beta, abs=0.05)  # from R, not from 1 - P_f (which is -inf here)


def test_importance_sampling_without_a_sample_in_the_domain_is_not_converged():
    """2 samples around the origin for beta = 4: none fails (P = 3e-5 each), so there is no
    estimate: not converged, no interval (NaN), never a zero-width [0, 0]."""
    r = importance_sampling(linear(4.0), 3, np.zeros(3), 2, seed=0)
    assert r.failures == 0
    assert not r.converged and r.status == 4 and "no sample" in r.message
    assert np.isnan(r.ci95[0]) and np.isnan(r.ci95[1])


def test_importance_sampling_with_few_samples_is_not_converged():
    """10 samples around the exact design point of P_f = 3.2e-5 estimate it with a
    coefficient of variation (std_error / P_f) far above 0.1: status 5. The 2,000 of the
    rare-event test above bring it under 0.05, and that estimate is converged."""
    beta = 4.0
    center = beta * A / 3.0
    few = importance_sampling(linear(beta), 3, center, 10, seed=1)
    assert few.failures > 0
    assert few.coefficient_of_variation == pytest.approx(few.std_error / few.failure_probability, rel=1e-12)
    assert few.coefficient_of_variation > 0.1 and not few.converged and few.status == 5
    many = importance_sampling(linear(beta), 3, center, 2000, seed=1)
    assert many.coefficient_of_variation < 0.05 and many.converged and many.status == 0



def test_importance_sampling_with_few_hits_is_not_converged_whatever_its_variance():
    """Two or three hits can carry almost equal weights, so their sample variance (and
    the CoV) is near zero although the estimate is far off: fewer than 30 samples in the
    estimated domain is never converged. Over 200 seeds of 2, 3 and 20 samples at the
    exact design point of P_f = 0.023, every estimate is not converged, while the
    intervals of those with a small CoV miss the exact value far more often than 5 %."""
    beta = 2.0
    center = beta * A / 3.0
    exact = norm.sf(beta)
    for n in (2, 3, 20):
        res = importance_sampling_batch(linear_batch(np.full(200, beta)), 200, 3, np.tile(center, (200, 1)), n,
                                        seed=list(range(200)))
        assert not any(r.converged for r in res) and all(r.status in (4, 5) for r in res)
        small = [r for r in res if r.failures and r.coefficient_of_variation <= 0.1]
        if n == 2:
            assert small and np.mean([not (r.ci95[0] <= exact <= r.ci95[1]) for r in small]) > 0.5
    ok = importance_sampling(linear(beta), 3, center, 2000, seed=0)
    assert ok.failures >= 30 and ok.converged


def test_importance_sampling_batch_equals_separate_calls():
    betas = [1.0, 3.0, 2.0]
    centers = np.array([b * A / 3.0 for b in betas])
    batch = importance_sampling_batch(linear_batch(betas), 3, 3, centers, 500, seed=9, batch_size=400)
    for k, b in enumerate(batch):
        s = importance_sampling(linear(betas[k]), 3, centers[k], 500, seed=9)
        assert b.failure_probability == pytest.approx(s.failure_probability, rel=1e-12)
        assert b.std_error == pytest.approx(s.std_error, rel=1e-12)


def test_bad_input_raises_one_clear_error():
    g = linear(1.0)
    with pytest.raises(ValueError, match="sampling"):
        monte_carlo(g, 3, 10, sampling="sobol")
    with pytest.raises(ValueError, match="samples"):
        monte_carlo(g, 3, 0)
    with pytest.raises(ValueError, match="batch_size"):
        monte_carlo(g, 3, 10, batch_size=0)
    with pytest.raises(ValueError, match="center"):
        importance_sampling(g, 3, [0.0, 1.0], 10)
    with pytest.raises(ValueError, match="target"):
        importance_sampling(g, 3, [0.0, 0.0, 1.0], 10, target="both")
    with pytest.raises(ValueError, match="seed"):
        monte_carlo_batch(linear_batch([1.0, 2.0]), 2, 3, 10, seed=[1, 2, 3])
    with pytest.raises(ValueError, match="values"):
        monte_carlo(lambda u: np.zeros(len(u) + 1), 3, 10)
    # counts are integers, not truncated floats or bools; seeds and values are checked
    for kw, reason in [(dict(dim=3.9), "dim must be an integer"), (dict(dim=True), "dim must be an integer"),
                       (dict(samples=100.7), "samples must be an integer"), (dict(seed=1.5), "seed must be an int")]:
        args = {"dim": 3, "samples": 10} | kw
        with pytest.raises(ValueError, match=reason):
            monte_carlo(g, args.pop("dim"), args.pop("samples"), **args)
    for values in (lambda u: u[:, 0] > 0, lambda u: u[:, 0] + 1j):
        with pytest.raises(ValueError, match="must return real numbers"):
            monte_carlo(values, 3, 10)
    with pytest.raises(ValueError, match="dim must be an integer"):
        form(g, 2.5)
    with pytest.raises(ValueError, match="must return real numbers"):
        form(lambda u: u[:, 0] < 1, 3)
    with pytest.raises(ValueError, match="seed must be an int"):
        form(g, 3, seed=1.5, multistart=1)
    for bad in (0.0, -1.0, float("nan"), "0.1", True):
        with pytest.raises(ValueError, match="max_cov"):
            monte_carlo(g, 3, 10, max_cov=bad)
        with pytest.raises(ValueError, match="max_cov"):
            importance_sampling(g, 3, [0.0, 0.0, 1.0], 10, max_cov=bad)
