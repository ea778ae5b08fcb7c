"""The batched FORM engine against the frozen generator engine it replaced, bit for bit.

Truth: ``_form_reference.py``, flexrbo_ros/reliability/form.py as it was before the
batched engine (one Python generator per start). On every problem and option below the
two must make the same calls of the limit state (the same rows, bit for bit, with the
same ``k_index``) and return the same design points, beta, reliabilities, counts,
statuses and histories. Problems: analytic limit states (linear, where FORM is exact;
paraboloid; Yang's cubic; a kinked max/min of two planes; a rippled plane; NaN regions;
zero gradients; the far tail; g in extreme units; g(0) = 0), random batches of 1 to 60
problems mixing them, every option, budgets swept point by point, and the manipulator's
limit state (lumped, dim 3, and field, dim 33). The messages may differ (the new ones
come from the status table) and are not compared.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from flexrbo_ros.model.parameters import DESIGN_LOWER, DESIGN_UPPER, ManipulatorParameters
from flexrbo_ros.report.paper_values import TABLE2_DESIGNS
from flexrbo_ros.reliability import ManipulatorLimitState, form, form_batch

from . import _form_reference as ref

# the reference engine warns where numpy overflows (|grad|^2 of g in 1e300 units)
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

FIELDS = ("beta", "reliability", "failure_probability", "evaluations", "iterations", "converged", "method",
          "status", "calls", "g0", "limit_state_value", "starts", "starts_converged")


def _bits(x) -> bytes:
    """The bytes of a float array with every NaN the same (their payloads do not matter)."""
    a = np.array(x, dtype=float)
    a[np.isnan(a)] = np.nan
    return a.tobytes()


class Recorder:
    """A limit state that keeps a copy of every call's rows and k_index."""

    def __init__(self, g_batch):
        self.g_batch, self.calls = g_batch, []

    def __call__(self, u, k_index):
        self.calls.append((np.array(u), np.array(k_index)))
        return self.g_batch(u, k_index)


def assert_same_runs(new, old, new_calls, old_calls):
    assert len(new_calls) == len(old_calls)
    for (u_n, k_n), (u_o, k_o) in zip(new_calls, old_calls):
        assert u_n.shape == u_o.shape and _bits(u_n) == _bits(u_o)
        assert np.array_equal(k_n, k_o)
    assert len(new) == len(old)
    for a, b in zip(new, old):
        for name in FIELDS:
            va, vb = getattr(a, name), getattr(b, name)
            assert (_bits(va) == _bits(vb)) if isinstance(vb, float) else va == vb, (name, va, vb)
        for name in ("design_point", "importance_factors"):
            va, vb = getattr(a, name), getattr(b, name)
            assert (va is None) == (vb is None), name
            assert va is None or _bits(va) == _bits(vb), (name, va, vb)
        assert len(a.history) == len(b.history)
        for (ua, ga), (ub, gb) in zip(a.history, b.history):
            assert _bits(ua) == _bits(ub) and _bits(ga) == _bits(gb)


def compare(g_batch, K, dim, **options):
    """Run both engines on the same problems; returns the new results."""
    rec_new, rec_old = Recorder(g_batch), Recorder(g_batch)
    new = form_batch(rec_new, K, dim, **_fresh(options))
    old = ref.form_batch(rec_old, K, dim, **_fresh(options))
    assert_same_runs(new, old, rec_new.calls, rec_old.calls)
    return new


def _fresh(options):
    """The options with a new Generator for a Generator seed (both engines draw from it)."""
    out = dict(options)
    if isinstance(out.get("seed"), tuple) and out["seed"][0] == "generator":
        out["seed"] = np.random.default_rng(out["seed"][1])
    return out


# ---------------------------------------------------------------------- a mixed family
KINDS = ("linear", "parab", "exp", "kink_min", "kink_max", "ripple", "hole", "flat", "bowl", "far", "cubic",
         "noisy", "tiny", "huge", "zero", "nan_origin", "rough")


