"""The default manoeuvre is in the well-posed regime of D8 (smooth, monotone limit state)
and reproduces the trends of the paper's Table 2."""

import numpy as np

from flexrbo_ros.report.paper_values import TABLE2_DESIGNS

from flexrbo_ros.model.dynamics import tip_vibration
from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.model.uncertainty import standard_normal_samples

P = ManipulatorParameters().override({"uncertainty.correlation": "independent"})  # D9: u = [u_E, u_rho, u_mp]
TABLE2 = TABLE2_DESIGNS


def test_table2_reliabilities_span_the_papers_range_and_rise_with_h_and_b():
    n = 3000
    u = standard_normal_samples(n, 3, seed=11)
    delta = tip_vibration(np.repeat(TABLE2, n, axis=0), P, np.tile(u, (len(TABLE2), 1))).reshape(len(TABLE2), n)
    R = np.mean(delta <= P.limits.vibration, axis=1)
    assert R.min() <= 0.05 and R.max() >= 0.6
    for hi, lo in [(0, 1), (1, 2), (3, 4), (4, 5), (6, 7), (8, 9)]:  # thicker h, same I_m1 and b
        assert R[hi] >= R[lo]
    assert R[3] > R[6]  # wider b at the same h
    assert R[0] > R[8] > R[6]  # b = 29 > 27 > 25 mm at h = 2.5 mm


def test_delta_is_continuous_and_monotone_in_the_dominant_inputs():
    grid = np.linspace(-3, 3, 121)
    d = {}
    for j in range(3):
        u = np.zeros((121, 3))
        u[:, j] = grid
        d[j] = tip_vibration(np.broadcast_to(TABLE2[0], (121, 3)), P, u)
        # continuous: no jump between neighbouring points (0.05 sigma apart)
        assert np.max(np.abs(np.diff(d[j], 2))) < 2e-3 * d[j].mean()
    assert np.all(np.diff(d[0]) < 0)  # stiffer link: less deflection
    # heavier tip mass: more deflection, up to the ripple on the crests: the maximum moves
    # between crests, and its exact value falls by 4.7e-5 (relative) from u_mp = 1.80 to
    # 1.85 (a dense scan of the exact response agrees with the peak search to 7e-7 there)
    assert np.all(np.diff(d[2]) > -1e-4 * d[2][1:]) and np.sum(np.diff(d[2]) > 0) >= 115
    # density moves the feed-forward and the load together: a weak effect
    assert np.ptp(d[1]) < 0.1 * np.ptp(d[0])
