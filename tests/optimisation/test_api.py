"""The optimisation layer as a Python user builds on it: a problem of their own, and a
result object with scipy-like status fields.

Truths: the problem's definition (objective names, constraint set) and the final report's
own per-solution quantities, computed by the model independently of pymoo's F.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.optimisation.driver import OptimiserSettings, optimise
from flexrbo_ros.optimisation.problems import ProblemError, ProblemSpec

MY = dict(name="my-mass", rbo_type="I", objectives=("mass",), operational_constraints=True,
          reliability_constraint=True, description="min mass s.t. R_f >= 0.9", min_reliability=0.9)


@pytest.mark.parametrize("change, match", [
    ({"objectives": ("omega2",)}, "unknown objective 'omega2'"),
    ({"objectives": "mass"}, "non-empty tuple"),
    ({"objectives": ()}, "non-empty tuple"),
    ({"objectives": ("mass", "mass")}, "repeat"),
    ({"rbo_type": "IV"}, "rbo_type must be"),
    ({"reliability_constraint": False}, "min_reliability needs reliability_constraint"),
    ({"operational_constraints": "yes"}, "must be True or False"),
])
def test_a_problem_of_ones_own_is_checked(change, match):
    with pytest.raises(ProblemError, match=match):
        ProblemSpec(**{**MY, **change})


def test_a_problem_of_ones_own_runs_and_its_result_reads_like_scipys():
    res = optimise(ProblemSpec(**MY), settings=OptimiserSettings(population=12, generations=4, seed=2))
    assert res.status == "completed" and res.success == res.feasible
    assert res.message.startswith("completed after 4 generations (48 designs evaluated)")
    # objectives: natural signs, the final report's own values
    np.testing.assert_allclose(res.objectives[:, 0], [s["mass"] for s in res.solutions], rtol=1e-12)
    assert all(s["reliability"] >= 0.9 for s in res.solutions if s["feasible"])


def test_objectives_undo_pymoos_sign_for_maximised_quantities():
    res = optimise("II-d", settings=OptimiserSettings(population=8, generations=2, seed=1))
    np.testing.assert_allclose(res.objectives[:, 1], [s["reliability"] for s in res.solutions], rtol=1e-12, atol=0)
    assert np.all(res.F[:, 1] == -res.objectives[:, 1])


def test_the_parameters_help_lists_every_field():
    doc = ManipulatorParameters.__doc__
    for group, value in ManipulatorParameters().to_dict().items():
        assert f"    {group} (" in doc
        for name in value:
            assert f"        {name} = " in doc
    assert "youngs_modulus = 70000000000.0  (E [Pa])" in doc


@pytest.mark.parametrize("n", [3, 6, 7, 11, 45])
def test_a_summary_shows_at_most_show_solutions_spread_over_the_front(n):
    from dataclasses import replace

    from flexrbo_ros.optimisation import OptimiserSettings, optimise

    res = optimise("II-d", settings=OptimiserSettings(population=6, generations=1, seed=1))
    d = res.solutions[0]["design"]
    sols = [dict(res.solutions[0], design=[(k + 1) * 1e-6, d[1], d[2]]) for k in range(n)]  # k in its I_m1
    lines = replace(res, solutions=sols).summary(show=6).splitlines()[1:]
    assert len(lines) == min(n, 6)
    shown = [round(float(line.split("x_d=[")[1].split()[0]) * 1e6) - 1 for line in lines]
    assert shown[0] == 0 and shown[-1] == n - 1 and shown == sorted(set(shown))  # the ends, in order, no repeat
