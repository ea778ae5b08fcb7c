"""Warm starts of FORM (issue 18): what they save and how far they move the reliability.

A warm start begins a design's FORM analysis at the design point of the nearest design
already analysed in the same run (``InProcessEvaluator(warm_start=True)``; off by default).
FORM's own tolerance on beta of a converged result is ``beta_tolerance`` (its stopping
tests: ``|u*| stationarity_tol + tol delta_u / |grad G(u*)|``); a warm and a cold result
agree when they differ by less than the sum of their two tolerances.

1. Table 2's ten designs, analysed in order, each warm-started from the nearest one before
   it, against cold starts and against MCS (Latin hypercube, 15,000 samples): per design
   R_f, |delta beta| against the tolerance, model runs; and |R_FORM - R_MCS| <= 0.03.
2. II-d (45 x 100): a cold and a warm run end to end (wall time, model runs), and every
   design the warm run analysed, analysed cold too: how many agree, how many differ beyond
   the tolerance (and whether the warm one then found a design point nearer the origin,
   the one FORM looks for), max |delta R_f|; the same on the warm run's final front.

    python bench/bench_warm_start.py [--generations 100]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from _timing import keep_freed_memory  # bench/ is on sys.path when run as a script

MCS_AGREEMENT = 0.03  #: Table 2's |R_FORM - R_MCS| target (issue 18)


def agreement(label: str, X, beta_w, cold, tol_w, params) -> tuple[int, int]:
    """Print how the warm results (``beta_w``, their tolerances ``tol_w``) agree with ``cold``."""
    from scipy.special import ndtr

    from flexrbo_ros.reliability.limit_state import ManipulatorLimitState, beta_tolerance

    b_cold = np.array([r.beta for r in cold])
    band = beta_tolerance(ManipulatorLimitState(X, params), cold) + tol_w
    both = np.isfinite(band)
    off = both & (np.abs(beta_w - b_cold) > band)
    nearer = off & (np.abs(beta_w) < np.abs(b_cold))
    dR = np.abs(ndtr(beta_w) - ndtr(b_cold))
    print(f"  {label}: {both.sum()} of {len(X)} converged both ways; {off.sum()} differ beyond FORM's tolerance "
          f"({nearer.sum()} of them at a design point nearer the origin); max |delta R_f| {np.nanmax(dR[both]):.2e} "
          f"(p99 {np.quantile(dR[both], 0.99):.1e}), over all designs {np.nanmax(dR):.2e}")
    return int(off.sum()), int(nearer.sum())


def table2(params) -> bool:
    from flexrbo_ros.optimisation.evaluation import WarmStarts
    from flexrbo_ros.report.paper_values import TABLE2_DESIGNS as X
    from flexrbo_ros.reliability.limit_state import ManipulatorLimitState, beta_tolerance, design_reliability

    print("1. Table 2's designs, each warm-started from the nearest one analysed before it")
    cold = design_reliability(X, params)
    warm, starts = [], WarmStarts()
    for k in range(len(X)):
        u0 = starts.starts(X[k:k + 1])
        r = design_reliability(X[k:k + 1], params, **({} if u0 is None else {"u0": u0}))[0]
        warm.append(r)
        if r.converged:
            starts.add(X[k:k + 1], r.design_point[None])
    mcs = design_reliability(X, params, method="lhs", samples=15000, seed=0)
    ls = ManipulatorLimitState(X, params)
    tol_c, tol_w = beta_tolerance(ls, cold), beta_tolerance(ls, warm)
    for x, c, w, m, a, b in zip(X, cold, warm, mcs, tol_c, tol_w):
        print(f"  {x}: R_f cold {c.reliability:.4f} warm {w.reliability:.4f} MCS {m.reliability:.4f}; |delta beta| "
              f"{abs(c.beta - w.beta):.1e} (tolerance {a + b:.1e}); runs {c.evaluations} / {w.evaluations}")
    worst = max(max(abs(c.reliability - m.reliability), abs(w.reliability - m.reliability))
                for c, w, m in zip(cold, warm, mcs))
    agreement("Table 2", X, np.array([r.beta for r in warm]), cold, tol_w, params)
    runs = sum(r.evaluations for r in cold), sum(r.evaluations for r in warm)
    ok = worst <= MCS_AGREEMENT
    print(f"  model runs cold {runs[0]}, warm {runs[1]} ({runs[1] / runs[0]:.2f}x: Table 2's designs are far apart); "
          f"max |R_FORM - R_MCS| {worst:.4f} (target <= {MCS_AGREEMENT}) {'met' if ok else 'NOT met'}")
    return ok


def iid(params, generations: int) -> None:
    from flexrbo_ros.optimisation import evaluation
    from flexrbo_ros.optimisation.driver import OptimiserSettings, optimise
    from flexrbo_ros.optimisation.problems import problem_spec
    from flexrbo_ros.reliability.limit_state import ManipulatorLimitState, beta_tolerance, design_reliability

    spec = problem_spec("II-d")
    seen = []

    class Recording(evaluation.InProcessEvaluator):
        def compute(self, X, want, skip):
            out = super().compute(X, want, skip)
            if self.warm_start:
                seen.append((X, out["beta"]))
            return out

    print(f"2. II-d (45 x {generations}): a cold and a warm run")
    runs = {}
    for warm in (False, True):
        evaluation.DESIGN_CACHE.clear()
        t = time.perf_counter()
        runs[warm] = res = optimise(spec, settings=OptimiserSettings(generations=generations),
                                    evaluator=Recording(spec, warm_start=warm))
        print(f"  {'warm' if warm else 'cold'}: {time.perf_counter() - t:6.2f} s end to end, {res.model_runs} model runs, "
              f"hypervolume {res.hypervolume:.6f}")
    X = np.vstack([x for x, _ in seen])
    beta = np.concatenate([b for _, b in seen])
    done = np.isfinite(beta)  # (the designs violating h1/h2 are not analysed)
    X, beta = X[done], beta[done]
    cold = design_reliability(X, params)
    # a warm result's own tolerance taken as its cold twin's (the same design, a nearby u*)
    agreement("every design the warm run analysed", X, beta, cold, beta_tolerance(ManipulatorLimitState(X, params), cold),
              params)
    print(f"  model runs of those analyses: cold {sum(r.evaluations for r in cold)}, warm run {runs[True].model_runs}")
    front = runs[True].designs
    r_warm = np.array([s["reliability"] for s in runs[True].solutions])
    dR = np.abs(r_warm - np.array([r.reliability for r in design_reliability(front, params)]))
    print(f"  the warm run's front ({len(front)} designs): max |R_f warm - R_f cold| {dR.max():.2e}, median {np.median(dR):.1e}")


def main(argv=None) -> int:
    from flexrbo_ros.model.parameters import ManipulatorParameters

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generations", type=int, default=100)
    args = ap.parse_args(argv)
    print(keep_freed_memory())
    params = ManipulatorParameters()
    ok = table2(params)
    iid(params, args.generations)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
