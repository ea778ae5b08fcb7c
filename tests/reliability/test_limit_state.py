"""The manipulator limit state G = delta_u - delta(x_d, u) (D8) and design_reliability.

Truths: the definitions of D8-D10 (G, the dimension of u, the physical inputs), the
model's own delta computed row by row, and -- for the reliability of Table 2's designs --
Latin hypercube MCS with the paper's 15,000 samples (the issue's acceptance test).
"""

from __future__ import annotations

import numpy as np

from flexrbo_ros.report.paper_values import TABLE2_DESIGNS
import pytest

from flexrbo_ros.model.dynamics import tip_vibration
from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.reliability import ManipulatorLimitState, design_reliability

P = ManipulatorParameters().override({"uncertainty.correlation": "independent"})  # D9: u = [u_E, u_rho, u_mp]

#: the paper's Table 2 designs x_d = [I_m1, h, b] and its MCS / FORM reliabilities
TABLE2 = TABLE2_DESIGNS


def test_limit_state_is_delta_u_minus_delta_row_by_row():
    designs = TABLE2[[0, 2, 8]]
    ls = ManipulatorLimitState(designs, P)
    assert ls.K == 3 and ls.dim == 3 and ls.limit == P.limits.vibration == 0.001
    assert ls.names == ["youngs_modulus", "density", "tip_mass"]
    rng = np.random.default_rng(0)
    u = rng.standard_normal((7, 3))
    k = np.array([2, 0, 1, 1, 0, 2, 2])
    g = ls(u, k)
    assert ls.calls == 1 and ls.evaluations == 7
    # each row alone: the same model, design k_index[n] with u[n]
    alone = np.array([tip_vibration(designs[k[n]][None], P, u[n][None])[0] for n in range(7)])
    # the peak search grid follows the rows of a call: agreement to its ~1e-4 accuracy
    np.testing.assert_allclose(P.limits.vibration - g, alone, rtol=5e-4)
    np.testing.assert_allclose(ls.for_design(1)(u[:2]), ls(u[:2], [1, 1]))


def test_field_mode_dimension_follows_d10():
    ls = ManipulatorLimitState(TABLE2[0], P, uncertainty="field")
    unc, link = P.uncertainty, P.link
    n_fields = link.n_elements if unc.field_domain == "element" else 1
    assert ls.dim == 2 * n_fields * unc.n_kl + 1  # xi_E, xi_rho per field, and m_p
    assert ls.names[-1] == "tip_mass"
    g = ls(np.zeros((2, ls.dim)))
    # zero KL coefficients are the mean fields: the lumped model at its mean point
    mean = ManipulatorLimitState(TABLE2[0], P)(np.zeros((1, 3)))[0]
    np.testing.assert_allclose(g, mean, rtol=1e-6)


def test_design_point_in_physical_units():
    r = design_reliability(TABLE2[8], P, method="form")[0]
    assert r.converged, r.message
    np.testing.assert_array_equal(r.design, TABLE2[8])
    assert r.variable_names == ["youngs_modulus", "density", "tip_mass"]
    uE, urho, ump = r.design_point
    E0, rho0, mp0 = P.material.youngs_modulus, P.material.density, P.tip.mass
    unc = P.uncertainty
    expected = [E0 * (1 + unc.cov_youngs_modulus * uE), rho0 * (1 + unc.cov_density * urho),
                mp0 * (1 + unc.cov_tip_mass * ump)]
    np.testing.assert_allclose(r.design_point_physical, expected, rtol=1e-12)
    assert r.physical_names == ["youngs_modulus", "density", "tip_mass"]
    # the design point is on the limit state: delta = delta_u there
    d = tip_vibration(TABLE2[8][None], P, r.design_point[None])[0]
    assert d == pytest.approx(P.limits.vibration, rel=1e-3)
    # the mean point of this design fails (R < 1/2): a negative beta, E above its mean
    assert r.beta < 0 and uE > 0


def test_form_for_k_designs_makes_one_model_call_per_round():
    ls = ManipulatorLimitState(TABLE2)
    res = design_reliability(TABLE2, method="form", limit_state=ls)
    assert len(res) == 10
    assert ls.calls == max(r.calls for r in res)  # stacked: the slowest problem's rounds
    assert ls.evaluations == sum(r.evaluations for r in res)
    assert ls.calls < sum(r.calls for r in res) / 3


