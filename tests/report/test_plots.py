"""What the plots must show: the limit delta_u and the measured delta where reliability is
shown, 'no feasible design' where there is none, a GA's progress in its objective's unit,
titles in words. Figures are caught before they are written and their artists read."""

from __future__ import annotations

import csv

import numpy as np
import pytest

import flexrbo_ros.plotting as plotting
from flexrbo_ros.cli.main import main
from flexrbo_ros.model.dynamics import tip_vibration
from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.optimisation import output
from flexrbo_ros.optimisation.driver import GenerationRecord, OptimisationResult, OptimiserSettings
from flexrbo_ros.optimisation.evaluation import EvaluationSettings
from flexrbo_ros.optimisation.problems import problem_spec


@pytest.fixture
def figures(monkeypatch):
    """Every figure save_png is asked to write, kept open for reading."""
    caught = []

    def keep(fig, path):
        caught.append(fig)
        return path

    monkeypatch.setattr(plotting, "save_png", keep)
    monkeypatch.setattr(output, "save_png", keep)
    return caught


def test_peak_in_window_finds_the_largest_magnitude_inside_the_window_only():
    t = np.linspace(0.0, 1.0, 4001)
    u = np.sin(2 * np.pi * t)  # +1 at t = 0.25, -1 at t = 0.75
    assert plotting.peak_in_window(t, u, (0.0, 0.5)) == pytest.approx((0.25, 1.0))
    assert plotting.peak_in_window(t, u, (0.5, 1.0)) == pytest.approx((0.75, -1.0))
    tk, uk = plotting.peak_in_window(t, u, (0.9, 1.0))  # the edge of the window, not the global peak
    assert tk == pytest.approx(0.9) and uk == pytest.approx(np.sin(2 * np.pi * 0.9))


def _labelled(ax, word):
    return [line for line in ax.get_lines() if word in line.get_label()]


def test_simulate_draws_the_limit_and_the_measured_delta(figures, tmp_path, capsys):
    out = tmp_path / "sim"
    assert main(["simulate", "--design", "2e-5", "0.002", "0.029", "--samples", "4", "--fidelity", "linear",
                 "--dt", "1e-3", "--out", str(out)]) == 0
    ax = figures[0].axes[0]
    with open(out / "simulation.csv", newline="") as f:
        u = np.array([float(r["u_tip"]) for r in csv.DictReader(f)])
    limit = [line for line in ax.get_lines() if np.allclose(np.abs(line.get_ydata()), 1.0)]  # +-1 mm
    assert len(limit) == 2 and "limit" in limit[0].get_label()
    (marker,) = _labelled(ax, "at the mean inputs =")
    # the model's delta at the mean inputs (D8), which the sampled history cannot exceed
    delta = 1e3 * tip_vibration(np.array([2e-5, 0.002, 0.029]), ManipulatorParameters())[0]
    assert abs(marker.get_ydata()[0]) == pytest.approx(delta, rel=1e-9)
    assert 1e3 * np.abs(u).max() <= delta * (1 + 1e-12)
    assert f"{delta:.3g} mm" in marker.get_label()


def _result(name, bound, solutions, best=()):
    spec = problem_spec(name, bound)
    history = [GenerationRecord(generation=g, generations=3, evaluations=4 * g, model_runs=0, n_nondominated=1,
                                hypervolume=0.1 * g, best=(best[g - 1],) if best else (), elapsed_s=0.0,
                                evaluation_s=0.0, overhead_s=0.0) for g in (1, 2, 3)]
    n = len(solutions)
    return OptimisationResult(problem=spec, settings=OptimiserSettings(population=4, generations=3),
                              evaluation=EvaluationSettings(), designs=np.zeros((n, 3)), F=np.zeros((n, spec.n_obj)),
                              CV=np.zeros(n), solutions=solutions, history=history, evaluations=12, model_runs=0,
                              elapsed_s=0.0, status="completed", ideal=np.zeros(spec.n_obj), nadir=np.ones(spec.n_obj))


def _solution(power, y_t, reliability, feasible):
    return {"design": [1e-5, 0.002, 0.03], "actuator_power": power, "static_tip_deflection": y_t,
            "reliability": reliability, "feasible": feasible, "constraints": {"reliability": 0.0}}


def _texts(fig):
    return [t.get_text() for ax in fig.axes for t in ax.texts]


def test_a_bound_without_a_feasible_design_says_so(figures):
    front = _result("III-g", 0.0, [_solution(1.0 + k / 10, 0.002 - k / 1e4, 0.5, True) for k in range(5)])
    none = _result("III-g", 1.0, [_solution(1.4, 0.0007, 1 - 1e-7, False)])
    output.plot_fronts_by_bound([front, none], "unused.png")
    output.plot_front(none, "unused.png")
    for fig in figures:
        (text,) = [t for t in _texts(fig) if plotting.NO_FEASIBLE in t]
        assert "R_f = 1 - 1.0e-07 < R(l) = 1" in text
    assert not any(plotting.NO_FEASIBLE in t for t in [t.get_text() for t in figures[0].axes[0].texts])
    assert not figures[1].axes[0].get_xticks().size  # no placeholder range around 0


def test_a_GA_run_shows_its_best_objective_in_its_unit_and_a_title_in_words(figures):
    best = (0.41, 0.38, 0.36)
    output.plot_convergence([_result("I-b", 0.33, [], best=best)], "unused.png")
    ax = figures[0].axes[0]
    assert ax.get_ylabel() == "best feasible mass m [kg]" and "hypervolume" not in ax.get_ylabel()
    np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), best)
    title = ax.get_title()
    assert "s.t." not in title and "subject to" in title and "2 mm" in title and "70 rad/s" in title


def test_an_NSGA_run_shows_its_hypervolume_explained(figures):
    output.plot_convergence([_result("II-d", None, [])], "unused.png")
    ax = figures[0].axes[0]
    assert "hypervolume" in ax.get_ylabel() and "reference point 1.1" in ax.get_title()
