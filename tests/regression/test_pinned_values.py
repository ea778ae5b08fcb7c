"""Results pinned bit for bit: a FORM, field FORM, LHS, MCS and IS answer, the Table 1
objectives of three designs and an II-d front (45 x 5 generations, seed 1).

The values in ``pinned_values.json`` were computed by the code before the redesign of
issue 14, whose promise is that the same requests and seeds give the same bits. A
change that moves any of them on purpose (a model or method change) regenerates the
file with ``python tests/regression/test_pinned_values.py --write`` and says why in its
commit; a refactor never does.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

PINNED = Path(__file__).with_name("pinned_values.json")
OBJECTIVES = ("mass", "actuator_power", "sigma_omega1", "static_tip_deflection", "omega1", "omega2",
              "residual_vibration")


def _hex(v) -> str:
    return float(v).hex()


def _reliability_record(r) -> dict:
    d = {"beta": _hex(r.beta), "failure_probability": _hex(r.failure_probability),
         "evaluations": int(r.evaluations), "status": int(r.status), "converged": bool(r.converged)}
    if r.design_point is not None:
        d["design_point"] = [_hex(v) for v in r.design_point]
    return d


def reliability_values(designs) -> dict:
    from flexrbo_ros.model.parameters import ManipulatorParameters
    from flexrbo_ros.reliability.limit_state import design_reliability

    p = ManipulatorParameters()
    X = np.array(designs)
    runs = {"form": (X, dict(method="form")),
            "form_field": (X[:1], dict(method="form", uncertainty="field")),
            "lhs": (X[:2], dict(method="lhs", samples=3000, seed=3)),
            "mcs": (X[:1], dict(method="mcs", samples=2000, seed=5)),
            "is": (X[:1], dict(method="is", samples=500, seed=2))}
    return {name: [_reliability_record(r) for r in design_reliability(x, p, **kw)] for name, (x, kw) in runs.items()}


def objective_values(designs) -> dict:
    from flexrbo_ros.model import objectives
    from flexrbo_ros.model.parameters import ManipulatorParameters

    o = objectives.evaluate(np.array(designs), ManipulatorParameters())
    return {k: [_hex(v) for v in getattr(o, k)] for k in OBJECTIVES}


def front_values(population: int = 45, generations: int = 5, seed: int = 1) -> dict:
    from flexrbo_ros.optimisation.driver import OptimiserSettings, optimise

    res = optimise("II-d", settings=OptimiserSettings(population=population, generations=generations, seed=seed))
    return {"population": population, "generations": generations, "seed": seed,
            "designs": [[_hex(v) for v in row] for row in res.designs],
            "F": [[_hex(v) for v in row] for row in res.F],
            "evaluations": int(res.evaluations), "model_runs": int(res.model_runs),
            "hypervolume": [_hex(h.hypervolume) for h in res.history]}


@pytest.fixture(scope="module")
def pinned() -> dict:
    return json.loads(PINNED.read_text())


def test_reliability_answers_are_pinned(pinned):
    got = reliability_values(pinned["designs"])
    for name in got:
        assert got[name] == pinned[name], name


def test_objectives_are_pinned(pinned):
    assert objective_values(pinned["designs"]) == pinned["objectives"]


def test_II_d_front_is_pinned(pinned):
    ref = pinned["II-d"]
    assert front_values(ref["population"], ref["generations"], ref["seed"]) == ref


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    designs = [[2e-5, 0.0025, 0.029], [5e-6, 0.0020, 0.027], [4e-5, 0.0015, 0.026]]
    data = {"designs": designs, **reliability_values(designs), "objectives": objective_values(designs),
            "II-d": front_values()}
    PINNED.write_text(json.dumps(data, indent=1) + "\n")
