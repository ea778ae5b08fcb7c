"""Nonlinear integrator (Eq. 9): energy conservation, work balance, agreement with the
exact linear modal solution."""

import numpy as np
import pytest

from flexrbo_ros.model import manoeuvre as mv
from flexrbo_ros.model.dynamics import build_system, linear_response, tip_vibration
from flexrbo_ros.model.modal import modes
from flexrbo_ros.model.nonlinear_response import MidpointIntegrator, integrate
from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.model.uncertainty import standard_normal_samples

PARAMS = ManipulatorParameters().override({"uncertainty.correlation": "independent"})  # u = [u_E, u_rho, u_mp]
DESIGNS = np.array([[2e-5, 0.0025, 0.029], [5e-6, 0.001, 0.025], [5e-5, 0.002, 0.027]])


def test_free_vibration_conserves_energy_over_manoeuvre_and_window():
    system = build_system(DESIGNS, PARAMS)
    md = modes(system.matrices)
    integ = MidpointIntegrator(system, 2.5e-4)
    q, v = integ.zeros()
    v[:, 0] = 2.0  # spinning hub (centrifugal and Coriolis terms active)
    shape = md.shapes[:, :, 1] + 0.3 * md.shapes[:, :, 2]
    q += 2e-3 * shape / np.abs(shape[:, [system.matrices.mesh.tip_index]])
    e0 = integ.energy(q, v)
    n = int(round(sum(mv.window(PARAMS.manoeuvre)) / integ.dt))
    drift = 0.0
    for _ in range(n):
        q, v = integ.step(q, v, np.zeros(len(DESIGNS)))
        drift = max(drift, np.max(np.abs(integ.energy(q, v) / e0 - 1)))
    assert drift < 1e-3


def test_energy_equals_work_of_the_torque_during_the_slew():
    """Work-energy balance: E(t) = sum tau (phi_{k+1} - phi_k) from rest (D6 terms on)."""
    system = build_system(DESIGNS, PARAMS)
    integ = MidpointIntegrator(system, 2.5e-4)
    t_mid = (np.arange(int(round(PARAMS.manoeuvre.duration / integ.dt))) + 0.5) * integ.dt
    tau = mv.torque(PARAMS.manoeuvre, t_mid, system.torque_scale)
    q, v = integ.zeros()
    work = np.zeros(len(DESIGNS))
    for k in range(len(t_mid)):
        q1, v = integ.step(q, v, tau[:, k])
        work += tau[:, k] * (q1[:, 0] - q[:, 0])
        q = q1
    energy = integ.energy(q, v)
    assert np.all(work > 0)
    np.testing.assert_allclose(energy, work, rtol=1e-3)


def test_nonlinear_delta_agrees_with_exact_linear_within_one_percent():
    u = standard_normal_samples(20, 3, seed=3)
    x = np.repeat(DESIGNS, len(u), axis=0)
    uu = np.tile(u, (len(DESIGNS), 1))
    lin = tip_vibration(x, PARAMS, uu, fidelity="linear")
    nl = tip_vibration(x, PARAMS, uu, fidelity="nonlinear")
    np.testing.assert_allclose(nl, lin, rtol=1e-2)


def test_linearised_integration_converges_to_the_exact_modal_solution():
    system = build_system(DESIGNS[:1], PARAMS)
    exact = linear_response(system)
    errors = []
    for dt in (1e-3, 5e-4, 2.5e-4, 1.25e-4):
        r = integrate(system, dt=dt, t_end=0.3, nonlinear=False)
        ref = exact.evaluate(r.t)["u"]
        errors.append(np.max(np.abs(r.u - ref)) / np.max(np.abs(ref)))
    errors = np.array(errors)
    assert np.all(np.diff(errors) < 0)
    assert errors[1] / errors[0] < 0.45  # second order while the stepped modes are resolved
    assert errors[-1] < 2e-3


def test_refined_peak_matches_a_dense_scan_of_the_exact_response():
    rng = np.random.default_rng(0)
    designs = np.column_stack([rng.uniform(5e-6, 5e-5, 40), rng.uniform(1e-3, 3e-3, 40), rng.uniform(0.025, 0.03, 40)])
    system = build_system(designs, PARAMS, standard_normal_samples(40, 3, seed=1))
    resp = linear_response(system)
    t0, t1 = mv.window(PARAMS.manoeuvre)
    delta, t_peak = resp.peak_abs_tip(t0, t1)
    t = np.linspace(t0, t1, 300001)  # 5 us: ~12 points per period of the highest FE mode
    u = np.abs(resp.evaluate(t)["u"])
    brute = np.max(u, axis=1)
    # the search refines the peak of the resolved modes; the highest FE modes add a ripple
    # of ~1e-5 relative that it does not chase
    np.testing.assert_allclose(delta, brute, rtol=1e-4)
    # the top is flat (ringing on a slow peak): its time is ill-conditioned, its value is not
    np.testing.assert_allclose(t_peak, t[np.argmax(u, axis=1)], atol=1e-3)
    # the coarse grid alone (what the refinement improves on) is much worse
    coarse = np.max(u[:, ::2000], axis=1)
    assert np.max(np.abs(coarse / brute - 1)) > 10 * np.max(np.abs(delta / brute - 1))


