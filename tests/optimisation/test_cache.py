"""No work done twice: the mean-point system shared by a design's Table 1 quantities and its
reliability, and the process's cache of answers. Both must give the very bits of a fresh
computation of each design alone, and a cached answer must never serve other settings."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from flexrbo_ros.model import objectives
from flexrbo_ros.model.dynamics import MeanSystem, tip_vibration
from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.model.uncertainty import UncertaintyModel
from flexrbo_ros.optimisation import EvaluationSettings, InProcessEvaluator, OptimiserSettings, optimise, problem_spec
from flexrbo_ros.optimisation.evaluation import DesignCache, evaluate_population
from flexrbo_ros.optimisation.problems import REPORTED, to_design
from flexrbo_ros.reliability.limit_state import design_reliability

P = ManipulatorParameters()
S = EvaluationSettings(sigma_samples=20)
X = to_design(np.random.default_rng(7).random((9, 3)))


def _same(a: dict, b: dict, rows=slice(None)) -> None:
    assert set(a) == set(b)
    for q in a:
        np.testing.assert_array_equal(a[q][rows], b[q], err_msg=q)


READINGS = {"default": P, "independent": P.override({"uncertainty.correlation": "independent"}),
            "prescribed": P.override({"manoeuvre.drive": "prescribed"})}


@pytest.mark.parametrize("reading", sorted(READINGS))
def test_the_shared_mean_system_gives_the_bits_of_each_quantity_computed_alone(reading):
    p = READINGS[reading]
    mean = MeanSystem(X, p)
    for hub in ("free", "clamped", None):
        w = mean.frequencies(hub)
        np.testing.assert_array_equal(w, objectives.natural_frequencies(X, p, hub=hub, n=w.shape[1]))
    np.testing.assert_array_equal(objectives.actuator_power(X, p, mean), objectives.actuator_power(X, p))
    np.testing.assert_array_equal(mean.vibration(), tip_vibration(X, p, np.zeros((len(X), UncertaintyModel(p).dim))))
    part = mean.take([4, 1])  # from the parts built above
    np.testing.assert_array_equal(part.vibration(), MeanSystem(X[[4, 1]], p).vibration())
    with pytest.raises(ValueError, match="not that of these designs"):
        objectives.actuator_power(X[:2], p, mean)


def test_reliability_with_the_shared_mean_point_is_the_same_bits_and_never_rebuilds_it(monkeypatch):
    from flexrbo_ros.reliability import limit_state

    rows = []
    real = limit_state.tip_vibration
    monkeypatch.setattr(limit_state, "tip_vibration", lambda d, p, u, **kw: rows.append(np.array(u)) or real(d, p, u, **kw))
    shared = design_reliability(X, P, mean=MeanSystem(X, P))
    assert not any((~u.any(axis=1)).any() for u in rows)  # g(0) came from the mean system
    rows.clear()
    alone = design_reliability(X, P)
    assert any((~u.any(axis=1)).any() for u in rows)
    for a, b in zip(shared, alone):
        assert (a.beta, a.evaluations, a.iterations, a.status) == (b.beta, b.evaluations, b.iterations, b.status)
        np.testing.assert_array_equal(a.design_point, b.design_point)


def test_the_shared_mean_point_takes_the_block_options_of_the_model():
    # threads and chunk cut a call into blocks: the mean system's peak search takes neither
    opts = {"threads": 1, "chunk": 5}
    shared = design_reliability(X, P, mean=MeanSystem(X, P), model_options=opts)
    alone = design_reliability(X, P, model_options=opts)
    assert [(a.beta, a.evaluations) for a in shared] == [(b.beta, b.evaluations) for b in alone]


def test_a_cached_answer_is_the_bits_of_the_design_computed_alone():
    cache = DesignCache()
    full = evaluate_population(X, REPORTED, P, S, cache=cache)
    assert (cache.hits, cache.misses) == (0, 2 * len(X))  # nominal and reliability, once each
    again = evaluate_population(X[::-1], REPORTED, P, S, cache=cache)
    assert cache.hits == 2 * len(X) and cache.runs_saved == int(full["reliability_evaluations"].sum())
    _same(full, again, slice(None, None, -1))
    for k in (0, 5):  # alone, in a fresh cache: the answer does not depend on the batch
        _same(full, evaluate_population(X[k:k + 1], REPORTED, P, S, cache=DesignCache()), slice(k, k + 1))


def test_the_cache_answers_only_the_same_parameters_and_settings():
    cache = DesignCache()
    base = evaluate_population(X[:3], ("sigma_omega1", "reliability"), P, S, cache=cache)
    other_seed = evaluate_population(X[:3], ("sigma_omega1",), P, replace(S, sigma_seed=1), cache=cache)
    tighter = replace(P, limits=replace(P.limits, vibration=0.9 * P.limits.vibration))
    other_limit = evaluate_population(X[:3], ("reliability",), tighter, S, cache=cache)
    assert cache.hits == 0
    assert not np.array_equal(base["sigma_omega1"], other_seed["sigma_omega1"])
    assert np.all(other_limit["reliability"] < base["reliability"])


def test_the_cache_is_bounded_and_forgets_the_least_recently_used():
    cache = DesignCache(designs=4)
    evaluate_population(X[:6], ("mass",), P, S, cache=cache)
    evaluate_population(X[4:6], ("mass",), P, S, cache=cache)
    assert cache.hits == 2  # the last designs are kept
    evaluate_population(X[:1], ("mass",), P, S, cache=cache)
    assert cache.hits == 2  # the first was dropped
    evaluate_population(X[6:9], ("mass",), P, replace(S, seed=3), cache=cache)
    evaluate_population(X[4:6], ("mass",), P, S, cache=cache)
    assert cache.hits == 2  # the designs of other settings count alike: these were pushed out


def test_skipped_designs_are_not_cached_as_computed():
    cache = DesignCache()
    skip = np.array([True, False, True])
    first = evaluate_population(X[:3], ("reliability",), P, S, skip_reliability=skip, cache=cache)
    assert np.isnan(first["reliability"][skip]).all() and (first["reliability_evaluations"][skip] == 0).all()
    second = evaluate_population(X[:3], ("reliability",), P, S, cache=cache)
    assert np.isfinite(second["reliability"]).all()
    assert cache.runs_saved == int(first["reliability_evaluations"][1])


def test_a_run_answered_from_the_cache_is_the_run_computed_afresh():
    """The second run of the same problem in a process finds every design in the cache and
    returns the same result, model runs included (a cached answer counts its runs)."""
    from flexrbo_ros.optimisation import evaluation

    settings = OptimiserSettings(population=10, generations=3, seed=4)
    spec = problem_spec("II-d")
    evaluation.DESIGN_CACHE.clear()
    a = optimise(spec, settings=settings, evaluator=InProcessEvaluator(spec))
    saved = evaluation.DESIGN_CACHE.runs_saved
    b = optimise(spec, settings=settings, evaluator=InProcessEvaluator(spec))
    assert evaluation.DESIGN_CACHE.runs_saved - saved >= a.model_runs > 0  # (and the final report's analyses)
    np.testing.assert_array_equal(a.designs, b.designs)
    np.testing.assert_array_equal(a.F, b.F)
    assert (a.solutions, a.model_runs, a.evaluations) == (b.solutions, b.model_runs, b.evaluations)


def test_a_cache_of_no_designs_keeps_nothing_and_a_bad_size_is_one_line(monkeypatch):
    from flexrbo_ros.optimisation.evaluation import cache_designs

    cache = DesignCache(designs=0)
    for _ in range(2):
        evaluate_population(X[:2], ("mass",), P, S, cache=cache)
    assert (cache.hits, cache.misses) == (0, 4)
    monkeypatch.setenv("FLEXRBO_DESIGN_CACHE", "12")
    assert cache_designs() == 12 and DesignCache().designs == 12
    monkeypatch.setenv("FLEXRBO_DESIGN_CACHE", "-1")
    with pytest.raises(ValueError, match="FLEXRBO_DESIGN_CACHE must be a number of designs >= 0, got '-1'"):
        DesignCache().designs
