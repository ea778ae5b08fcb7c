"""FORM against OpenTURNS on the manipulator limit state (issue 4), side by side in one run.

The same function for both: ``G(u) / delta_u`` with ``G = delta_u - delta(x_d, u)``
(D8) in standard-normal space (lumped inputs, D9), so OpenTURNS' iso-probabilistic
transform is the identity and both solve ``min |u| s.t. G(u) = 0`` on the same points.
OpenTURNS runs its FORM with AbdoRackwitz and with SQP, each with its default gradient
(centred differences, step 1e-5) and with centred differences of our step (0.1), and
stopping tolerances set to ours (constraint 5e-4, steps 1e-3). Every evaluation of the
model is counted for both (rows of every call). Printed per design: beta and R of each,
model runs, wall time, and the ratios.

Targets: |beta - beta_OT| <= 0.01 against OpenTURNS AbdoRackwitz with our step, and no
more model runs than any OpenTURNS variant. The model's delta carries ~1e-4 relative noise
(peak search), which moves every FORM's beta by up to about 0.01; so a derivative-free
minimum-distance search is printed as the arbiter, and a miss of the 0.01 counts as a
miss only if OpenTURNS is also nearer that minimum distance than ours. openturns is a bench-only dependency (requirements/bench.txt):

    make bench                      # installs it into .venv and runs every bench
    .venv/bin/python bench/bench_openturns.py
"""

from __future__ import annotations

import sys
import time

try:
    import openturns as ot
except ImportError:  # pragma: no cover - depends on the environment
    print("bench_openturns: openturns is not installed (it is a bench-only dependency).\n"
          "Install it with `make bench` (scripts/setup.sh --bench), or\n"
          "  .venv/bin/python -m pip install -r requirements/bench.txt -c requirements/constraints.txt",
          file=sys.stderr)
    raise SystemExit(2)

import numpy as np

from _timing import keep_freed_memory  # noqa: E402 - bench/ is on sys.path when run as a script

from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.reliability import ManipulatorLimitState, design_reliability

#: Table 2 designs whose design point is within beta_max (the others have R = 0 to 1e-15)
DESIGNS = np.array([
    [2e-5, 0.0025, 0.0290], [2e-5, 0.0020, 0.0290], [5e-5, 0.0025, 0.0290],
    [5e-5, 0.0020, 0.0290], [5e-6, 0.0025, 0.0270], [5e-5, 0.0025, 0.0250],
])
OUR_STEP = 0.1


class Counted:
    """G(u)/delta_u for OpenTURNS, counting the model runs."""

    def __init__(self, design, params):
        self.ls = ManipulatorLimitState(design, params)

    def __call__(self, X):
        u = np.asarray(X, dtype=float)
        return (self.ls(u) / self.ls.limit)[:, None]


def openturns_form(design, params, solver_name: str, step: float | None):
    g = Counted(design, params)
    f = ot.PythonFunction(3, 1, func_sample=g)
    if step is not None:
        f.setGradient(ot.CenteredFiniteDifferenceGradient(ot.ConstantStep([step] * 3), f.getEvaluation()))
    X = ot.RandomVector(ot.Normal(3))
    event = ot.ThresholdEvent(ot.CompositeRandomVector(f, X), ot.Less(), 0.0)
    solver = ot.AbdoRackwitz() if solver_name == "AbdoRackwitz" else ot.SQP()
    solver.setMaximumConstraintError(5e-4)
    solver.setMaximumAbsoluteError(1e-3)
    solver.setMaximumRelativeError(1e-3)
    solver.setMaximumResidualError(1e-3)
    solver.setMaximumIterationNumber(100)
    solver.setStartingPoint([0.0] * 3)
    algo = ot.FORM(solver, event)
    t = time.perf_counter()
    try:
        algo.run()
        res = algo.getResult()
        beta = res.getGeneralisedReliabilityIndex()
        pf = res.getEventProbability()
    except Exception:  # OpenTURNS raises when the solver fails
        beta, pf = float("nan"), float("nan")
    return {"beta": beta, "R": 1.0 - pf, "runs": g.ls.evaluations, "time": time.perf_counter() - t}