def test_bad_time_step_is_a_clear_error():
    system = build_system(DESIGNS[:1], PARAMS)
    with pytest.raises(ValueError, match="time step"):
        MidpointIntegrator(system, -1.0)


@pytest.mark.parametrize("damping", [{"damping.kind": "modal", "damping.zeta": 0.02},
                                     {"damping.kind": "rayleigh", "damping.beta": 4e-5}])
def test_damped_integration_matches_the_exact_damped_modal_solution(damping):
    params = PARAMS.override(damping)
    system = build_system(DESIGNS[:2], params)
    exact = linear_response(system)
    r = integrate(system, dt=1.25e-4, nonlinear=False)
    ref = exact.evaluate(r.t)["u"]
    assert np.max(np.abs(r.u - ref)) < 3e-3 * np.max(np.abs(ref))
    # after the slew the residual decays: the last 0.2 s are far below the undamped residual
    undamped = linear_response(build_system(DESIGNS[:2], PARAMS)).evaluate(r.t)["u"]
    late = r.t > 1.3
    assert np.all(np.max(np.abs(ref[:, late]), axis=1) < np.max(np.abs(undamped[:, late]), axis=1))


@pytest.mark.parametrize("fidelity, n", [("linear", 30), ("nonlinear", 8)])
def test_delta_of_a_sample_does_not_depend_on_the_rest_of_the_batch(fidelity, n):
    """A service answering one design must give what a population call gives for it
    (and a population split among workers what it gives in one process)."""
    rng = np.random.default_rng(5)
    designs = np.column_stack([rng.uniform(5e-6, 5e-5, n), rng.uniform(1e-3, 3e-3, n), rng.uniform(0.025, 0.03, n)])
    u = standard_normal_samples(n, 3, seed=2)
    together = tip_vibration(designs, PARAMS, u, fidelity=fidelity)
    alone = np.array([tip_vibration(designs[i : i + 1], PARAMS, u[i : i + 1], fidelity=fidelity)[0] for i in range(n)])
    np.testing.assert_array_equal(together, alone)


@pytest.mark.parametrize("damping", [{"damping.kind": "modal", "damping.zeta": 0.02},
                                     {"damping.kind": "rayleigh", "damping.beta": 4e-5}])
def test_closed_form_hub_rate_and_actuator_power_match_the_linearised_integration(damping):
    # the actuator power's hub rate (LinearResponse.hub_rate) against an independent truth:
    # the FE system integrated in time (linearised midpoint rule, second order in dt; with
    # damping, because undamped kHz modes need dt ~ 1e-6 to be resolved)
    from flexrbo_ros.model.objectives import actuator_power

    params = PARAMS.override(damping)
    system = build_system(DESIGNS, params)
    exact = linear_response(system)
    errors = []
    for dt in (5e-4, 2.5e-4, 1.25e-4):
        r = integrate(system, dt=dt, t_end=params.manoeuvre.duration, nonlinear=False)
        rate = exact.hub_rate(r.t)
        errors.append(np.max(np.abs(r.phid - rate)) / np.max(np.abs(rate)))
    assert errors[-1] < 1e-3 and errors[2] < errors[1] < errors[0]
    # f1 = max tau * phi' over the slew, from the integrated states at the finest step
    tau = mv.torque(params.manoeuvre, r.t, system.torque_scale)
    np.testing.assert_allclose(actuator_power(DESIGNS, params), np.max(tau * r.phid, axis=1), rtol=2e-3)


@pytest.mark.parametrize("profile", ["cycloidal", "bang-bang"])
def test_undamped_hub_rate_is_the_derivative_of_the_hub_angle(profile):
    # undamped: the rate against a central difference of the closed-form hub angle (a
    # separate formula: phi sums eta, the rate sums eta'), and against the general evaluator
    params = PARAMS.override({"manoeuvre.profile": profile})
    exact = linear_response(build_system(DESIGNS, params))
    t = np.linspace(0.01, params.manoeuvre.duration + 0.2, 333)
    h = 1e-7
    fd = (exact.evaluate(t + h, hub=True)["phi"] - exact.evaluate(t - h, hub=True)["phi"]) / (2 * h)
    rate = exact.hub_rate(t)
    seg_ends = np.array([s.t0 for s in mv.segments(params.manoeuvre)])
    away = np.min(np.abs(t[:, None] - seg_ends[None, :]), axis=1) > 10 * h  # phi'' jumps there
    np.testing.assert_allclose(fd[:, away], rate[:, away], rtol=0, atol=1e-6 * np.max(np.abs(rate)))
    np.testing.assert_allclose(rate, exact.evaluate(t, hub=True)["phid"], rtol=0, atol=1e-13)