def family(K: int, dim: int, rng: np.random.Generator, kinds=KINDS):
    """``g_batch`` of K random limit states of random kinds (one per problem)."""
    kind = rng.choice(len(kinds), K)
    a = rng.standard_normal((K, dim)) + 0.1
    b = rng.uniform(-3.0, 5.0, K)
    w = rng.uniform(10.0, 90.0, K)

    @np.errstate(all="ignore")  # 1e300 g overflows where it is meant to
    def g_batch(u, k):
        t = np.asarray(kinds)[kind[k]]
        lin = b[k] - np.einsum("ij,ij->i", u, a[k])
        u0, u1, u2 = u[:, 0], u[:, 1 % dim], u[:, 2 % dim]
        out = np.select(
            [t == "linear", t == "parab", t == "exp", t == "kink_min", t == "kink_max", t == "ripple",
             t == "hole", t == "flat", t == "bowl", t == "far", t == "cubic", t == "noisy", t == "tiny",
             t == "huge", t == "zero", t == "nan_origin", t == "rough"],
            [lin, b[k] - u0 - 0.5 * u1**2, np.expm1(np.clip(lin, -50, 50)),
             np.minimum(u0 - 2.0 + 0.3 * u1, u0 - 2.0 - 0.6 * u1), np.maximum(lin, b[k] - 1.0 - u1),
             lin + 3e-3 * (np.abs(np.sin(w[k] * u1)) + np.abs(np.sin(1.3 * w[k] * u2))),
             np.where(u0 > 1.0, np.nan, 3.0 - u0), np.ones(len(u)), 1.0 + np.sum(u**2, axis=1),
             20.0 - u0 - 0.02 * u0**2, (10.0 + 5.0 * u0) ** 3 + (9.9 + b[k] + 5.0 * u1) ** 3 - 18.0,
             3.0 - u0 - 0.5 * u1**2 + 1e-7 * np.sin(3e4 * u0 + 1.0) * np.sin(3e4 * u1 + 2.0),
             1e-300 * lin, 1e300 * lin, -np.einsum("ij,ij->i", u, a[k]),
             np.where(np.all(u == 0.0, axis=1), np.inf, lin), lin + 3e-4 * np.sin(1e6 * (u0 + 1.7 * u1))])
        return out

    return g_batch


OPTION_CHOICES = {
    "method": ["ihlrf", "hlrf"],
    "fd_scheme": ["forward", "central"],
    "speculative": [False, True],
    "projection": [False, True],
    "recentre": [False, True],
    "line_search_points": [1, 3],
    "max_evaluations": [None, None, 7, 40, 150],
    "beta_max": [None, 3.0, 7.0],
    "multistart": [0, 0, 2],
    "seed": [0, 5, "per problem", ("generator", 3)],
    "g_scale": [None, 1.0, 0.3],
    "u0": [None, "one", "per problem"],
    "fd_step": [1e-3, 0.1],
    "step_tol": [1e-6, 1e-3],
    "tol": [1e-4, 5e-4, 1e-8],
    "stationarity_tol": [1e-4, 3e-3],
    "max_iterations": [100, 6],
}


def random_options(rng, K, dim) -> dict:
    opts = {name: values[rng.integers(len(values))] for name, values in OPTION_CHOICES.items()}
    if opts["seed"] == "per problem":
        opts["seed"] = list(rng.integers(0, 100, K))
    if opts["u0"] == "one":
        opts["u0"] = rng.uniform(-0.5, 0.5, dim)
    elif opts["u0"] == "per problem":
        opts["u0"] = rng.uniform(-0.5, 0.5, (K, dim)) * (rng.random((K, 1)) < 0.5)
    return opts


@pytest.mark.parametrize("case", range(100))
def test_random_batches_with_random_options(case):
    rng = np.random.default_rng(1000 + case)
    K, dim = int(rng.integers(1, 61)), int(rng.choice([1, 2, 3, 5]))
    compare(family(K, dim, rng), K, dim, **random_options(rng, K, dim))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("method, fd_scheme, speculative, projection", [
    ("ihlrf", "forward", False, False), ("ihlrf", "central", True, True), ("hlrf", "forward", False, False),
    ("ihlrf", "forward", True, False), ("ihlrf", "central", False, True)])
def test_every_kind_of_limit_state(kind, method, fd_scheme, speculative, projection):
    rng = np.random.default_rng(KINDS.index(kind))
    res = compare(family(6, 3, rng, kinds=(kind,)), 6, 3, method=method, fd_scheme=fd_scheme,
                  speculative=speculative, projection=projection)
    if kind == "linear" and method == "ihlrf":  # FORM is exact there: beta = b / |a|
        assert all(r.converged for r in res)


def test_linear_limit_states_are_exact_in_both():
    rng = np.random.default_rng(7)
    a, b = rng.standard_normal((20, 4)), rng.uniform(-3, 3, 20)
    res = compare(lambda u, k: b[k] - np.einsum("ij,ij->i", u, a[k]), 20, 4)
    np.testing.assert_allclose([r.beta for r in res], b / np.linalg.norm(a, axis=1), atol=1e-9)


@pytest.mark.parametrize("options", [
    dict(), dict(speculative=True), dict(speculative=True, projection=True, fd_scheme="central"),
    dict(multistart=2, seed=4), dict(multistart=3, seed=[1, 2, 3], speculative=True), dict(method="hlrf"),
    dict(line_search_points=3, recentre=True), dict(u0=np.array([0.2, -0.1, 0.3]), speculative=True),
])
def test_every_budget_point_by_point(options):
    rng = np.random.default_rng(11)
    K = 3
    g = family(K, 3, rng, kinds=("cubic", "parab", "ripple"))
    free = form_batch(g, K, 3, max_iterations=30, **options)
    full = max(r.evaluations for r in free)
    for budget in [*range(0, min(full, 50)), full - 1, full, full + 1]:
        compare(g, K, 3, max_iterations=30, max_evaluations=budget, **options)


