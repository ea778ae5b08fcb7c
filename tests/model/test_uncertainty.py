"""Uncertain inputs (D9, D10): sampling, moments, reproducibility, mapping to FE properties."""

import numpy as np
import pytest
from scipy import stats

from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.model.uncertainty import UncertaintyModel, standard_normal_samples

P = ManipulatorParameters()


@pytest.mark.parametrize("method", ["lhs", "random"])
def test_samples_are_standard_normal_and_seeded(method):
    u = standard_normal_samples(20000, 3, seed=7, method=method)
    assert u.shape == (20000, 3)
    np.testing.assert_array_equal(u, standard_normal_samples(20000, 3, seed=7, method=method))
    assert not np.array_equal(u, standard_normal_samples(20000, 3, seed=8, method=method))
    for j in range(3):
        assert stats.kstest(u[:, j], "norm").pvalue > 1e-3
    np.testing.assert_allclose(u.mean(0), 0, atol=0.03)
    np.testing.assert_allclose(u.std(0), 1, atol=0.03)


def test_lhs_strata_hold_exactly_one_point_each():
    n = 500
    u = standard_normal_samples(n, 4, seed=1)
    strata = np.floor(stats.norm.cdf(u) * n).astype(int)
    for j in range(4):
        np.testing.assert_array_equal(np.sort(strata[:, j]), np.arange(n))


def test_lumped_physical_moments_match_the_dispersions():
    model = UncertaintyModel(P, "lumped")
    names, x = model.physical(standard_normal_samples(40000, model.dim, seed=2))
    assert names == ["youngs_modulus", "density", "tip_mass"]
    mean = np.array([P.material.youngs_modulus, P.material.density, P.tip.mass])
    cov = np.array([P.uncertainty.cov_youngs_modulus, P.uncertainty.cov_density, P.uncertainty.cov_tip_mass])
    np.testing.assert_allclose(x.mean(0) / mean, 1, atol=3e-3)
    np.testing.assert_allclose(x.std(0) / mean, cov, rtol=0.02)


def test_field_mode_properties_vary_along_the_link_with_the_right_variance():
    model = UncertaintyModel(P, "field")
    u = standard_normal_samples(20000, model.dim, seed=3)
    props = model.properties(np.array([[2e-5, 0.0025, 0.029]]), u)
    ei = props.ei  # (N, E, G)
    ei0 = P.material.youngs_modulus * 0.029 * 0.0025 * (0.029**2 + 0.0025**2) / 12
    rel = ei / ei0 - 1
    var_fraction = model.kl.variance_fraction
    # pointwise variance of the truncated field: delta_E^2 * sum lambda_r f_r(x)^2 <= delta_E^2
    pointwise = rel.reshape(len(u), -1).std(0)
    assert np.all(pointwise <= P.uncertainty.cov_youngs_modulus * 1.03)
    assert np.mean(pointwise**2) == pytest.approx(P.uncertainty.cov_youngs_modulus**2 * var_fraction, rel=0.05)
    # elements are independent fields (Omega_x = one element)
    a, b = rel[:, 0, 0], rel[:, 1, 0]
    assert abs(np.corrcoef(a, b)[0, 1]) < 0.03


def test_bad_sample_requests_are_clear_errors():
    with pytest.raises(ValueError, match="positive integer"):
        standard_normal_samples(0, 3)
    with pytest.raises(ValueError, match="lhs"):
        standard_normal_samples(10, 3, method="sobol-ish")
    with pytest.raises(ValueError, match="shape"):
        UncertaintyModel(P).properties(np.array([[2e-5, 0.0025, 0.029]]), np.zeros((2, 5)))
