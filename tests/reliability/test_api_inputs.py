"""Bad input to the Python API is one clear ValueError at the call that got it, never a
deep traceback, a silently ignored option or a wrong answer; and the options that are
accepted do what they say.

Truths: the API's documented contract (option names, seed types, shapes), and for a
switched-off uncertain input the definition of the importance factors (alpha_i = 0 for a
variable that G does not depend on).
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from flexrbo_ros.model.dynamics import tip_vibration
from flexrbo_ros.model.parameters import ManipulatorParameters, ParameterError, Uncertainty
from flexrbo_ros.optimisation.driver import optimise
from flexrbo_ros.reliability import (ManipulatorLimitState, design_reliability, form, importance_sampling,
                                     monte_carlo)

D = np.array([2e-5, 0.0025, 0.029])
#: the three inputs of D9 as three variables, u = [u_E, u_rho, u_mp]
IND = ManipulatorParameters().override({"uncertainty.correlation": "independent"})


def linear(u):
    return 2.0 - u[:, 0]


def one_line(exc: pytest.ExceptionInfo) -> str:
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize("seed", ["a", -1, 1.5, True, b"1"])
@pytest.mark.parametrize("call", [
    lambda s: monte_carlo(linear, 2, 50, seed=s),
    lambda s: monte_carlo(linear, 2, 50, seed=s, sampling="random"),
    lambda s: importance_sampling(linear, 2, [2.0, 0.0], 50, seed=s),
    lambda s: form(linear, 2, multistart=2, seed=s),
])
def test_a_bad_seed_is_one_value_error(call, seed):
    with pytest.raises(ValueError, match="seed") as exc:
        call(seed)
    one_line(exc)


def test_valid_seeds_of_every_kind_give_the_same_draws():
    a = monte_carlo(linear, 2, 200, seed=7)
    for s in (np.int64(7), np.random.SeedSequence(7), np.random.default_rng(7)):
        b = monte_carlo(linear, 2, 200, seed=s)
        assert b.failure_probability == a.failure_probability


def test_objectives_refuse_a_negative_seed():
    from flexrbo_ros.model.objectives import evaluate

    with pytest.raises(ValueError, match="seed must be >= 0"):
        evaluate(D, seed=-1)


def test_form_names_an_unknown_option_and_shows_its_options():
    with pytest.raises(ValueError, match="unknown option tol2") as exc:
        form(linear, 2, tol2=1e-3)
    assert "stationarity_tol" in one_line(exc)
    params = inspect.signature(form).parameters
    assert params["tol"].default == 1e-4 and params["fd_scheme"].default == "forward"


def test_form_refuses_a_non_finite_start():
    with pytest.raises(ValueError, match="u0 must be finite"):
        form(linear, 2, u0=[np.nan, 0.0])


@pytest.mark.parametrize("method, options, match", [
    ("lhs", {"sample": 100}, "method 'lhs' takes no option sample"),
    ("mcs", {"max_evaluations": 10}, "max_evaluations: FORM, for methods form and is"),
    ("form", {"bogus": 1}, "unknown option bogus"),
    ("is", {"bogus": 1}, "unknown option bogus"),
])
def test_design_reliability_refuses_options_its_method_does_not_use(method, options, match):
    with pytest.raises(ValueError, match=match) as exc:
        design_reliability(D, method=method, **options)
    one_line(exc)


def test_design_reliability_passes_form_options_through():
    r = design_reliability(D, IND, max_evaluations=12)[0]  # 3 variables: 12 runs are 1.7 iterations
    assert r.evaluations <= 12 and not r.converged and r.status == 2


@pytest.mark.parametrize("call, match", [
    (lambda: tip_vibration([[2e-5, -0.0025, 0.029]]), "must be > 0"),
    (lambda: tip_vibration([[2e-5, np.nan, 0.029]]), "finite"),
    (lambda: tip_vibration([[2e-5, 0.0025]]), r"shape \(K, 3\)"),
    (lambda: tip_vibration(D, {"link": 1}), "params must be ManipulatorParameters"),
    (lambda: tip_vibration(D, None, foo=1), "unknown linear model option foo"),
    (lambda: tip_vibration(D, None, fidelity="nonlinear", points_per_period=3),
     "unknown nonlinear model option points_per_period"),
    (lambda: tip_vibration(D, IND, np.array([[np.inf, 0.0, 0.0]])), "must be finite"),
    (lambda: ManipulatorLimitState(D, IND)(np.array([[0.0, np.nan, 0.0]])), "must be finite"),
    (lambda: ManipulatorLimitState(D, model_options={"foo": 1}), "unknown linear model option foo"),
    (lambda: ManipulatorLimitState([D, D], IND)(np.zeros((2, 3)), np.array([0.9, 1.9])), "integer design indices"),
    (lambda: ManipulatorLimitState([D, D], IND)(np.zeros((2, 3)), np.array([True, False])), "integer design indices"),
])
def test_the_model_entry_points_check_their_input(call, match):
    with pytest.raises(ValueError, match=match) as exc:
        call()
    one_line(exc)


def test_tip_vibrations_own_options_pass_through_the_limit_state():
    one = design_reliability(D)[0]
    for opts in ({"threads": 1}, {"chunk": 64}, {"points_per_period": 8.0}):
        assert design_reliability(D, model_options=opts)[0].reliability == one.reliability


@pytest.mark.parametrize("name", ["evaluate", "natural_frequencies", "sigma_omega1", "mass", "static_tip_deflection",
                                  "actuator_power"])
def test_the_objectives_default_and_check_their_parameters(name):
    from flexrbo_ros.model import objectives

    fn = getattr(objectives, name)
    with pytest.raises(ParameterError, match="params must be ManipulatorParameters") as exc:
        fn([D], {"hub": {}})
    one_line(exc)
    a, b = fn([D], None), fn([D], ManipulatorParameters())
    if name == "evaluate":
        a, b = a.omega1, b.omega1
    np.testing.assert_array_equal(a, b)


def test_tip_vibration_defaults_its_parameters():
    assert tip_vibration(D, None)[0] == tip_vibration(D, ManipulatorParameters())[0]


def test_a_switched_off_input_has_no_importance():
    P = ManipulatorParameters(uncertainty=Uncertainty(cov_youngs_modulus=0.0, correlation="independent"))
    ls = ManipulatorLimitState(D, P)
    u = np.random.default_rng(0).standard_normal((4, 3))
    v = u.copy()
    v[:, 0] = 5.0  # u_E no longer matters at all
    np.testing.assert_array_equal(ls(u), ls(v))
    r = design_reliability(D, P, beta_max=None)[0]
    assert r.importance_factors[0] == 0.0 and abs(np.linalg.norm(r.importance_factors) - 1) < 1e-12


def test_nothing_uncertain_is_refused():
    with pytest.raises(ParameterError, match="at least one cov must be > 0"):
        Uncertainty(cov_youngs_modulus=0.0, cov_density=0.0, cov_tip_mass=0.0)


def test_parameter_groups_must_have_their_type():
    with pytest.raises(ParameterError, match="material must be a Material"):
        ManipulatorParameters(material={"density": 1.0})


@pytest.mark.parametrize("kwargs, match", [
    ({"settings": {"population": 10}}, "settings must be of type OptimiserSettings"),
    ({"evaluation": {"method": "form"}}, "evaluation must be of type EvaluationSettings"),
    ({"min_reliability": "0.5"}, "minimum reliability must be a number"),
])
def test_optimise_checks_its_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        optimise("I-a", **kwargs)


def test_importance_sampling_says_when_its_weights_underflow():
    """P_f = Phi(-100) is below the smallest double: every hit's weight underflows, so the
    estimate 0 carries no information (it said "2000 failures ... (more samples)")."""
    r = importance_sampling(lambda u: 100.0 - u[:, 0], 3, [100.0, 0.0, 0.0], 2000)
    assert r.failure_probability == 0.0 and not r.converged and r.status == 4
    assert all(np.isnan(r.ci95)) and "underflow" in r.message and "more samples" not in r.message


def test_the_model_package_exports_its_entry_points():
    import flexrbo_ros.model as m
    from flexrbo_ros.model import ManipulatorParameters as MP, evaluate, tip_vibration as tv

    assert MP is ManipulatorParameters and tv is tip_vibration
    assert m.objectives.evaluate is evaluate and "tip_vibration" in dir(m)
    with pytest.raises(AttributeError):
        m.no_such_name


def test_importance_sampling_spread_does_not_underflow_before_its_estimate():
    """At |center| = 30 the squared weights underflow (w^2 < 1e-308) while P_f = 4.9e-198
    does not: the interval had zero width and the estimate said converged."""
    r = importance_sampling(lambda u: 30.0 - u[:, 0], 2, [30.0, 0.0], 1000, seed=0)
    assert 0 < r.ci95[0] < r.failure_probability < r.ci95[1]
    assert 0.1 < r.coefficient_of_variation < 1 and not r.converged and r.status == 5


@pytest.mark.parametrize("options, match", [
    ({"max_evaluations": 2.5}, "max_evaluations must be an integer"),
    ({"max_evaluations": "5"}, "max_evaluations must be an integer"),
    ({"multistart": 1.5}, "multistart must be an integer"),
    ({"max_iterations": True}, "max_iterations must be an integer"),
    ({"fd_step": "a"}, "fd_step must be a number"),
    ({"tol": float("nan")}, "tol must be positive and finite"),
    ({"multistart": 2, "multistart_scale": -1.0}, "multistart_scale must be positive"),
])
def test_form_options_are_checked_not_truncated(options, match):
    with pytest.raises(ValueError, match=match) as exc:
        form(linear, 2, **options)
    one_line(exc)


def test_design_reliability_names_form_method():
    with pytest.raises(ValueError, match="form_method must be 'ihlrf' or 'hlrf'"):
        design_reliability(D, form_method="x")
    assert design_reliability(D, form_method="hlrf")[0].method == "hlrf"


def test_an_empty_call_of_the_limit_state_is_empty():
    assert ManipulatorLimitState([D, D], IND).delta(np.empty((0, 3)), []).shape == (0,)


def test_the_limit_states_form_options_reproduce_design_reliability():
    ls = ManipulatorLimitState(D)
    alone = form(ls.for_design(0), ls.dim, **ls.form_options)
    assert alone.reliability == design_reliability(D)[0].reliability and alone.converged
