"""Table 1 quantities against hand formulas and the paper's printed values."""

import numpy as np
import pytest

from flexrbo_ros.model import objectives
from flexrbo_ros.model.parameters import ManipulatorParameters, ParameterError

P = ManipulatorParameters()

# Table 4 (b): minimum-mass designs and their printed masses [kg]
TABLE4B = np.array([[5.1172e-6, 0.0011, 0.0295], [5.5506e-6, 0.0018, 0.0301], [5.4070e-6, 0.0023, 0.0299]])
TABLE4B_MASS = np.array([0.2903, 0.3578, 0.3945])
# Table 4 R(l) = 0 optima (a1, b1, c1) and their static tip deflections after D1 [m]
R0_OPTIMA = np.array([[5.4130e-6, 0.0011, 0.0300], [5.1172e-6, 0.0011, 0.0295], [7.9813e-6, 0.0017, 0.0259]])
R0_YT = np.array([0.00192, 0.00202, 0.00193])


def test_mass_reproduces_table_4b_within_half_percent():
    np.testing.assert_allclose(objectives.mass(TABLE4B, P), TABLE4B_MASS, rtol=5e-3)


def test_static_tip_deflection_matches_d1_values_at_the_r0_optima():
    np.testing.assert_allclose(objectives.static_tip_deflection(R0_OPTIMA, P), R0_YT, rtol=5e-3)


def test_cycloidal_power_matches_the_rigid_body_formula():
    # rigid slew dphi in T with sine acceleration: max tau*phidot = 3*sqrt(3)/4 * 2 pi J dphi^2 / T^3
    x = np.array([[2e-5, 0.0025, 0.029], [5e-6, 0.001, 0.025]])
    man = P.manoeuvre
    J = x[:, 0] + P.material.density * x[:, 1] * x[:, 2] * P.link.length**3 / 3 + P.tip.mass * P.link.length**2
    rigid = 3 * np.sqrt(3) / 4 * 2 * np.pi * J * man.angle**2 / man.duration**3
    np.testing.assert_allclose(objectives.actuator_power(x, P), rigid, rtol=5e-3)


def test_sigma_omega1_sample_and_first_order_estimates_agree():
    x = np.array([[2e-5, 0.0025, 0.029], [5e-6, 0.0015, 0.027]])
    # independent inputs: omega_1 is nearly linear in each, so the two agree to 5 %
    indep = P.override({"uncertainty.correlation": "independent"})
    s = objectives.sigma_omega1(x, indep, n_samples=4000, seed=1)
    fo = objectives.sigma_omega1(x, indep, method="first-order")
    np.testing.assert_allclose(s, fo, rtol=0.05)
    # with only E uncertain, omega ~ sqrt(E) exactly: sigma_omega1 = omega1 * delta_E / 2
    only_e = P.override({"uncertainty.cov_density": 1e-12, "uncertainty.cov_tip_mass": 1e-12})
    w = objectives.natural_frequencies(x, only_e, n=1)[:, 0]
    fo_e = objectives.sigma_omega1(x, only_e, method="first-order")
    np.testing.assert_allclose(fo_e, w * only_e.uncertainty.cov_youngs_modulus / 2, rtol=1e-4)


def test_evaluate_batches_designs_and_flags_bounds_and_feasibility():
    nominal = [P.hub.inertia, P.link.thickness, P.link.width]  # Table 5 lies outside Table 6
    x = np.array([[2e-5, 0.0025, 0.029], [5e-6, 0.00101, 0.025], nominal])
    o = objectives.evaluate(x, P, sigma_samples=20)
    single = [objectives.evaluate(x[k : k + 1], P, sigma_samples=20) for k in range(3)]
    for name in ("mass", "actuator_power", "omega1", "residual_vibration", "sigma_omega1"):
        np.testing.assert_allclose(getattr(o, name), [getattr(s, name)[0] for s in single], rtol=1e-10)
    assert list(o.within_bounds) == [True, True, False]
    # h = 1.01 mm at b = 25 mm violates y_t <= 2 mm; so does Table 5's b = 20 mm, h = 3 mm
    assert list(o.feasible) == [True, False, False]
    rec = o.records()[1]
    assert rec["constraints"]["h1"] > 0 and rec["feasible"] is False


@pytest.mark.parametrize("bad", [[[1e-5, -0.002, 0.03]], [[np.nan, 0.002, 0.03]], [[1e-5, 0.002]]])
def test_bad_designs_are_clear_errors(bad):
    with pytest.raises(ParameterError):
        objectives.evaluate(bad, P)
