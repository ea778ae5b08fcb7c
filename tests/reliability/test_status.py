"""Statuses and messages: every status of each family is reached by a problem built to end
there, comes back as its enum (an int, the same number in JSON) and says so with its own
template of the family's message table.

Truths: the documented status numbers (FormResult / SamplingResult docstrings, the JSON
``status`` field) and, per status, a limit state whose outcome is known: a linear one
converges; a period-2 HL-RF cycle hits max_iterations; two points are not one stencil; NaN
everywhere; a plane rippled with kinks, on which the line search zig-zags until it fails;
a constant; a ripple below the stationarity tolerance; a design point at beta = 15 beyond
beta_max = 8; for sampling, NaN in a tenth of the samples, all weights underflowing at
|center| = 100 and too few failures for a coefficient of variation of 0.1.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from flexrbo_ros.reliability import FormStatus, SamplingStatus, form, importance_sampling, monte_carlo
from flexrbo_ros.reliability.status import FORM_MESSAGES, SAMPLING_MESSAGES, SAMPLING_PHRASES


def test_the_status_numbers_are_the_documented_ones():
    assert [(s.name, int(s)) for s in FormStatus] == [
        ("CONVERGED", 0), ("MAX_ITERATIONS", 1), ("BUDGET", 2), ("NON_FINITE", 3), ("LINE_SEARCH", 4),
        ("ZERO_GRADIENT", 5), ("STALLED", 6), ("BEYOND_BETA_MAX", 7)]
    assert [(s.name, int(s)) for s in SamplingStatus] == [
        ("CONVERGED", 0), ("NON_FINITE", 3), ("NOT_INFORMATIVE", 4), ("COV_ABOVE_MAX", 5)]
    assert set(FORM_MESSAGES) == set(FormStatus) and set(SAMPLING_MESSAGES) == set(SamplingStatus)


def _template_pattern(template: str) -> str:
    """A regular expression matching the template filled with any fields."""
    return ".*".join(re.escape(part) for part in re.split(r"\{[^}]*\}", template))


def yang_cubic(u):
    return (10.0 + 5.0 * u[:, 0]) ** 3 + (9.9 + 5.0 * u[:, 1]) ** 3 - 18.0


def rippled(u):
    """3 - a.u with kinks of height up to 6e-3 every 0.04 in u_2 and u_3."""
    return 3.0 - u @ np.array([1.0, 0.4, -0.3]) + 3e-3 * (np.abs(np.sin(80.0 * u[:, 1])) + np.abs(np.sin(104.0 * u[:, 2])))


def noisy_parab(u):
    return 3.0 - u[:, 0] - 0.5 * u[:, 1] ** 2 + 1e-7 * np.sin(3e4 * u[:, 0] + 1.0) * np.sin(3e4 * u[:, 1] + 2.0)


FORM_CASES = {  # status: (g, dim, options)
    FormStatus.CONVERGED: (lambda u: 2.0 - u[:, 0], 2, {}),
    FormStatus.MAX_ITERATIONS: (yang_cubic, 2, dict(method="hlrf", max_iterations=50)),
    FormStatus.BUDGET: (yang_cubic, 2, dict(max_evaluations=2)),
    FormStatus.NON_FINITE: (lambda u: np.full(len(u), np.nan), 2, {}),
    FormStatus.LINE_SEARCH: (rippled, 3, dict(fd_scheme="central", fd_step=0.1, tol=5e-4, stationarity_tol=3e-3,
                                              step_tol=1e-3, speculative=True, g_scale=1.0)),
    FormStatus.ZERO_GRADIENT: (lambda u: np.ones(len(u)), 2, {}),
    FormStatus.STALLED: (noisy_parab, 2, dict(u0=np.array([0.0, 0.5]), stationarity_tol=1e-12)),
    FormStatus.BEYOND_BETA_MAX: (lambda u: 20.0 - u[:, 0] - 0.02 * u[:, 0] ** 2, 2, dict(beta_max=8.0)),
}


@pytest.mark.parametrize("status", list(FormStatus))
def test_every_form_status_is_reached_with_its_own_message(status):
    g, dim, options = FORM_CASES[status]
    r = form(g, dim, **options)
    assert r.status is status and isinstance(r.status, int)
    assert r.converged == (status == FormStatus.CONVERGED)
    assert re.fullmatch(_template_pattern(FORM_MESSAGES[status]), r.message), r.message
    assert json.loads(json.dumps(r.to_dict(history=False)))["status"] == int(status)
    assert "{" not in r.message  # every field was filled


def _sampling_cases():
    def holes(u):
        v = 2.0 - u[:, 0]
        v[::10] = np.nan
        return v

    return {
        SamplingStatus.CONVERGED: lambda: monte_carlo(lambda u: 0.5 - u[:, 0], 2, 4000, seed=1),
        SamplingStatus.NON_FINITE: lambda: monte_carlo(holes, 2, 1000, seed=1),
        SamplingStatus.NOT_INFORMATIVE: lambda: importance_sampling(lambda u: 100.0 - u[:, 0], 2, [100.0, 0.0], 500),
        SamplingStatus.COV_ABOVE_MAX: lambda: monte_carlo(lambda u: 3.0 - u[:, 0], 2, 1000, seed=1),
    }


@pytest.mark.parametrize("status", list(SamplingStatus))
def test_every_sampling_status_is_reached_with_its_own_message(status):
    r = _sampling_cases()[status]()
    assert r.status is status and isinstance(r.status, int)
    assert r.converged == (status == SamplingStatus.CONVERGED)
    # the estimate is a phrase of its own: expanded, so that CONVERGED ("{estimate}") is checked too
    template = SAMPLING_MESSAGES[status].replace("{estimate}", SAMPLING_PHRASES["estimate"])
    assert re.fullmatch(_template_pattern(template), r.message), r.message
    assert json.loads(json.dumps(r.to_dict(history=False), allow_nan=True))["status"] == int(status)
    if status == SamplingStatus.NOT_INFORMATIVE:
        assert math.isnan(r.ci95[0])
