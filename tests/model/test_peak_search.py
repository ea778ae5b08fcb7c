"""The peak search of the linear model (D8, ``LinearResponse.peak_abs_tip``) against an
independent dense reference (tests/model/dense_peak.py): worst and mean error over
random rows of both uncertainty modes, rows where the accelerating and braking peaks
compete, other manoeuvres and damping, and a sample's independence of its batch."""

from __future__ import annotations

import numpy as np
import pytest

from dense_peak import dense_peak, exact_tip
from flexrbo_ros.model import manoeuvre as mv
from flexrbo_ros.model.dynamics import build_system, linear_response
from flexrbo_ros.model.parameters import DESIGN_LOWER, DESIGN_UPPER, ManipulatorParameters, ParameterError
from flexrbo_ros.model.uncertainty import UncertaintyModel
from flexrbo_ros.report.paper_values import TABLE2_DESIGNS

P = ManipulatorParameters().override({"uncertainty.correlation": "independent"})  # u = [u_E, u_rho, u_mp]
WINDOW = mv.window(P.manoeuvre)


def random_rows(n: int, seed: int, uncertainty: str = "lumped", params=P):
    """Designs uniform inside Table 6's bounds with standard-normal inputs u ~ N(0, I)."""
    rng = np.random.default_rng(seed)
    X = DESIGN_LOWER + (DESIGN_UPPER - DESIGN_LOWER) * rng.random((n, 3))
    return X, rng.standard_normal((n, UncertaintyModel(params, uncertainty).dim))


def response(X, U, uncertainty="lumped", params=P):
    return linear_response(build_system(X, params, U, uncertainty))


@pytest.fixture(scope="module", params=["lumped", "field"])
def random_case(request):
    resp = response(*random_rows(200, 11, request.param), request.param)
    return resp, resp.peak_abs_tip(*WINDOW), dense_peak(resp, *WINDOW)


def test_delta_matches_the_dense_reference_over_200_random_rows(random_case):
    resp, (delta, t), (ref, t_ref) = random_case
    rel = delta / ref - 1
    # an exact value of |u_tip| at a time inside the window: never above the maximum
    assert rel.max() <= 1e-12
    # measured: 9e-8 at worst, 4e-9 on average (the search it replaced: 1.2e-4 and 6e-6)
    assert -rel.min() < 1e-6 and -rel.mean() < 5e-8
    np.testing.assert_allclose(np.abs(exact_tip(resp, np.arange(len(t)), t[:, None]))[:, 0], delta, rtol=1e-12)
    assert np.all((t >= WINDOW[0]) & (t <= WINDOW[1]))
    # the top of the peak is flat (ringing on a slow crest): the time is close, not exact
    assert np.max(np.abs(t - t_ref)) < 1e-4


def test_a_coarser_scan_is_measurably_worse(random_case):
    # the scan's resolution is what makes the result precise (a check that the accuracy
    # test above can fail): an eighth of the scan points is many times worse
    resp, (delta, _), (ref, _) = random_case
    coarse = resp.peak_abs_tip(*WINDOW, local_points=16)[0]
    assert np.max(1 - coarse / ref) > 10 * np.max(1 - delta / ref)


def _swaps(design, n=41):
    """Tip-mass inputs u_mp on a line where the maximum moves between the accelerating
    peak (t < T/2) and the braking peak (t > T/2), bisected until both peaks are within
    about 1e-7 of each other: a list of (u_left, u_right) brackets."""
    u = np.zeros((n, 3))
    u[:, 2] = np.linspace(-3, 3, n)
    half = P.manoeuvre.duration / 2
    side = dense_peak(response(np.tile(design, (n, 1)), u), *WINDOW, points=30_001)[1] > half
    out = []
    for i in np.nonzero(side[1:] != side[:-1])[0][:2]:
        a, b = u[i, 2], u[i + 1, 2]
        for _ in range(12):
            m = 0.5 * (a + b)
            s = dense_peak(response(design[None], np.array([[0.0, 0.0, m]])), *WINDOW, points=30_001)[1][0] > half
            a, b = (m, b) if s == side[i] else (a, m)
        out.append((a, b))
    return out


