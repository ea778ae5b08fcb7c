"""Table 3 as pymoo problems: objectives, senses, constraints, scaling and bad input.

The expected rows are typed from the paper's Table 3 / Eq. (28), not taken from the code.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexrbo_ros.model.parameters import DESIGN_LOWER, DESIGN_UPPER, Limits
from flexrbo_ros.optimisation.problems import (TABLE3, ProblemError, RBDOProblem, problem_spec, to_design,
                                               to_unit)

# problem: (type, [(quantity, sense)], constraints) -- paper Table 3
PAPER_TABLE3 = {
    "I-a": ("I", [("actuator_power", "min")], {"h1", "h2", "reliability"}),
    "I-b": ("I", [("mass", "min")], {"h1", "h2", "reliability"}),
    "I-c": ("I", [("sigma_omega1", "min")], {"h1", "h2", "reliability"}),
    "II-d": ("II", [("actuator_power", "min"), ("reliability", "max")], {"h1", "h2"}),
    "II-e": ("II", [("mass", "min"), ("reliability", "max")], {"h1", "h2"}),
    "II-f": ("II", [("sigma_omega1", "min"), ("reliability", "max")], {"h1", "h2"}),
    "III-g": ("III", [("actuator_power", "min"), ("static_tip_deflection", "min")], {"reliability"}),
    "III-h": ("III", [("actuator_power", "min"), ("omega1", "max")], {"reliability"}),
}


@pytest.mark.parametrize("name", sorted(PAPER_TABLE3))
def test_table3_rows(name):
    rbo_type, objs, cons = PAPER_TABLE3[name]
    d = TABLE3[name].to_dict()
    assert d["type"] == rbo_type
    assert [(o["name"], o["sense"]) for o in d["objectives"]] == objs
    assert set(d["constraints"]) == cons
    assert len(TABLE3) == 8


def test_names_and_bad_bounds():
    assert problem_spec("iid").name == "II-d" and problem_spec("g").name == "III-g"
    assert problem_spec("I-b", 0.33).min_reliability == 0.33
    with pytest.raises(ProblemError, match="unknown problem"):
        problem_spec("IV-x")
    with pytest.raises(ProblemError, match="no bound"):
        problem_spec("II-d", 0.5)
    for bad in (-0.1, 1.5, float("nan"), "x"):
        with pytest.raises(ProblemError, match=r"\[0, 1\]"):
            problem_spec("III-g", bad)


def test_reliability_skipped_only_when_it_cannot_bind():
    assert "reliability" not in problem_spec("I-b", 0.0).required
    assert "reliability" in problem_spec("I-b", 0.01).required
    assert "reliability" in problem_spec("II-e").required
    assert set(problem_spec("III-h", 0.0).required) == {"actuator_power", "omega1"}


def test_unit_cube_maps_to_table6_bounds():
    Z = np.array([[0, 0, 0], [1, 1, 1], [0.5, 0.25, 0.75]])
    X = to_design(Z)
    np.testing.assert_array_equal(X[0], [5e-6, 0.001, 0.025])
    np.testing.assert_allclose(X[1], [5e-5, 0.003, 0.030], rtol=1e-15)
    np.testing.assert_allclose(to_unit(X), Z, atol=1e-12)
    assert np.all((X >= DESIGN_LOWER) & (X <= DESIGN_UPPER * (1 + 1e-15)))


def _stub(values):
    return lambda X: {k: np.full(len(X), v, float) for k, v in values.items()}


def test_signs_and_scaled_constraints():
    lim = Limits()
    q = {"mass": 0.3, "reliability": 0.7, "static_tip_deflection": 0.003, "omega1": 35.0, "actuator_power": 0.1}
    pb = RBDOProblem(problem_spec("II-e"), _stub(q), lim)
    out = pb.evaluate(np.full((2, 3), 0.5), return_as_dictionary=True)
    np.testing.assert_allclose(out["F"], [[0.3, -0.7]] * 2)  # max R -> -R
    # h1 = (0.003 - 0.002) / 0.002, h2 = (70 - 35) / 70
    np.testing.assert_allclose(out["G"], [[0.5, 0.5]] * 2)
    pb = RBDOProblem(problem_spec("III-h", 0.9), _stub(q), lim)
    out = pb.evaluate(np.full((1, 3), 0.5), return_as_dictionary=True)
    np.testing.assert_allclose(out["F"], [[0.1, -35.0]])
    np.testing.assert_allclose(out["G"], [[0.9 - 0.7]])


def test_evaluator_faults_are_one_line_errors():
    spec = problem_spec("II-d")
    pb = RBDOProblem(spec, _stub({"actuator_power": 0.1, "static_tip_deflection": 1e-3, "omega1": 300.0}))
    with pytest.raises(ValueError, match="returned no 'reliability'"):
        pb.evaluate(np.full((1, 3), 0.5))
    pb = RBDOProblem(spec, _stub({"actuator_power": np.nan, "reliability": 0.5, "static_tip_deflection": 1e-3,
                                  "omega1": 300.0}))
    with pytest.raises(ValueError, match="non-finite 'actuator_power' at design"):
        pb.evaluate(np.full((1, 3), 0.5))
    pb = RBDOProblem(spec, lambda X: {k: np.zeros(len(X) + 1) for k in spec.required})
    with pytest.raises(ValueError, match="values of"):
        pb.evaluate(np.full((2, 3), 0.5))


def test_hypervolume_by_hand():
    from flexrbo_ros.optimisation.driver import hypervolume

    ideal, nadir = np.array([1.0, 10.0]), np.array([3.0, 20.0])
    # normalised points (0.2, 0.6), (0.5, 0.3) and a dominated (0.6, 0.7); reference 1.1:
    # (1.1-0.2)(1.1-0.6) + (1.1-0.5)(0.6-0.3) = 0.45 + 0.18
    F = ideal + np.array([[0.2, 0.6], [0.5, 0.3], [0.6, 0.7]]) * (nadir - ideal)
    assert hypervolume(F, ideal, nadir) == pytest.approx(0.63, rel=1e-12)
    assert hypervolume(F[:0], ideal, nadir) == 0.0
    assert hypervolume(np.array([[2.0]]), ideal[:1], nadir[:1]) == pytest.approx(0.6)
    assert hypervolume(np.array([[9.0, 9.0]]) * 10, ideal, nadir) == 0.0  # beyond the reference
