"""KL expansion of the exponential-kernel field (Eqs. 13-16, D10) against the Fredholm
equation solved numerically here (Gauss-Legendre Nystrom), and the integral equation."""

import numpy as np
import pytest

from flexrbo_ros.model.random_field import kl_expansion


def fredholm_eigenvalues(length, lc, n, n_points=600):
    x, w = np.polynomial.legendre.leggauss(n_points)
    x = (x + 1) * length / 2
    w = w * length / 2
    C = np.exp(-np.abs(x[:, None] - x[None, :]) / lc)
    sw = np.sqrt(w)
    lam = np.linalg.eigvalsh(sw[:, None] * C * sw[None, :])
    return np.sort(lam)[::-1][:n]


@pytest.mark.parametrize("length,lc", [(0.25, 0.25), (1.0, 0.25), (0.25, 2.5), (0.25, 0.025)])
def test_eigenvalues_match_the_numerical_fredholm_solution(length, lc):
    kl = kl_expansion(length, lc, 6)
    np.testing.assert_allclose(kl.eigenvalues, fredholm_eigenvalues(length, lc, 6), rtol=2e-3)


def test_eigenfunctions_solve_the_integral_equation_and_are_orthonormal():
    length, lc = 0.25, 0.25
    kl = kl_expansion(length, lc, 4)
    y, w = np.polynomial.legendre.leggauss(2000)
    y = (y + 1) * length / 2
    w = w * length / 2
    f = kl.eigenfunctions(y)  # (n_y, 4)
    gram = f.T @ (w[:, None] * f)
    np.testing.assert_allclose(gram, np.eye(4), atol=1e-6)
    x = np.linspace(0.01, 0.24, 7)
    lhs = np.exp(-np.abs(x[:, None] - y[None, :]) / lc) @ (w[:, None] * f)
    np.testing.assert_allclose(lhs, kl.eigenvalues * kl.eigenfunctions(x), rtol=1e-4, atol=1e-6)


def test_variance_fraction_is_reported_and_grows_with_terms():
    fr = [kl_expansion(0.25, 0.25, n).variance_fraction for n in (1, 2, 4, 8)]
    assert np.all(np.diff(fr) > 0) and fr[-1] < 1
    # the captured fraction is sum(lambda)/|Omega| for a unit-variance field
    assert fr[2] == pytest.approx(fredholm_eigenvalues(0.25, 0.25, 4).sum() / 0.25, rel=2e-3)


def test_field_has_the_kernel_covariance_in_the_sample_limit():
    kl = kl_expansion(1.0, 0.25, 40)
    rng = np.random.default_rng(1)
    xi = rng.standard_normal((40000, 40))
    x = np.array([0.2, 0.3, 0.7])
    H = kl.field(x, xi)  # (n, 3)
    cov = np.cov(H.T)
    truth_cov = np.exp(-np.abs(x[:, None] - x[None, :]) / 0.25)
    # truncated expansion: covariance slightly below the kernel, within sampling noise
    np.testing.assert_allclose(cov, truth_cov, atol=0.06)