def test_competing_accelerating_and_braking_peaks():
    rows_x, rows_u = [], []
    for design in TABLE2_DESIGNS[[0, 8]]:
        for a, b in _swaps(design):
            for um in (a - 3e-3, a - 1e-3, a, b, b + 1e-3, b + 3e-3):  # peaks 2e-7 to 3e-5 apart
                rows_x.append(design)
                rows_u.append([0.0, 0.0, um])
    assert len(rows_x) >= 12  # the designs do have swaps on this line
    resp = response(np.array(rows_x), np.array(rows_u))
    ref, t_ref = dense_peak(resp, *WINDOW)
    delta, t = resp.peak_abs_tip(*WINDOW)
    half = P.manoeuvre.duration / 2
    assert np.any(t_ref < half) and np.any(t_ref > half)  # both peaks win somewhere
    # both peaks are nearly equal at every row: the other peak is within 1e-4 ...
    first = dense_peak(resp, WINDOW[0], half)[0]
    second = dense_peak(resp, half, WINDOW[1])[0]
    assert np.max(np.abs(first / second - 1)) < 1e-4
    # ... and the search finds the higher one to its tolerance
    np.testing.assert_allclose(delta, ref, rtol=2e-6)


def _sampled_torque(n=40):
    """A sampled torque [N m] close to the default slew's (``n`` linear segments)."""
    J = float(mv.rigid_inertia(2e-5, P.material.density * 0.0025 * 0.029, P.tip.mass, P.link.length))
    t = np.linspace(0.0, 1.0, n + 1)
    tau = J * 2 * np.pi * np.sin(2 * np.pi * t)
    return {"manoeuvre.profile": "sampled", "manoeuvre.torque_times": tuple(t), "manoeuvre.torque_samples": tuple(tau)}


RIPPLE = {"search_modes": 8, "points_per_period": 128.0, "candidates": 8}  # docs/model.md


@pytest.mark.parametrize("override, options", [
    ({"damping.kind": "modal", "damping.zeta": 0.02}, {}),
    ({"damping.kind": "rayleigh", "damping.beta": 4e-5, "manoeuvre.window": "residual"}, {}),
    (_sampled_torque(), {}),
    # windows whose maximum is set by the beating of several modes need the options
    # docs/model.md gives for them (with the defaults: errors of several per cent)
    ({"manoeuvre.profile": "bang-bang"}, RIPPLE),
    ({"manoeuvre.window": "residual"}, RIPPLE),
], ids=["modal-damping", "rayleigh-residual", "sampled-40", "bang-bang", "residual"])
def test_other_manoeuvres_and_damping_match_the_dense_reference(override, options):
    params = P.override(override)
    window = mv.window(params.manoeuvre)
    resp = response(*random_rows(30, 5, params=params), params=params)
    ref = dense_peak(resp, *window)[0]
    delta = resp.peak_abs_tip(*window, **options)[0]
    rel = delta / ref - 1
    assert rel.max() <= 1e-12 and -rel.min() < 1e-6


def test_a_samples_delta_does_not_depend_on_its_batch():
    # designs from the whole box and beyond (coarse grids of different lengths and block
    # counts in one call); each row's search uses only its own grid and fixed-shape
    # matrix products, so it gives the same bits alone, in uneven chunks or in the batch
    X, U = random_rows(150, 3)
    X[:10, 1] *= 3.0  # stiffer links: higher first modes, longer grids
    resp = response(X, U)
    together = resp.peak_abs_tip(*WINDOW)
    alone = [response(X[i:i + 1], U[i:i + 1]).peak_abs_tip(*WINDOW) for i in range(0, 150, 7)]
    chunks = [response(X[a:b], U[a:b]).peak_abs_tip(*WINDOW) for a, b in ((0, 3), (3, 64), (64, 150))]
    np.testing.assert_array_equal(np.array([x[0][0] for x in alone]), together[0][::7])
    np.testing.assert_array_equal(np.concatenate([c[0] for c in chunks]), together[0])
    np.testing.assert_array_equal(np.concatenate([c[1] for c in chunks]), together[1])


@pytest.mark.parametrize("option, value", [("points_per_period", 2.0), ("points_per_period", "8"),
                                           ("search_modes", 0), ("candidates", 1.5), ("local_points", 2),
                                           ("candidates", True), ("local_points", [64])])
def test_bad_search_options_are_one_line_errors(option, value):
    resp = response(*random_rows(2, 0))
    with pytest.raises(ParameterError, match=f"peak-search option {option} must be") as exc:
        resp.peak_abs_tip(*WINDOW, **{option: value})
    assert "\n" not in str(exc.value)
