"""The readings study (flexrbo_ros.study.readings): its distances vanish on the paper's
own numbers, its implied spread inverts a lognormal exactly, and a small study runs and
renders every table beside the paper's numbers."""

import numpy as np
from scipy.stats import norm

from flexrbo_ros.model.dynamics import tip_vibration
from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.report.paper_values import TABLE2_DESIGNS
from flexrbo_ros.study import readings as st


def test_the_readings_are_every_combination_and_set_their_options():
    all_ = st.all_readings()
    assert len(set(all_)) == 16 and st.PREVIOUS in all_ and st.Reading.of() in all_
    p = st.Reading("prescribed", "common", "clamped", "residual").params()
    assert (p.manoeuvre.drive, p.uncertainty.correlation, p.hub.frequencies, p.manoeuvre.window) == (
        "prescribed", "common", "clamped", "residual")


def test_distances_are_zero_on_the_papers_own_numbers():
    assert st.table4_distance(st.TABLE4_VALUES) == 0.0
    assert st.table4_shape_distance(st.TABLE4_VALUES) == 0.0
    assert st.relative_error((69.06, 599.41), (69.06, 599.41)) == 0.0
    # Table 4's printed rises of the power: +6.6 % and +9.2 %
    np.testing.assert_allclose(st.rises(st.TABLE4_VALUES)[0], [0.066, 0.092], atol=1e-3)
    # a 10 % error on every mass and sigma value alone gives 6/8 * 0.1
    v = st.TABLE4_VALUES.copy()
    v[3:] *= 1.1
    np.testing.assert_allclose(st.table4_shape_distance(v), 0.075)


def test_implied_spread_inverts_a_lognormal_delta():
    p = ManipulatorParameters()
    d = tip_vibration(TABLE2_DESIGNS, p)
    s = 0.17
    R = norm.cdf((np.log(p.limits.vibration) - np.log(d)) / s)  # lognormal, median d, spread s
    np.testing.assert_allclose(st.implied_spread(p, R), s, rtol=1e-9)


def test_a_small_study_runs_and_renders_beside_the_paper():
    clamped_reading = st.Reading("feedforward", "independent", "clamped", "motion")
    study = st.run_study([st.PREVIOUS, clamped_reading], samples=400,
                         optimise_readings=lambda reading, t2: False)
    today, clamped = study.results
    assert today.table2 is clamped.table2  # the hub condition does not enter delta
    assert today.table4 is None and today.table2.well_posed
    assert clamped.at_paper.h2_violations == 3 and today.at_paper.h2_violations == 0  # Table 4's thin optima
    assert study.nearest().reading == st.PREVIOUS
    text = st.render_markdown(study)
    for printed in ("0.7113", "0.2903", "69.06", "599.41", "4.47"):
        assert printed in text
