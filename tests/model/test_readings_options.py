"""The paper's other readings as options: a hub that follows the slew exactly
(``manoeuvre.drive = prescribed``) and one standard normal variable for E, rho and m_p
(``uncertainty.correlation = common``, Eq. 19 literally), checked against independent
truths: the analytic slew, the root bending moment of Euler-Bernoulli beam theory, the
rigid-body power, perfect correlation and a Gauss-Hermite quadrature over xi."""

import numpy as np
import pytest

from flexrbo_ros.model import objectives as obj
from flexrbo_ros.model.dynamics import build_system, hub_torque, linear_response, tip_vibration
from flexrbo_ros.model.fem import hermite
from flexrbo_ros.model.nonlinear_response import integrate
from flexrbo_ros.model.parameters import ManipulatorParameters, ParameterError
from flexrbo_ros.model.section import second_moment
from flexrbo_ros.model.uncertainty import UncertaintyModel, standard_normal_samples

INDEPENDENT = ManipulatorParameters().override({"uncertainty.correlation": "independent"})  # u = [u_E, u_rho, u_mp]
PRESCRIBED = INDEPENDENT.override({"manoeuvre.drive": "prescribed"})
COMMON = ManipulatorParameters().override({"uncertainty.correlation": "common"})  # explicit, whatever the default
DESIGNS = np.array([[2e-5, 0.0025, 0.029], [5e-6, 0.001, 0.025], [5e-5, 0.002, 0.027]])
#: Table 4(c)'s three designs
TABLE4C = np.array([[7.9813e-6, 0.0017, 0.0259], [4.2563e-5, 0.0030, 0.0259], [3.6548e-5, 0.0028, 0.0280]])


def slew(profile: str, t, a: float = 1.0, T: float = 1.0):
    """The rest-to-rest slew by hand: angle [rad] and rate [rad/s] (held at a after T)."""
    t = np.asarray(t, float)
    s = np.minimum(t, T) / T
    if profile == "cycloidal":
        angle = a * (s - np.sin(2 * np.pi * s) / (2 * np.pi))
        rate = a / T * (1 - np.cos(2 * np.pi * s))
    else:  # bang-bang: constant +-4a/T^2 over the two halves
        angle = np.where(s < 0.5, 2 * a * s**2, a * (1 - 2 * (1 - s) ** 2))
        rate = np.where(s < 0.5, 4 * a * s / T, 4 * a * (1 - s) / T)
    return angle, np.where(t < T, rate, 0.0)


@pytest.mark.parametrize("profile", ["cycloidal", "bang-bang"])
def test_prescribed_hub_angle_equals_the_slew_at_every_step(profile):
    p = PRESCRIBED.override({"manoeuvre.profile": profile})
    system = build_system(DESIGNS, p)
    nl = integrate(system)  # every step of the nonlinear integrator
    angle, rate = slew(profile, nl.t)
    np.testing.assert_allclose(nl.phi, np.broadcast_to(angle, nl.phi.shape), rtol=0, atol=1e-12)
    np.testing.assert_allclose(nl.phid, np.broadcast_to(rate, nl.phid.shape), rtol=0, atol=1e-12)
    lin = linear_response(system).evaluate(nl.t, hub=True)  # the closed form at the same times
    np.testing.assert_allclose(lin["phi"], np.broadcast_to(angle, nl.phi.shape), rtol=0, atol=1e-12)
    np.testing.assert_allclose(lin["phid"], np.broadcast_to(rate, nl.phid.shape), rtol=0, atol=1e-12)


def _torque_minus_root_moment(n_elements: int) -> float:
    """max |tau - I_m1 phi'' + EI y''(0)| / max |tau - I_m1 phi''| over the manoeuvre."""
    p = PRESCRIBED.override({"link.n_elements": n_elements})
    x = DESIGNS[0]
    r = integrate(build_system(x[None], p), keep_states=True, nonlinear=False)
    accel = np.gradient(r.phid[0], r.t)
    _, B = hermite(np.array([0.0]), p.link.length / n_elements)  # curvature at the clamp
    curvature = B[0, 2] * r.q[0, :, 1] + B[0, 3] * r.q[0, :, 2]
    ei = p.material.youngs_modulus * second_moment(x[1], x[2], p.link.section)
    link_torque = r.tau[0] - x[0] * accel
    inner = slice(2, -2)  # the finite-difference phi'' is one-sided at the ends and at T
    jump = np.abs(r.t - p.manoeuvre.duration) < 2 * (r.t[1] - r.t[0])
    err = np.abs(link_torque + ei * curvature)[inner][~jump[inner]]
    return float(err.max() / np.abs(link_torque).max())


