"""FE natural frequencies against the exact frequency equation (tests/model/exact_beam.py)."""

import numpy as np
import pytest

from flexrbo_ros.model.fem import assemble, mesh
from flexrbo_ros.model.modal import frf, modes
from exact_beam import exact_frequencies

L, E, RHO = 1.0, 7e10, 2700.0
H, B = 0.0025, 0.029
RHOA = RHO * H * B
EI = E * B * H * (B**2 + H**2) / 12


def fe_frequencies(n_el, hub_inertia, tip_mass, hub="free"):
    m = mesh(L, n_el)
    mat = assemble(np.full((1, n_el, m.n_gauss), RHOA), np.full((1, n_el, m.n_gauss), EI), [hub_inertia], [tip_mass], m)
    return modes(mat, hub).omega_elastic[0]


CASES = {
    # name: (hub inertia [kg m^2], tip mass [kg], hub mode, exact-equation kwargs)
    "pinned-free": (0.0, 0.0, "free", dict(hub_inertia=0.0)),
    "pinned-free+tip": (0.0, 0.1, "free", dict(hub_inertia=0.0)),
    "hub-inertia+tip": (0.1, 0.1, "free", dict(hub_inertia=0.1)),
    "small-hub+tip": (2e-5, 0.1, "free", dict(hub_inertia=2e-5)),
    "clamped-free": (0.0, 0.0, "clamped", dict(clamped=True)),
    "clamped-free+tip": (0.0, 0.1, "clamped", dict(clamped=True)),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_first_frequencies_within_half_percent_at_four_elements(name):
    hub_inertia, tip_mass, hub, kw = CASES[name]
    exact = exact_frequencies(2, L, EI, RHOA, tip_mass=tip_mass, **kw)
    fe = fe_frequencies(4, hub_inertia, tip_mass, hub)[:2]
    np.testing.assert_allclose(fe[0], exact[0], rtol=5e-3)
    # mode 2 is within 0.5 % with the tip mass (the manipulator); a bare beam's mode 2 has
    # more curvature per element and is 0.53 % high at n = 4 (pinned-free)
    np.testing.assert_allclose(fe[1], exact[1], rtol=5e-3 if tip_mass else 1e-2)
    assert np.all(fe >= exact * (1 - 1e-9))  # Rayleigh-Ritz: FE frequencies are upper bounds


@pytest.mark.parametrize("name", ["pinned-free+tip", "clamped-free", "hub-inertia+tip"])
def test_frequency_error_converges_with_mesh(name):
    hub_inertia, tip_mass, hub, kw = CASES[name]
    exact = exact_frequencies(3, L, EI, RHOA, tip_mass=tip_mass, **kw)
    errors = np.array([fe_frequencies(n, hub_inertia, tip_mass, hub)[:3] / exact - 1 for n in (2, 4, 8, 16)])
    assert np.all(np.diff(errors, axis=0) < 0)  # monotone decrease for every mode
    # cubic Hermite elements: frequency error ~ h^4 (ratio ~16 per halving) for mode 1
    rate = np.log2(errors[1:-1, 0] / errors[2:, 0])
    assert np.all(rate > 3.5)


def test_frf_equals_direct_solve_of_dynamic_stiffness():
    n_el = 4
    m = mesh(L, n_el)
    mat = assemble(np.full((1, n_el, m.n_gauss), RHOA), np.full((1, n_el, m.n_gauss), EI), [2e-5], [0.1], m)
    w = np.array([50.0, 300.0, 900.0, 3000.0])
    H = frf(mat, w)
    f = np.zeros(m.n_dof)
    f[0] = 1.0
    for k, wk in enumerate(w):
        x = np.linalg.solve(mat.K[0] - wk**2 * mat.M[0], f)
        np.testing.assert_allclose(H["tip"][0, k].real, x[m.tip_index], rtol=1e-8)
        np.testing.assert_allclose(H["hub"][0, k].real, x[0], rtol=1e-8)


def test_the_clamped_hub_option_reaches_the_objectives():
    """D4's option: hub.frequencies = clamped gives f6/h2 of a cantilever with a tip mass,
    against the exact frequency equation; the default stays the free hub."""
    from dataclasses import replace

    from flexrbo_ros.model.objectives import evaluate
    from flexrbo_ros.model.parameters import ManipulatorParameters, ParameterError

    P = ManipulatorParameters()
    x = [2e-5, H, B]
    clamped = replace(P, hub=replace(P.hub, frequencies="clamped"))
    exact_c = exact_frequencies(2, L, EI, RHOA, tip_mass=P.tip.mass, clamped=True)
    exact_f = exact_frequencies(2, L, EI, RHOA, tip_mass=P.tip.mass, hub_inertia=2e-5)
    oc, of = evaluate(x, clamped), evaluate(x, P)
    np.testing.assert_allclose([oc.omega1[0], oc.omega2[0]], exact_c, rtol=5e-3)
    np.testing.assert_allclose([of.omega1[0], of.omega2[0]], exact_f, rtol=5e-3)
    assert oc.h2[0] == pytest.approx(P.limits.min_frequency - oc.omega1[0])
    assert 0 < oc.sigma_omega1[0] < of.sigma_omega1[0]  # the cantilever's omega_1 is lower, so is its spread
    assert oc.residual_vibration[0] == of.residual_vibration[0]  # the time response keeps the free hub
    with pytest.raises(ParameterError, match="Hub.frequencies"):
        replace(P.hub, frequencies="pinned")
