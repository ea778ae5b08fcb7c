"""I-b with R(l) = 0 against the minimum mass derived by hand from the constraints.

With R(l) = 0 the reliability bound cannot bind, h2 (omega_1 >= 70 rad/s) is far from
active (omega_1 is several hundred rad/s, D4), so I-b is: minimise
``m = rho L b h + 2 I_m1 / r^2 + m_p`` (D2) subject to ``y_t = f_t L^3 / (3 E I) <= y_u``
(D3) with ``I = b h (b^2 + h^2) / 12`` (D1). Mass grows with I_m1, so I_m1 = 5e-6. The
deflection bound is ``I >= I* = f_t L^3 / (3 E y_u)``; at a fixed area ``A = b h``,
``I = A (b^2 + h^2) / 12`` grows with b (b > h), so the least area meets I* at the widest
section b = 0.030 m, and h solves ``b h (b^2 + h^2) / 12 = I*``.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from flexrbo_ros.optimisation import OptimiserSettings, optimise

# paper Table 5 / Table 6 / D1-D3, typed here
E, RHO, L, R_HUB, M_TIP, F_T, Y_U = 7.0e10, 2700.0, 1.0, 0.01, 0.1, 1.0, 0.002
I_HUB_MIN, H_BOUNDS, B_MAX = 5e-6, (0.001, 0.003), 0.030


def _h_for(b: float) -> float:
    i_star = F_T * L**3 / (3 * E * Y_U)
    return brentq(lambda h: b * h * (b * b + h * h) / 12 - i_star, 1e-5, 0.01, xtol=1e-15)


def analytic_minimum() -> tuple[float, np.ndarray]:
    h = _h_for(B_MAX)
    assert H_BOUNDS[0] <= h <= H_BOUNDS[1]
    return RHO * L * B_MAX * h + 2 * I_HUB_MIN / R_HUB**2 + M_TIP, np.array([I_HUB_MIN, h, B_MAX])


def test_analytic_minimum_is_at_the_widest_section():
    # the area needed for the deflection bound falls with b over the whole range
    bs = np.linspace(0.025, 0.030, 11)
    areas = [b * _h_for(b) for b in bs]
    assert np.all(np.diff(areas) < 0)
    m, x = analytic_minimum()
    assert m == pytest.approx(0.2856, abs=1e-4)  # the notes' hand check "about 0.286 kg"
    assert x[1] == pytest.approx(1.057e-3, rel=1e-3)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_I_b_reaches_the_analytic_minimum_mass(seed):
    m_star, x_star = analytic_minimum()
    res = optimise("I-b", min_reliability=0.0, settings=OptimiserSettings(seed=seed))  # paper: 45 x 100
    assert res.status == "completed" and res.evaluations == 45 * 100
    (sol,) = res.solutions
    assert sol["feasible"] and sol["constraints"]["h1"] <= 0 and sol["constraints"]["h2"] < 0
    assert sol["mass"] >= m_star * (1 - 1e-9)  # nothing feasible is lighter
    assert sol["mass"] <= m_star * 1.005  # within 0.5 %
    np.testing.assert_allclose(sol["design"], x_star, rtol=0.05)
    # the paper's GA stopped at 0.2903 kg; a converged GA does better
    assert sol["mass"] < 0.2903