def test_single_problem_form_is_the_reference_form():
    rng = np.random.default_rng(3)
    g = family(1, 2, rng, kinds=("cubic",))
    for opts in (dict(), dict(tol=1e-7), dict(method="hlrf", max_iterations=200), dict(multistart=4, seed=1)):
        new = form(lambda u: g(u, np.zeros(len(u), int)), 2, **opts)
        old = ref.form(lambda u: g(u, np.zeros(len(u), int)), 2, **opts)
        assert_same_runs([new], [old], [], [])


def test_all_option_pairs_on_a_mixed_batch():
    """Every pair of values of the boolean and scheme options, on one batch of every kind."""
    rng = np.random.default_rng(5)
    K = len(KINDS)
    g = family(K, 3, np.random.default_rng(6), kinds=KINDS)
    flags = ["speculative", "projection", "recentre"]
    for method, scheme, values in itertools.product(["ihlrf", "hlrf"], ["forward", "central"],
                                                    itertools.product([False, True], repeat=3)):
        compare(g, K, 3, method=method, fd_scheme=scheme, **dict(zip(flags, values)),
                u0=rng.uniform(-0.3, 0.3, 3), max_iterations=30)


@pytest.mark.parametrize("fd_scheme", ["forward", "central"])
@pytest.mark.parametrize("speculative", [False, True])
def test_projections_taken_and_refused(fd_scheme, speculative):
    """A plane with a ripple of 3e-4 at the scale of the projection step: about half of
    the projections lower |g| and are taken, the others are refused."""
    rng = np.random.default_rng(0)
    compare(family(40, 3, rng, kinds=("rough",)), 40, 3, projection=True, speculative=speculative,
            fd_scheme=fd_scheme, fd_step=0.1, tol=2e-4, stationarity_tol=3e-3, step_tol=1e-3, g_scale=1.0)


def test_the_step_count_to_step_tol_next_to_powers_of_two():
    """The count of halvings down to step_tol is ceil(log(r) / log 2) with the C library's
    log, as the scalar engine computed it (at most MAX_LINE_SEARCH), also within 2,000
    ulps of the powers of 2, where the quotient is next to an integer and a last-bit
    difference of numpy's log would change it."""
    import math

    from flexrbo_ros.reliability.hlrf import MAX_LINE_SEARCH, _ceil_log_inv_b

    rng = np.random.default_rng(0)
    ulps = np.arange(-2000, 2001) * 2.0**-52
    r = np.concatenate([(2.0 ** np.arange(0, 20)[:, None] * (1.0 + ulps)).ravel(),
                        1.0 + rng.random(100000) * 10.0 ** rng.integers(0, 12, 100000)])
    r = r[r >= 1.0]
    expected = [min(math.ceil(math.log(v) / math.log(1 / 0.5)), MAX_LINE_SEARCH) for v in r]
    np.testing.assert_array_equal(_ceil_log_inv_b(r), expected)


def test_step_tol_zero_with_speculative_steps_needs_no_division_by_it():
    """step_tol = 0 with speculative steps: the generator engine divided by the step
    floor 0 and raised OverflowError; the batched one takes SPECULATIVE_TRIALS trials per
    call down to no floor."""
    def parab(u):
        return 3.0 - u[:, 0] - 0.5 * u[:, 1] ** 2

    opts = dict(speculative=True, step_tol=0.0, tol=1e-12, stationarity_tol=1e-12, u0=np.array([0.0, 0.5]))
    with pytest.raises((ZeroDivisionError, OverflowError)):
        ref.form(parab, 2, **opts)
    r = form(parab, 2, **opts)
    assert r.beta == pytest.approx(5 ** 0.5, abs=1e-9) and r.status in (0, 6), r.message


# ------------------------------------------------------------------ the manipulator
def _population(n, seed):
    rng = np.random.default_rng(seed)
    return DESIGN_LOWER + (DESIGN_UPPER - DESIGN_LOWER) * rng.random((n, 3))


@pytest.mark.parametrize("designs, extra", [
    ("table2", {}),
    ("random45", {}),
    ("random45", dict(speculative=False, projection=False)),
    ("random45", dict(max_evaluations=30)),
    ("table2", dict(method="hlrf", beta_max=None)),
])
def test_the_manipulator_limit_state(designs, extra):
    X = TABLE2_DESIGNS if designs == "table2" else _population(45, 0)
    ls = ManipulatorLimitState(X)
    compare(ls, ls.K, ls.dim, **{**ls.form_options, **extra})


def test_the_manipulator_with_random_fields():
    # independent E and rho fields and m_p: the 33 variables of D10
    independent = ManipulatorParameters().override({"uncertainty.correlation": "independent"})
    ls = ManipulatorLimitState(TABLE2_DESIGNS[[1, 4, 8]], independent, uncertainty="field")
    assert ls.dim == 33
    compare(ls, ls.K, ls.dim, **ls.form_options)