def test_prescribed_torque_is_the_hub_inertia_plus_the_root_bending_moment():
    # the link's angular momentum about the hub changes by the moment its clamp transmits,
    # EI y''(0) (the shear force passes through the axis): tau - I_m1 phi'' = -EI y''(0, t)
    errors = [_torque_minus_root_moment(n) for n in (4, 8, 16)]
    assert errors[0] < 2e-3
    assert errors[1] < errors[0] / 4 and errors[2] < errors[1] / 4  # converges with the FE mesh


def test_prescribed_torque_tends_to_the_rigid_body_balance_of_a_stiff_link():
    # tau -> J phi'' with J = I_m1 + rho A L^3 / 3 + m_p L^2 (by hand) as the link stiffens;
    # what remains is the first mode that the cycloid's initial jerk excites, whose torque
    # amplitude goes as 1 / omega_1, i.e. E^(-1/2)
    dev = []
    stiffness = (1e12, 1e13)
    for E in stiffness:
        p = PRESCRIBED.override({"material.youngs_modulus": E})
        system = build_system(DESIGNS, p)
        t = np.linspace(0.0, 1.0, 801)
        tau = hub_torque(system, linear_response(system), t)
        I_m, h, b = DESIGNS.T
        J = I_m + p.material.density * b * h * p.link.length**3 / 3 + p.tip.mass * p.link.length**2
        accel = 2 * np.pi * np.sin(2 * np.pi * t)  # cycloidal 1 rad in 1 s
        dev.append(np.max(np.abs(tau - J[:, None] * accel), axis=1) / np.max(np.abs(tau), axis=1))
    assert np.all(dev[1] < 1.5e-2)
    np.testing.assert_allclose(dev[1] / dev[0], np.sqrt(stiffness[0] / stiffness[1]), rtol=0.1)


def test_prescribed_power_of_a_stiff_link_is_the_rigid_cycloid_power():
    # rigid cycloid: max J phi'' phi' = 3 sqrt(3) / 4 * 2 pi J a^2 / T^3; the elastic part
    # falls as E^(-1/2) (above)
    I_m, h, b = DESIGNS.T
    J = I_m + PRESCRIBED.material.density * b * h / 3 + PRESCRIBED.tip.mass
    rigid = 3 * np.sqrt(3) / 4 * 2 * np.pi * J
    err = [obj.actuator_power(DESIGNS, PRESCRIBED.override({"material.youngs_modulus": E})) / rigid - 1
           for E in (1e12, 1e13)]
    assert np.all(np.abs(err[1]) < 1.5e-2)
    np.testing.assert_allclose(err[1] / err[0], np.sqrt(0.1), rtol=0.15)


def test_prescribed_linear_and_nonlinear_paths_agree():
    u = standard_normal_samples(8, 3, seed=4)
    x = np.repeat(DESIGNS, len(u), axis=0)
    uu = np.tile(u, (len(DESIGNS), 1))
    lin = tip_vibration(x, PRESCRIBED, uu)
    nl = tip_vibration(x, PRESCRIBED, uu, fidelity="nonlinear")
    np.testing.assert_allclose(nl, lin, rtol=3e-3)
    system = build_system(DESIGNS, PRESCRIBED)
    r = integrate(system)
    np.testing.assert_allclose(r.tau, hub_torque(system, linear_response(system), r.t),
                               rtol=0, atol=3e-3 * np.abs(r.tau).max())


def test_prescribed_payload_loads_the_link():
    # the feed-forward torque slows a heavier payload and nearly cancels its load (D7); a
    # prescribed hub does not, so the payload's 20 % enters delta
    grid = np.linspace(-2, 2, 9)
    u = np.zeros((9, 3))
    u[:, 2] = grid
    ff = tip_vibration(np.broadcast_to(DESIGNS[0], (9, 3)), INDEPENDENT.override({"manoeuvre.drive": "feedforward"}), u)
    pr = tip_vibration(np.broadcast_to(DESIGNS[0], (9, 3)), PRESCRIBED, u)
    slope_ff = np.polyfit(grid, np.log(ff), 1)[0]
    slope_pr = np.polyfit(grid, np.log(pr), 1)[0]
    assert slope_pr > 5 * abs(slope_ff) and slope_pr > 0.05


