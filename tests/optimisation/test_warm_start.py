"""Warm starts (off by default): a FORM analysis started from the design point of the
nearest design analysed before converges to the cold start's reliability within FORM's own
tolerance, or to a design point nearer the origin (the one FORM looks for, Eq. 27), for
fewer model runs when the designs are near (as offspring are)."""

from __future__ import annotations

import numpy as np
import pytest

from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.optimisation import InProcessEvaluator, OptimiserSettings, optimise, problem_spec
from flexrbo_ros.optimisation.evaluation import WarmStarts
from flexrbo_ros.optimisation.problems import to_design
from flexrbo_ros.reliability.limit_state import ManipulatorLimitState, beta_tolerance, design_reliability

P = ManipulatorParameters()


def test_a_start_is_the_design_point_of_the_nearest_design_in_the_unit_cube():
    ws = WarmStarts()
    assert ws.starts(to_design(np.full((1, 3), 0.5))) is None
    ws.add(to_design(np.array([[0.1, 0.1, 0.1], [0.9, 0.9, 0.9], [0.5, 0.5, 0.55]])),
           np.array([[1.0, 0, 0], [2.0, 0, 0], [np.nan, np.nan, np.nan]]))  # the third has none: left out
    got = ws.starts(to_design(np.array([[0.2, 0.0, 0.3], [0.5, 0.5, 0.55], [1.0, 1.0, 0.6]])))
    np.testing.assert_array_equal(got[:, 0], [1.0, 2.0, 2.0])


#: designs of R about 0.97, 0.24 and 0.006, and three offspring's steps from each
DESIGNS = np.array([[2e-5, 0.0025, 0.029], [2e-5, 0.0022, 0.0285], [1e-5, 0.0021, 0.028]])
STEPS = np.array([[1.02, 1.004, 0.997], [0.97, 0.998, 1.002], [1.0, 1.01, 1.0]])


#: the saving asked of warm starts: with one common input (the default) a cold FORM takes
#: few steps already, with three independent inputs more of them are saved
SAVING = {"common": 0.95, "independent": 0.85}


@pytest.mark.parametrize("correlation", sorted(SAVING))
def test_a_warm_start_near_a_design_converges_within_form_tolerance_of_the_cold_start(correlation):
    p = P.override({"uncertainty.correlation": correlation})
    start = np.array([r.design_point for r in design_reliability(DESIGNS, p)])
    runs = np.zeros(2)
    for step in STEPS:
        near = DESIGNS * step
        cold, warm = design_reliability(near, p), design_reliability(near, p, u0=start)
        ls = ManipulatorLimitState(near, p)
        band = beta_tolerance(ls, cold) + beta_tolerance(ls, warm)
        for c, w, b in zip(cold, warm, band):
            assert c.converged and w.converged
            assert abs(c.beta - w.beta) <= b, (c.beta, w.beta, b)
        runs += [sum(r.evaluations for r in cold), sum(r.evaluations for r in warm)]
    assert runs[1] < SAVING[correlation] * runs[0]  # not every analysis: one design sometimes needs more


def test_the_band_bounds_the_distance_to_a_tighter_form():
    X = DESIGNS[:2]
    default = design_reliability(X, P)
    tight = design_reliability(X, P, tol=1e-4, stationarity_tol=5e-4)  # 5x and 6x tighter
    band = beta_tolerance(ManipulatorLimitState(X, P), default)
    assert np.all(band > 0)
    for d, t, b in zip(default, tight, band):
        assert t.converged and abs(d.beta - t.beta) <= b, (d.beta, t.beta, b)


def test_a_warm_run_is_within_tolerance_of_cold_starts_or_nearer_for_fewer_runs():
    # three independent inputs: with the one common input (the default) a warm start can
    # end on a farther root of g(xi) = 0 than the cold start (why warm starts stay off)
    p = P.override({"uncertainty.correlation": "independent"})
    spec = problem_spec("II-d")
    seen = []

    class Recording(InProcessEvaluator):
        def compute(self, X, want, skip):
            out = super().compute(X, want, skip)
            seen.append((X, out))
            return out

    optimise(spec, settings=OptimiserSettings(population=30, generations=10, seed=3),
             evaluator=Recording(spec, params=p, warm_start=True))
    later = [(X, o) for X, o in seen[1:]]  # the first generation has nothing to start from
    X = np.vstack([X for X, _ in later])
    beta = np.concatenate([o["beta"] for _, o in later])
    runs = np.concatenate([o["reliability_evaluations"] for _, o in later])
    done = np.isfinite(beta)
    cold = design_reliability(X[done], p)
    ls = ManipulatorLimitState(X[done], p)
    band = 2 * beta_tolerance(ls, cold)
    both = np.isfinite(band) & np.concatenate([o["reliability_converged"] for _, o in later])[done].astype(bool)
    assert both.sum() >= 0.6 * done.sum()  # the others stop in the far tail (beyond beta_max) or stall
    b_cold, b_warm = np.array([c.beta for c in cold])[both], beta[done][both]
    off = np.abs(b_warm - b_cold) > band[both]
    assert np.all(np.abs(b_warm[off]) < np.abs(b_cold[off])), np.c_[b_cold, b_warm, band[both]][off]
    assert runs[done].sum() < 0.85 * sum(c.evaluations for c in cold)
