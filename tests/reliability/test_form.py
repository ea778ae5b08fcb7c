"""FORM on limit states whose answer is known independently of the code.

Truths used here (derived in the comments, not printed by the code):

- linear ``g = b0 - a.u``: ``beta = b0 / |a|``, ``u* = b0 a / |a|^2``;
- ``g = exp(b0 - a.u) - 1``: same zero set as the linear one, hence the same ``beta``
  and ``u*``, but a strongly non-linear ``g``;
- paraboloid ``g = b - u1 - k u2^2`` (curving towards the origin): on the surface
  ``u1 = b - k t^2``, ``|u|^2 = (b - k t^2)^2 + t^2`` is stationary at ``t = 0`` (the
  saddle, ``|u| = b``) and, when ``2 k b > 1``, at ``t^2 = (b - 1/(2k))/k`` with
  ``|u|^2 = b/k - 1/(4k^2)``; for ``b = 3, k = 1/2``: ``u* = (1, +-2)``, ``beta = sqrt 5``;
- Yang (2010) cubic: ``g = x1^3 + x2^3 - 18``, ``x1 ~ N(10, 5)``, ``x2 ~ N(9.9, 5)``
  (D. Yang, "Chaos control for numerical instability of first order reliability
  method", Commun. Nonlinear Sci. Numer. Simul. 15 (2010) 3131-3141, example 1), for
  which HL-RF falls into a period-2 cycle; reference ``beta = 2.2260`` from the paper,
  checked here against scipy's SLSQP on the same minimum-distance problem.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.stats import norm

from flexrbo_ros.reliability import FormResult, form, form_batch


class Counting:
    """Wraps a limit state and records the number of rows of every call."""

    def __init__(self, g):
        self.g = g
        self.rows: list[int] = []

    def __call__(self, u):
        u = np.asarray(u)
        assert u.ndim == 2
        self.rows.append(u.shape[0])
        return self.g(u)

    @property
    def points(self) -> int:
        return sum(self.rows)


def linear(b0, a):
    a = np.asarray(a, dtype=float)
    return lambda u: b0 - u @ a


def yang_cubic(u):
    return (10.0 + 5.0 * u[:, 0]) ** 3 + (9.9 + 5.0 * u[:, 1]) ** 3 - 18.0


def parab(u):
    return 3.0 - u[:, 0] - 0.5 * u[:, 1] ** 2


# ----------------------------------------------------------------------------- linear
@pytest.mark.parametrize("method", ["hlrf", "ihlrf"])
@pytest.mark.parametrize("fd_scheme", ["forward", "central"])
@pytest.mark.parametrize("b0", [3.0, -1.5])
def test_linear_exact_beta_and_design_point(method, fd_scheme, b0):
    a = np.array([1.0, -2.0, 0.5, 3.0])
    r = form(linear(b0, a), 4, method=method, fd_scheme=fd_scheme)
    exact_beta = b0 / np.linalg.norm(a)
    assert r.converged and r.status == 0, r.message
    assert r.beta == pytest.approx(exact_beta, abs=1e-9)
    np.testing.assert_allclose(r.design_point, b0 * a / (a @ a), atol=1e-9)
    np.testing.assert_allclose(r.importance_factors, a / np.linalg.norm(a), atol=1e-9)
    assert np.sum(r.importance_factors**2) == pytest.approx(1.0)
    np.testing.assert_allclose(r.design_point, r.beta * r.importance_factors, atol=1e-9)
    assert r.reliability == pytest.approx(norm.cdf(exact_beta), rel=1e-9)
    assert r.failure_probability == pytest.approx(norm.sf(exact_beta), rel=1e-8)
    assert r.g0 == b0
    if b0 < 0:  # the mean point fails: signed beta, reliability below one half
        assert r.beta < 0 and r.reliability < 0.5
    # a linear limit state: one HL-RF step, then the confirming gradient
    assert r.iterations == 2


@pytest.mark.parametrize("scale", [1e-300, 1e-160, 1e155, 1e300])
@pytest.mark.parametrize("g_scale", [None, "given"])
def test_the_units_of_g_do_not_matter(scale, g_scale):
    """beta is a property of the set g < 0, not of g's units: the linear limit state
    scaled by 1e-300 ... 1e300 has the same exact beta (|grad g|^2 had under- or
    overflowed: 'zero gradient' or a failed line search)."""
    a = np.array([1.0, -2.0, 0.5, 3.0])
    g = linear(3.0, a)
    r = form(lambda u: scale * g(u), 4, **({} if g_scale is None else {"g_scale": 3.0 * scale}))
    assert r.converged and r.status == 0, r.message
    assert r.beta == pytest.approx(3.0 / np.linalg.norm(a), abs=1e-9)
    assert r.g0 == 3.0 * scale and abs(r.limit_state_value) <= 1e-4 * 3.0 * scale
    assert all(math.isfinite(gv) for _, gv in r.history)


@pytest.mark.parametrize("g0", [1e-160, 1e-300, -1e-200])
def test_a_mean_point_all_but_on_the_limit_state(g0):
    """g(0) tiny beside the gradient (g = g0 + u_0): beta = -g0, not 'zero gradient'
    (scaling g by 1 / |g(0)| alone made the gradient 1e160 and its square overflow)."""
    r = form(lambda u: g0 + u[:, 0], 2)
    assert r.converged and r.status == 0, r.message
    assert abs(r.beta) <= 1e-150 and r.g0 == g0


def test_mean_point_on_limit_state_gives_beta_zero():
    r = form(linear(0.0, [1.0, 1.0]), 2)
    assert r.converged and r.beta == 0.0 and r.reliability == 0.5
    np.testing.assert_array_equal(r.design_point, [0.0, 0.0])
    # started elsewhere it still reports the origin (the nearest point of g = 0)
    r = form(linear(0.0, [1.0, 1.0]), 2, u0=np.array([0.3, -2.0]))
    assert r.converged and r.beta == 0.0
    np.testing.assert_array_equal(r.design_point, [0.0, 0.0])


# -------------------------------------------------------------------------- nonlinear
@pytest.mark.parametrize("method", ["hlrf", "ihlrf"])
def test_exponential_of_linear_has_the_linear_beta(method):
    a = np.array([1.0, -1.0, 0.5])
    b0 = 2.0
    r = form(lambda u: np.expm1(b0 - u @ a), 3, method=method, tol=1e-8)
    assert r.converged, r.message
    assert r.beta == pytest.approx(b0 / np.linalg.norm(a), abs=1e-6)
    # forward differences bias the gradient direction by O(fd_step |a_i|) = O(1e-3)
    np.testing.assert_allclose(r.design_point, b0 * a / (a @ a), atol=1e-3)
    c = form(lambda u: np.expm1(b0 - u @ a), 3, method=method, tol=1e-8, fd_scheme="central")
    assert c.converged, c.message
    np.testing.assert_allclose(c.design_point, b0 * a / (a @ a), atol=1e-6)


@pytest.mark.parametrize("method", ["hlrf", "ihlrf"])
def test_paraboloid_exact_beta(method):
    r = form(parab, 2, method=method, u0=np.array([0.0, 0.5]), tol=1e-8)
    assert r.converged, r.message
    assert r.beta == pytest.approx(math.sqrt(5.0), abs=1e-4)
    np.testing.assert_allclose(r.design_point, [1.0, 2.0], atol=2e-3)
    assert abs(r.limit_state_value) <= 1e-8 * 3.0


def test_paraboloid_saddle_and_multistart():
    # from the origin the iteration stays on the symmetry axis and ends on the saddle
    # point (3, 0): stationary and on the surface, but not the minimum-distance point.
    single = form(parab, 2)
    assert single.converged and single.beta == pytest.approx(3.0, abs=1e-3)
    multi = form(parab, 2, multistart=4, seed=1)
    assert multi.converged and multi.starts == 5
    assert multi.beta == pytest.approx(math.sqrt(5.0), abs=1e-3)
    assert multi.evaluations > single.evaluations
    again = form(parab, 2, multistart=4, seed=1)
    assert again.to_dict() == multi.to_dict()


def _slsqp_beta(g, x0):
    res = minimize(lambda u: u @ u, x0, jac=lambda u: 2 * u, method="SLSQP",
                   constraints=[{"type": "eq", "fun": lambda u: g(u[None, :])[0]}],
                   options={"ftol": 1e-14, "maxiter": 500})
    assert res.success
    return math.sqrt(res.fun), res.x


def test_hlrf_cycles_on_yang_cubic_but_ihlrf_converges():
    ref_beta, ref_u = _slsqp_beta(yang_cubic, np.array([-1.0, -1.0]))
    assert ref_beta == pytest.approx(2.2260, abs=1e-4)  # Yang (2010)

    plain = form(yang_cubic, 2, method="hlrf", max_iterations=200)
    assert not plain.converged and plain.status == 1
    assert "maximum number of iterations" in plain.message
    # it is a period-2 cycle, far from the design point
    (ua, _), (ub, _), (uc, _) = plain.history[-3:]
    np.testing.assert_allclose(ua, uc, atol=1e-6)
    assert np.linalg.norm(ua - ub) > 0.5
    assert abs(abs(plain.beta) - ref_beta) > 0.5

    robust = form(yang_cubic, 2, tol=1e-7)
    assert robust.converged and robust.method == "ihlrf", robust.message
    assert robust.beta == pytest.approx(ref_beta, abs=1e-4)
    np.testing.assert_allclose(robust.design_point, ref_u, atol=2e-3)
    default = form(yang_cubic, 2)  # default tolerance: converged, close
    assert default.converged and default.beta == pytest.approx(ref_beta, abs=5e-3)


# ------------------------------------------------------------------------ bookkeeping
@pytest.mark.parametrize("method", ["hlrf", "ihlrf"])
@pytest.mark.parametrize("fd_scheme", ["forward", "central"])
def test_every_point_is_counted_and_stencils_are_batched(method, fd_scheme):
    dim = 2
    g = Counting(yang_cubic if method == "ihlrf" else parab)
    r = form(g, dim, method=method, fd_scheme=fd_scheme, u0=np.array([0.1, 0.2]))
    assert r.converged, r.message
    assert r.evaluations == g.points
    assert r.calls == len(g.rows)
    stencil = dim if fd_scheme == "forward" else 2 * dim
    # first call: mean point + centre + stencil
    assert g.rows[0] == stencil + 2
    if method == "hlrf":
        assert set(g.rows[1:]) == {stencil + 1}
        assert r.iterations == len(g.rows)
    else:  # stencils (centre known from the line search) and single line-search trials
        assert set(g.rows[1:]) <= {stencil, 1}
        assert r.iterations == 1 + g.rows[1:].count(stencil)


@pytest.mark.parametrize("method", ["hlrf", "ihlrf"])
def test_budget_is_enforced_and_reported(method):
    free = form(yang_cubic, 2, method="ihlrf")
    assert free.converged
    g_used = []
    for budget in range(0, free.evaluations + 3):
        g = Counting(yang_cubic)
        r = form(g, 2, method=method, max_evaluations=budget, max_iterations=50)
        g_used.append(g.points)
        assert g.points <= budget and r.evaluations == g.points
        if not r.converged:
            assert r.status in (1, 2)
            if r.status == 2:
                assert "budget" in r.message and "max_evaluations" in r.message
    if method == "ihlrf":
        assert g_used[-1] == free.evaluations
    small = form(yang_cubic, 2, max_evaluations=10)
    assert not small.converged and small.status == 2 and small.evaluations <= 10
    assert math.isfinite(small.beta)  # last iterate reported for information
    none = form(yang_cubic, 2, max_evaluations=2)  # not even one stencil
    assert not none.converged and none.evaluations == 0 and math.isnan(none.beta)


# ------------------------------------------------------------------ speculative stencils
def exp_linear(u):
    """Same zero set as ``2 - a.u`` with a = (1, -1, 0.5): beta = 2/|a| exactly."""
    return np.expm1(2.0 - u @ np.array([1.0, -1.0, 0.5]))


@pytest.mark.parametrize("g, dim, exact", [
    (exp_linear, 3, 2.0 / math.sqrt(2.25)),
    (parab, 2, math.sqrt(5.0)),
    (yang_cubic, 2, 2.2260),
])
def test_speculative_stencils_save_calls_not_accuracy(g, dim, exact):
    """The stencil sent with a trial point near the surface: fewer calls (rounds), every
    point still counted, and the same design point as the plain iteration."""
    u0 = np.array([0.1, 0.2, 0.0][:dim]) if g is parab else None  # off the paraboloid's saddle
    plain_g, spec_g = Counting(g), Counting(g)
    plain = form(plain_g, dim, fd_scheme="central", tol=1e-8, u0=u0)
    spec = form(spec_g, dim, fd_scheme="central", tol=1e-8, u0=u0, speculative=True)
    assert plain.converged and spec.converged, (plain.message, spec.message)
    assert spec.beta == pytest.approx(exact, abs=1e-3)
    assert spec.beta == pytest.approx(plain.beta, abs=1e-6)
    assert spec.evaluations == spec_g.points and spec.calls == len(spec_g.rows)
    assert spec.calls < plain.calls
    # a trial point sent with its stencil: 1 + 2 dim rows in one call
    assert 1 + 2 * dim in spec_g.rows


def test_speculative_budget_falls_back_to_the_trial_point_alone():
    free = form(yang_cubic, 2, speculative=True)
    assert free.converged
    for budget in range(0, free.evaluations + 3):
        g = Counting(yang_cubic)
        r = form(g, 2, speculative=True, max_evaluations=budget)
        assert g.points <= budget and r.evaluations == g.points
        assert r.converged or r.status in (1, 2), r.message
    assert r.converged and r.evaluations == free.evaluations


# ------------------------------------------------------------------ projection near kinks
def rippled(w):
    """``b - a.u`` plus a ripple of kinks, ``eps (|sin(w u2)| + |sin(1.3 w u3)|)`` in
    ``[0, 2 eps]``: the limit state lies between the planes ``a.u = b`` and
    ``a.u = b + 2 eps``, so ``b/|a| <= beta <= (b + 2 eps)/|a|`` exactly."""
    return lambda u: (RIPPLE_B - u @ RIPPLE_A
                      + RIPPLE_EPS * (np.abs(np.sin(w * u[:, 1])) + np.abs(np.sin(1.3 * w * u[:, 2]))))


RIPPLE_A, RIPPLE_B, RIPPLE_EPS = np.array([1.0, 0.4, -0.3]), 3.0, 3e-3
RIPPLE_OPTS = dict(fd_scheme="central", fd_step=0.1, tol=5e-4, stationarity_tol=3e-3, step_tol=1e-3,
                   speculative=True, g_scale=1.0)
rippled_plane = rippled(80.0)


@pytest.mark.parametrize("w", [20.0, 80.0])
def test_projection_converges_on_a_kinked_limit_state_within_its_exact_bounds(w):
    plain_g, proj_g = Counting(rippled(w)), Counting(rippled(w))
    plain = form(plain_g, 3, **RIPPLE_OPTS)
    proj = form(proj_g, 3, projection=True, **RIPPLE_OPTS)
    lo, hi = RIPPLE_B / np.linalg.norm(RIPPLE_A), (RIPPLE_B + 2 * RIPPLE_EPS) / np.linalg.norm(RIPPLE_A)
    # the plain iteration zig-zags along the ripple until its line search fails
    assert not plain.converged and plain.status == 4, plain.message
    assert proj.converged, proj.message
    assert lo <= proj.beta <= hi
    assert proj.calls <= plain.calls
    assert proj.evaluations == proj_g.points and proj.calls == len(proj_g.rows)
    # the textbook HL-RF never projects
    assert form(rippled(w), 3, method="hlrf", projection=True, **RIPPLE_OPTS).calls == \
        form(rippled(w), 3, method="hlrf", **RIPPLE_OPTS).calls


def test_projection_keeps_the_budget():
    free = form(rippled_plane, 3, projection=True, **RIPPLE_OPTS)
    for budget in range(0, free.evaluations + 3):
        g = Counting(rippled_plane)
        r = form(g, 3, projection=True, max_evaluations=budget, **RIPPLE_OPTS)
        assert g.points <= budget and r.evaluations == g.points
        assert r.converged or r.status in (1, 2, 4, 6), r.message
    assert r.converged and r.evaluations == free.evaluations


def test_budget_is_shared_by_multistart_starts():
    g = Counting(parab)
    r = form(g, 2, multistart=3, seed=0, max_evaluations=40)
    assert g.points <= 40 and r.evaluations == g.points


def test_non_finite_limit_state_is_reported_not_raised():
    nan_everywhere = form(lambda u: np.full(len(u), np.nan), 3)
    assert not nan_everywhere.converged and nan_everywhere.status == 3
    assert "mean point" in nan_everywhere.message

    def g_hole(u):  # NaN beyond u1 = 1, failure at u1 = 3
        out = 3.0 - u[:, 0]
        return np.where(u[:, 0] > 1.0, np.nan, out)

    for method in ("hlrf", "ihlrf"):
        r = form(g_hole, 2, method=method)
        assert not r.converged and r.status in (3, 4), r.message
        assert r.message
    r = form(g_hole, 2, method="hlrf")
    assert r.status == 3 and "non-finite" in r.message


def test_zero_gradient_is_reported():
    flat = form(lambda u: np.ones(len(u)), 2)
    assert not flat.converged and flat.status == 5 and "does not vary" in flat.message
    # g = 1 + |u|^2 never fails. At the origin forward differences see a slope of
    # exactly fd_step per variable, the line search cannot decrease the merit function,
    # and the central differences it then switches to give exactly zero.
    bowl = form(lambda u: 1.0 + np.sum(u**2, axis=1), 2)
    assert not bowl.converged and bowl.status == 5 and "central differences" in bowl.message


def test_forward_gradient_error_does_not_stop_a_tight_tolerance():
    # forward differences put the HL-RF fixed point O(fd_step) off u* = (1, 2); with a
    # tight tolerance the line search stalls there, FORM switches to central differences
    # (exact for this quadratic g) and converges to the exact design point
    g = Counting(parab)
    r = form(g, 2, u0=np.array([0.0, 0.5]), tol=1e-10, stationarity_tol=1e-10)
    assert r.converged, r.message
    # 1 - cos(angle) <= 1e-10: the point is within |u*| * sqrt(2e-10) ~ 3e-5 of u*
    np.testing.assert_allclose(r.design_point, [1.0, 2.0], atol=3e-5)
    assert r.beta == pytest.approx(math.sqrt(5.0), abs=1e-9)
    assert 2 * 2 in g.rows  # central stencils (2 dim points) were used
    assert r.evaluations == g.points


def noisy_parab(u):
    """The paraboloid plus a 1e-7 ripple: smooth at the scale of fd_step = 1e-3 only up
    to about 1e-7 / 1e-3 = 1e-4 in the gradient."""
    return parab(u) + 1e-7 * np.sin(3e4 * u[:, 0] + 1.0) * np.sin(3e4 * u[:, 1] + 2.0)


@pytest.mark.parametrize("fd_scheme", ["forward", "central"])
def test_noise_below_the_stationarity_tolerance_stalls_and_says_so(fd_scheme):
    r = form(noisy_parab, 2, u0=np.array([0.0, 0.5]), stationarity_tol=1e-12, fd_scheme=fd_scheme)
    assert not r.converged and r.status == 6, r.message
    assert "stalled on the limit state" in r.message
    # it stopped early, next to the exact design point of the smooth part
    assert r.iterations < 20
    assert r.beta == pytest.approx(math.sqrt(5.0), abs=1e-6)
    # the same problem with a stationarity tolerance above the noise converges
    ok = form(noisy_parab, 2, u0=np.array([0.0, 0.5]), stationarity_tol=1e-6, fd_scheme=fd_scheme)
    # angle <= sqrt(2e-6): |u| exceeds beta by at most about beta * angle^2 = 5e-6
    assert ok.converged and ok.beta == pytest.approx(math.sqrt(5.0), abs=1e-5)


def test_kinked_limit_state_is_not_reported_as_converged():
    # safe set u1 >= 2 - 0.3 u2 and u1 >= 2 + 0.6 u2 (a parallel system); the origin
    # fails and the nearest safe point is the kink (2, 0): beta = -2. Neither branch's
    # foot point is safe, so HL-RF directions lead nowhere.
    def kink(u):
        return np.minimum(u[:, 0] - 2.0 + 0.3 * u[:, 1], u[:, 0] - 2.0 - 0.6 * u[:, 1])

    for method in ("hlrf", "ihlrf"):
        r = form(kink, 2, method=method)
        assert r.g0 == -2.0
        if r.converged:  # allowed only if right
            assert r.beta == pytest.approx(-2.0, abs=1e-4)
        else:
            assert r.status in (1, 4, 6) and "not converged" in r.message or "maximum" in r.message


def test_far_tail_stops_at_beta_max():
    # g = 20 - u1 - 0.02 u1^2: beta = (sqrt(1 + 1.6) - 1) / 0.04 = 15.31 exactly
    def far(u):
        return 20.0 - u[:, 0] - 0.02 * u[:, 0] ** 2

    exact = (math.sqrt(2.6) - 1.0) / 0.04
    full = form(far, 2)
    assert full.converged and full.beta == pytest.approx(exact, abs=1e-6)
    cut = form(far, 2, beta_max=8.0)
    assert not cut.converged and cut.status == 7 and "beta_max=8" in cut.message
    assert cut.beta > 8.0 and cut.reliability == 1.0
    assert cut.evaluations < full.evaluations


def test_recentre_puts_the_centre_in_every_stencil_call():
    g = Counting(yang_cubic)
    r = form(g, 2, recentre=True)
    assert r.converged, r.message
    assert g.rows[0] == 1 + 1 + 2 or g.rows[0] == 1 + 2  # origin (is the centre) + stencil
    assert set(g.rows[1:]) <= {2 + 1, 1}
    assert r.beta == pytest.approx(form(yang_cubic, 2).beta, abs=5e-3)


def test_g_scale_sets_the_limit_state_tolerance():
    # g(0) = 1e-9: relative to |g(0)| the default tolerance would ask for |g| <= 1e-13
    def near_zero(u):
        return 1e-9 - 1e-3 * u[:, 0] - 1e-5 * u[:, 0] ** 2

    exact = (1e-3 - math.sqrt(1e-6 + 4e-14)) / -2e-5  # root of the quadratic, ~1e-6
    tight = form(near_zero, 2)
    assert tight.converged and tight.beta == pytest.approx(exact, rel=1e-4)
    # |g| <= tol * g_scale = 1e-7 holds at the origin already: beta = 0, which is within
    # tol * g_scale / |grad g| = 1e-4 of the exact value
    loose = form(near_zero, 2, g_scale=1e-3)
    assert loose.converged and loose.beta == 0.0 and loose.evaluations < tight.evaluations
    with pytest.raises(ValueError):
        form(near_zero, 2, g_scale=0.0)


def test_result_is_json_ready_and_readable():
    r = form(linear(2.0, [1.0, 1.0]), 2)
    d = r.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["beta"] == pytest.approx(math.sqrt(2.0)) and d["success"] is True
    assert isinstance(d["design_point"], list) and isinstance(d["evaluations"], int)
    assert len(d["history"]) == r.iterations
    assert "beta" in repr(r) and "FormResult(" in repr(r)
    bad = form(yang_cubic, 2, max_evaluations=2).to_dict()
    json.dumps(bad, allow_nan=False)
    assert bad["beta"] is None and bad["converged"] is False


def test_invalid_options_raise():
    with pytest.raises(ValueError):
        form(parab, 2, method="newton")
    with pytest.raises(ValueError):
        form(parab, 2, fd_scheme="backward")
    with pytest.raises(ValueError):
        form(lambda u: np.zeros(len(u) + 1), 2)
    with pytest.raises(ValueError):
        form(parab, 2, beta_max=-1.0)
    with pytest.raises(ValueError):
        form(parab, 2, step_tol=-1.0)


# ------------------------------------------------------------------------------ batch
SHIFTS = np.array([9.9, 10.0, 10.5, 8.0, 9.0, 12.0])


def g_family(u, k_index):
    """K limit states: Yang-type cubics with different second means (k = 0..5)."""
    m = SHIFTS[k_index]
    return (10.0 + 5.0 * u[:, 0]) ** 3 + (m + 5.0 * u[:, 1]) ** 3 - 18.0 - 300.0 * (k_index == 3)


def _single(k):
    return lambda u: g_family(u, np.full(len(u), k))


def _same(a: FormResult, b: FormResult):
    assert a.to_dict() == b.to_dict()
    assert len(a.history) == len(b.history)
    for (ua, ga), (ub, gb) in zip(a.history, b.history):
        np.testing.assert_array_equal(ua, ub)
        assert ga == gb


@pytest.mark.parametrize("options", [
    dict(method="ihlrf"),
    dict(method="hlrf", max_iterations=30),
    dict(method="ihlrf", fd_scheme="central", max_evaluations=45),
    dict(method="ihlrf", multistart=2, seed=7, line_search_points=3),
    dict(method="ihlrf", fd_scheme="central", speculative=True),
    dict(method="ihlrf", speculative=True, max_evaluations=40),
    dict(method="ihlrf", fd_scheme="central", speculative=True, projection=True),
    dict(method="ihlrf", projection=True, max_evaluations=40),
])
def test_form_batch_equals_separate_calls(options):
    K = len(SHIFTS)
    calls = []

    def gb(u, k_index):
        assert u.shape == (len(k_index), 2)
        assert np.all(np.diff(k_index) >= 0)  # problems stacked in order
        calls.append(len(u))
        return g_family(u, k_index)

    batch = form_batch(gb, K, 2, **options)
    assert len(batch) == K
    separate = [form(_single(k), 2, **options) for k in range(K)]
    for b, s in zip(batch, separate):
        _same(b, s)
    # one stacked call per round: as many calls as the slowest problem needed
    assert len(calls) == max(r.calls for r in batch) < sum(r.calls for r in batch)
    assert sum(calls) == sum(r.evaluations for r in batch)
    if options["method"] == "ihlrf" and "max_evaluations" not in options:
        assert all(r.converged for r in batch)


def test_form_batch_takes_per_problem_starts_and_refuses_a_sequence_for_K():
    u0 = np.array([[0.0, 0.0], [0.1, -0.2], [0.0, 0.3]])
    batch = form_batch(g_family, 3, 2, u0=u0)
    for k in range(3):
        _same(batch[k], form(_single(k), 2, u0=u0[k]))
    with pytest.raises(ValueError):
        form_batch(g_family, [2, 3], 2)
    with pytest.raises(ValueError):
        form_batch(g_family, 3, None)
