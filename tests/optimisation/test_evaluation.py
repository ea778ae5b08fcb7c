"""The in-process evaluator: same numbers as the model's all-in-one evaluation, only what a
problem needs, and the Type II shortcut (no R_f for designs violating h1/h2) changes
nothing in the search."""

from __future__ import annotations

import io

import numpy as np
import pytest

from flexrbo_ros.model import objectives
from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.optimisation import EvaluationSettings, InProcessEvaluator, OptimiserSettings, optimise, problem_spec
from flexrbo_ros.optimisation.problems import REPORTED
from flexrbo_ros.reliability.limit_state import design_reliability

X = np.array([[2e-5, 0.0025, 0.029], [5e-6, 0.0010, 0.027], [4e-5, 0.0020, 0.030]])


def test_values_match_the_model_and_reliability_libraries():
    p = ManipulatorParameters()
    ev = InProcessEvaluator(problem_spec("II-d"), p, EvaluationSettings(), quantities=REPORTED)
    got = ev(X)
    ref = objectives.evaluate(X, p)
    for q in ("mass", "actuator_power", "sigma_omega1", "static_tip_deflection", "omega1"):
        np.testing.assert_allclose(got[q], getattr(ref, q), rtol=1e-12, err_msg=q)
    np.testing.assert_array_equal(got["reliability"], [r.reliability for r in design_reliability(X, p)])
    assert ev.model_runs == sum(r.evaluations for r in design_reliability(X, p))


def test_only_what_the_problem_needs():
    ev = InProcessEvaluator(problem_spec("I-b", 0.0))
    assert set(ev(X)) == {"mass", "static_tip_deflection", "omega1"}
    assert ev.model_runs == 0


def test_type_II_skip_of_infeasible_reliability_changes_nothing():
    s = OptimiserSettings(population=12, generations=4, seed=2)
    spec = problem_spec("II-e")
    fast = InProcessEvaluator(spec)
    full = InProcessEvaluator(spec, skip_infeasible_reliability=False)
    a = optimise(spec, settings=s, evaluator=fast)
    b = optimise(spec, settings=s, evaluator=full)
    assert fast.model_runs < full.model_runs  # the first generation has infeasible (thin) designs
    np.testing.assert_array_equal(a.designs, b.designs)
    np.testing.assert_array_equal(a.F, b.F)
    assert a.solutions == b.solutions


def test_bad_settings_are_one_line_errors():
    for kw, msg in [({"method": "xyz"}, "reliability method"), ({"samples": 1, "method": "lhs"}, "samples"),
                    ({"sigma_samples": 1}, "sigma_samples"), ({"uncertainty": "foo"}, "uncertainty")]:
        with pytest.raises(ValueError, match=msg):
            EvaluationSettings(**kw)
    with pytest.raises(ValueError, match="unknown quantities"):
        InProcessEvaluator(problem_spec("I-a"), quantities=("speed",))(X)


def test_progress_bar_on_a_terminal_and_log_lines_elsewhere():
    """A terminal gets one self-overwriting line; a log file or pipe gets plain lines: the
    first generation, then at most one per log_every_s, and the last (it got nothing, so
    a long run logged to a file was silent for its whole length)."""
    from flexrbo_ros.cli.optimise import ProgressBar

    class Tty(io.StringIO):
        def isatty(self):
            return True

    seen = []
    optimise("I-b", settings=OptimiserSettings(population=8, generations=3), progress=seen.append)
    tty, pipe, every = Tty(), io.StringIO(), io.StringIO()
    bars = ProgressBar("I-b", tty), ProgressBar("I-b", pipe), ProgressBar("I-b", every, log_every_s=0.0)
    for rec in seen:
        for bar in bars:
            bar(rec)
    assert tty.getvalue().count("\r") == 3 and "gen 3/3" in tty.getvalue() and "best" in tty.getvalue()
    assert "\r" not in pipe.getvalue() and pipe.getvalue().splitlines() == [
        line for line in pipe.getvalue().splitlines() if line.startswith("I-b gen ")]
    assert [line.split()[2] for line in pipe.getvalue().splitlines()] == ["1/3", "3/3"]
    assert [line.split()[2] for line in every.getvalue().splitlines()] == ["1/3", "2/3", "3/3"]
    assert [r.generation for r in seen] == [1, 2, 3] and [r.evaluations for r in seen] == [8, 16, 24]