def test_common_inputs_are_one_variable_perfectly_correlated():
    model = UncertaintyModel(COMMON)
    assert model.dim == 1 and model.names == ["xi"]
    u = standard_normal_samples(500, 1, seed=2)
    names, values = model.physical(u)
    assert names == ["youngs_modulus", "density", "tip_mass"]
    np.testing.assert_allclose(np.corrcoef(values.T), np.ones((3, 3)), atol=1e-12)
    rel = values / np.array([7e10, 2700.0, 0.1]) - 1
    np.testing.assert_allclose(rel, u * np.array([0.05, 0.05, 0.20]), atol=1e-12)  # Eq. 19


@pytest.mark.parametrize("hub", ["free", "clamped"])
def test_common_sigma_omega1_matches_gauss_hermite_quadrature(hub):
    p = COMMON.override({"hub.frequencies": hub})
    xi, w = np.polynomial.hermite_e.hermegauss(40)
    w = w / np.sqrt(2 * np.pi)
    omega = obj.natural_frequencies(np.repeat(TABLE4C, len(xi), axis=0), p, np.tile(xi[:, None], (3, 1)), n=1)
    omega = omega.reshape(3, len(xi))
    mean = omega @ w
    sigma = np.sqrt(((omega - mean[:, None]) ** 2) @ w)
    np.testing.assert_allclose(obj.sigma_omega1(TABLE4C, p, n_samples=20000, seed=0), sigma, rtol=1e-2)
    np.testing.assert_allclose(obj.sigma_omega1(TABLE4C, p, n_samples=100, seed=0), sigma, rtol=6e-2)


@pytest.mark.parametrize("domain", ["element", "link"])
def test_common_fields_share_their_coefficients_and_the_tip_mass_takes_the_tip_value(domain):
    p = COMMON.override({"uncertainty.field_domain": domain})
    model = UncertaintyModel(p, "field")
    n = model.n_fields * p.uncertainty.n_kl
    assert model.dim == n
    u = standard_normal_samples(50, n, seed=3)
    props = model.properties(DESIGNS[:1], u)
    x = DESIGNS[0]
    e_field = props.ei / (p.material.youngs_modulus * second_moment(x[1], x[2], p.link.section)) - 1
    rho_field = props.rho_a / (p.material.density * x[1] * x[2]) - 1
    np.testing.assert_allclose(e_field / 0.05, rho_field / 0.05, atol=1e-9)  # one field H(x)
    indep = UncertaintyModel(p.override({"uncertainty.correlation": "independent"}), "field")
    uu = np.hstack([u, u, np.zeros((50, 1))])  # the same coefficients for E and rho, independently
    np.testing.assert_allclose(indep.properties(DESIGNS[:1], uu).ei, props.ei, rtol=1e-13)
    L = p.link.length
    last = model.mesh.n_elements - 1
    if domain == "element":
        basis = model.kl.eigenfunctions(np.array([[L / model.mesh.n_elements]])) * np.sqrt(model.kl.eigenvalues)
        H_tip = u[:, last * p.uncertainty.n_kl:] @ basis[0, 0]
    else:
        basis = model.kl.eigenfunctions(np.array([[L]])) * np.sqrt(model.kl.eigenvalues)
        H_tip = u @ basis[0, 0]
    np.testing.assert_allclose(props.tip_mass, p.tip.mass * (1 + 0.2 * H_tip), rtol=1e-12)


def test_the_options_reach_every_path_and_bad_values_are_one_line_errors():
    for key, bad in (("manoeuvre.drive", "servo"), ("uncertainty.correlation", "full")):
        with pytest.raises(ParameterError, match=key.split(".")[1]):
            ManipulatorParameters().override({key: bad})
    with pytest.raises(ParameterError, match="prescribed needs a slew profile"):
        ManipulatorParameters().override({"manoeuvre.drive": "prescribed", "manoeuvre.profile": "sampled",
                                          "manoeuvre.torque_times": [0.0, 1.0], "manoeuvre.torque_samples": [1.0, 0.0]})
    # the defaults (docs/decisions.md): feed-forward torque, one xi for the three inputs
    p = ManipulatorParameters()
    assert (p.manoeuvre.drive, p.uncertainty.correlation) == ("feedforward", "common")
    assert "drive = 'feedforward'" in ManipulatorParameters.__doc__ and "correlation = 'common'" in ManipulatorParameters.__doc__
