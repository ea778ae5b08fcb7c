"""The paper's qualitative results on this model (Sect. 4, Figs. 9-10), at small scale.

- Type I optima lie on or inside the matching Type II front (Fig. 9): no point of the
  II-e front is beaten by an I-b optimum (the front is the boundary of what any feasible
  design attains), and each I-b optimum is close to the front at its bound R(l).
- Raising R(l) shrinks the Type III fronts (Fig. 10): the bound removes the cheap,
  flexible end, so the hypervolume (fixed normalisation) and the extent fall, and every
  solution meets its bound.

Small populations keep this under ~20 s; the paper-scale runs are in bench/ and the
``flexrbo paper`` report.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexrbo_ros.optimisation import OptimiserSettings, optimise

BOUNDS = (0.33, 0.66)


@pytest.fixture(scope="module")
def front_II_e():
    return optimise("II-e", settings=OptimiserSettings(population=30, generations=30, seed=1))


@pytest.fixture(scope="module")
def optima_I_b():
    return {r: optimise("I-b", min_reliability=r, settings=OptimiserSettings(population=20, generations=30, seed=1))
            for r in BOUNDS}


@pytest.fixture(scope="module")
def fronts_III_g():
    return {r: optimise("III-g", min_reliability=r, settings=OptimiserSettings(population=16, generations=12, seed=1))
            for r in (0.0,) + BOUNDS}


def _front(res, q):
    sols = [s for s in res.solutions if s["feasible"]]
    return np.array([s["reliability"] for s in sols]), np.array([s[q] for s in sols])


def test_type_I_optima_on_or_inside_the_type_II_front(front_II_e, optima_I_b):
    R2, m2 = _front(front_II_e, "mass")
    assert len(R2) >= 10 and R2.min() < 0.05 and R2.max() > 0.95  # the front spans the reliabilities
    for r_l, res in optima_I_b.items():
        (opt,) = res.solutions
        assert opt["feasible"] and opt["reliability"] >= r_l
        R1, m1 = opt["reliability"], opt["mass"]
        # on or inside: some front point is at least as good in both objectives
        # (tolerances: 0.5 % mass, 0.01 reliability, for the finite runs)
        assert np.any((R2 >= R1 - 0.01) & (m2 <= m1 * 1.005)), (r_l, R1, m1)
        # and close to the front at the bound (the paper: "results close to the Pareto front")
        m_front = m2[R2 >= r_l].min()
        assert m1 <= m_front * 1.05, (r_l, m1, m_front)


def test_raising_the_reliability_bound_shrinks_the_type_III_front(fronts_III_g):
    hv, p_min, extent = [], [], []
    for r_l, res in sorted(fronts_III_g.items()):
        assert res.solutions and all(s["feasible"] for s in res.solutions)
        assert min(s["reliability"] for s in res.solutions) >= r_l
        p = np.array([s["actuator_power"] for s in res.solutions])
        hv.append(res.hypervolume)
        p_min.append(p.min())
        extent.append(p.max() - p.min())
    assert hv[0] > hv[1] > hv[2] > 0, hv
    assert p_min[0] < p_min[1] < p_min[2], p_min
    assert extent[0] > extent[2], extent


def test_each_solution_says_whether_its_reliability_analysis_converged(front_II_e, optima_I_b):
    """The flag on every solution is FORM's own verdict for that design, recomputed here."""
    from flexrbo_ros.reliability.limit_state import design_reliability

    for res in (front_II_e, optima_I_b[BOUNDS[0]]):
        X = np.array([s["design"] for s in res.solutions])
        ref = design_reliability(X)
        got = [s["reliability_converged"] for s in res.solutions]
        assert got == [r.converged for r in ref]
        assert [s["reliability"] for s in res.solutions] == pytest.approx([r.reliability for r in ref], abs=1e-12)