@pytest.fixture(scope="module")
def table2():
    form = design_reliability(TABLE2, method="form")
    mcs = design_reliability(TABLE2, method="lhs", samples=15000, seed=2)
    return form, mcs


def test_table2_form_agrees_with_mcs_at_a_median_of_at_most_30_model_runs(table2):
    form, mcs = table2
    r_form = np.array([r.reliability for r in form])
    r_mcs = np.array([r.reliability for r in mcs])
    assert np.all(np.abs(r_form - r_mcs) <= 0.03), np.c_[r_form, r_mcs]
    assert np.median([r.evaluations for r in form]) <= 30
    assert all(r.evaluations == 15000 for r in mcs)
    # every FORM result either converged or says why not, with a finite beta
    for r in form:
        assert np.isfinite(r.beta) and (r.converged or "not converged" in r.message), r.message
    # the default model spans a wide range of reliabilities over Table 2 (issue #4)
    assert r_mcs.min() <= 0.05 and r_mcs.max() >= 0.6


def test_importance_sampling_agrees_with_mcs(table2):
    form, mcs = table2
    pick = [0, 1, 8]  # R about 0.97, 0.14, 0.03
    res = design_reliability(TABLE2[pick], method="is", samples=1000, seed=4)
    for k, r in zip(pick, res):
        m = mcs[k]
        tol = 4 * np.hypot(r.std_error, m.std_error) + 2e-3  # + the model's peak-search noise
        assert abs(r.failure_probability - m.failure_probability) <= tol, (k, r.message)
        assert r.evaluations == 1000 + form[k].evaluations or r.evaluations > 1000
        assert r.converged == form[k].converged
        if form[k].converged:  # FORM's design point and importance factors are kept
            assert np.array_equal(r.design_point, form[k].design_point)
            assert np.array_equal(r.importance_factors, form[k].importance_factors)
            assert r.design_point_physical is not None


def test_field_mode_form_agrees_with_mcs():
    design = TABLE2[[1]]  # R about 0.03 with KL fields (field averaging narrows delta)
    f = design_reliability(design, P, method="form", uncertainty="field")[0]
    m = design_reliability(design, P, method="lhs", samples=3000, uncertainty="field", seed=1)[0]
    assert 0.01 < m.reliability < 0.99  # not a trivial comparison
    assert f.converged or "not converged" in f.message, f.message
    assert abs(f.reliability - m.reliability) <= 0.03
    assert len(f.design_point) == len(f.variable_names) == 33
    assert f.physical_names[-1] == "tip_mass" and len(f.physical_names) == 2 * 4 + 1


def test_nonlinear_fidelity_is_passed_to_the_model():
    # D8: for these slews the nonlinear terms are ~phi_dot^2 / omega_1^2 ~ 1e-5 of the
    # linear ones, so the two fidelities agree closely -- but not to round-off
    u = np.array([[0.0, 0.0, 0.0], [1.0, -0.5, 0.8]])
    lin = ManipulatorLimitState(TABLE2[1], P).delta(u)
    ls = ManipulatorLimitState(TABLE2[1], P, fidelity="nonlinear")
    non = ls.delta(u)
    assert ls.fidelity == "nonlinear" and ls.calls == 1
    np.testing.assert_allclose(non, lin, rtol=0.02)
    assert np.any(non != lin)


@pytest.mark.parametrize("kwargs, match", [
    (dict(method="sorm"), "method"),
    (dict(method="form", samples=100), "samples"),
    (dict(method="lhs", samples=1), "samples"),
    (dict(uncertainty="spatial"), "uncertainty"),
    (dict(fidelity="exact"), "fidelity"),
])
def test_bad_options_raise_one_clear_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        design_reliability(TABLE2[0], **kwargs)


def test_bad_designs_raise_one_clear_error():
    with pytest.raises(ValueError, match="shape"):
        design_reliability(np.ones((2, 2)))
    with pytest.raises(ValueError, match="> 0"):
        design_reliability([2e-5, -0.002, 0.029])
    with pytest.raises(ValueError, match="finite"):
        design_reliability([2e-5, np.nan, 0.029])