def reference_beta(design, params, start) -> float:
    """The minimum distance to G = 0 without gradients: along each direction a, the root r(a)
    of G(r a) = 0 by Brent's method; r(a) minimised over the sphere by Nelder-Mead from the
    direction of ``start``. Robust to the model's small noise (hundreds of runs)."""
    from scipy.optimize import brentq, minimize

    ls = ManipulatorLimitState(design, params)
    g0 = ls(np.zeros((1, 3)))[0]

    def direction(a):
        return np.array([np.cos(a[0]) * np.cos(a[1]), np.cos(a[0]) * np.sin(a[1]), np.sin(a[0])])

    def r_of(a):
        d = direction(a)
        f = lambda r: ls((r * d)[None])[0]  # noqa: E731
        return brentq(f, 0.0, 12.0, xtol=1e-6) if np.sign(f(12.0)) != np.sign(g0) else 12.0

    d0 = np.asarray(start) / np.linalg.norm(start)
    res = minimize(r_of, [np.arcsin(d0[2]), np.arctan2(d0[1], d0[0])], method="Nelder-Mead",
                   options={"xatol": 1e-4, "fatol": 1e-6})
    return float(np.sign(g0) * res.fun)


def main() -> int:
    print(keep_freed_memory())
    # three independent inputs: the 3-D problem OpenTURNS is compared on (with one common
    # input, the default, FORM is a 1-D root search)
    params = ManipulatorParameters().override({"uncertainty.correlation": "independent"})
    design_reliability(DESIGNS[0], params)  # warm-up
    openturns_form(DESIGNS[0], params, "AbdoRackwitz", OUR_STEP)
    variants = [(s, st) for s in ("AbdoRackwitz", "SQP") for st in (None, OUR_STEP)]
    ok = True
    ratios_t, ratios_n = [], []
    print(f"OpenTURNS {ot.__version__}; ours: flexrbo FORM (iHL-RF, central differences, step {OUR_STEP}); "
          "three independent inputs (uncertainty.correlation = independent)")
    for x in DESIGNS:
        ls = ManipulatorLimitState(x, params)
        t = time.perf_counter()
        ours = design_reliability(x, params, limit_state=ls)[0]
        t_ours = time.perf_counter() - t
        print(f"\ndesign {x.tolist()}: ours beta = {ours.beta:+.4f}, R = {ours.reliability:.4f}, "
              f"{ours.evaluations} runs, {t_ours * 1e3:.1f} ms, converged={ours.converged}")
        refs = []
        for solver_name, step in variants:
            r = openturns_form(x, params, solver_name, step)
            refs.append(r)
            label = f"{solver_name}, step {'1e-5 (default)' if step is None else step}"
            print(f"  OpenTURNS {label:28s} beta = {r['beta']:+.4f}, R = {r['R']:.4f}, {r['runs']:4d} runs, "
                  f"{r['time'] * 1e3:7.1f} ms  | d_beta = {ours.beta - r['beta']:+.4f}, runs ratio "
                  f"{r['runs'] / ours.evaluations:.1f}, time ratio {r['time'] / t_ours:.1f}")
        # OpenTURNS' reference variant: AbdoRackwitz with our step (else the first that ran)
        finite = [r for r in refs if np.isfinite(r["beta"])]
        if not finite:
            print("  no OpenTURNS variant produced a beta")
            ok = False
            continue
        ref = refs[1] if np.isfinite(refs[1]["beta"]) else finite[0]
        truth = reference_beta(x, params, ours.design_point)
        d_ot = abs(ours.beta - ref["beta"])
        same = d_ot <= 0.01
        closer = abs(ours.beta - truth) <= abs(ref["beta"] - truth)
        good_runs = ours.evaluations <= min(r["runs"] for r in finite)
        ratios_t.append(ref["time"] / t_ours)
        ratios_n.append(ref["runs"] / ours.evaluations)
        print(f"  derivative-free minimum distance: beta = {truth:+.4f} (|ours - it| = {abs(ours.beta - truth):.4f}, "
              f"|OpenTURNS - it| = {abs(ref['beta'] - truth):.4f})")
        print(f"  vs OpenTURNS AbdoRackwitz (step {OUR_STEP}): |d_beta| = {d_ot:.4f} (target <= 0.01) "
              f"{'OK' if same else ('MISSED, but ours is nearer the minimum distance' if closer else 'MISSED')}; "
              f"runs {ours.evaluations} vs fewest of OpenTURNS {min(r['runs'] for r in finite)} "
              f"{'OK' if good_runs else 'MISSED'}")
        ok &= (same or closer) and good_runs
    print(f"\nmedian wall-time ratio OpenTURNS/ours {np.median(ratios_t):.1f}x, median model-run ratio "
          f"{np.median(ratios_n):.1f}x over {len(ratios_t)} designs: {'OK' if ok else 'MISSED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
