"""Optimisation speed (issue 5): a paper-scale II-d run (45 x 100, FORM), end to end.

Prints the wall time of the whole run (target < 60 s on the project's 2-core machine),
designs evaluated per second, limit-state model runs per second, and the time per
generation split into the evaluator (model objectives / reliability) and pymoo plus
the driver (selection, variation, survival, hypervolume, checkpoint). Also the same
for a Type I run without reliability (I-b, R(l) = 0), to show the pymoo overhead alone.

    python bench/bench_optimisation.py [--population 45] [--generations 100] [--seed 1]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _timing import keep_freed_memory  # noqa: E402 - bench/ is on sys.path when run as a script

from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.optimisation.driver import OptimiserSettings, optimise
from flexrbo_ros.optimisation.evaluation import EvaluationSettings, InProcessEvaluator
from flexrbo_ros.optimisation.problems import problem_spec

TARGET_S = 60.0


def run(name, settings, min_reliability=None, checkpoint=True):
    spec = problem_spec(name, min_reliability)
    params, evaluation = ManipulatorParameters(), EvaluationSettings()
    ev = InProcessEvaluator(spec, params, evaluation)
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        res = optimise(spec, params=params, evaluation=evaluation, settings=settings, evaluator=ev,
                       checkpoint=Path(tmp) / "checkpoint.pkl" if checkpoint else None)
        wall = time.perf_counter() - t
    return res, wall, ev.timings


def report(label, res, wall, timings):
    gens = len(res.history)
    t_eval = sum(h.evaluation_s for h in res.history)
    t_over = sum(h.overhead_s for h in res.history)
    model_s, rel_s = timings.get("model_s", 0.0), timings.get("reliability_s", 0.0)
    print(f"{label}: {res.status}, {gens} generations, {res.evaluations} designs, {res.model_runs} limit-state runs, "
          f"{len(res.solutions)} final solutions, hypervolume {res.hypervolume:.4f}")
    print(f"  wall time end to end            {wall:8.2f} s")
    print(f"  designs evaluated per second    {res.evaluations / wall:8.1f} /s")
    if res.model_runs:
        print(f"  limit-state model runs per s    {res.model_runs / max(rel_s, 1e-12):8.0f} /s (in the reliability analysis)")
        print(f"  model runs per design (FORM)    {res.model_runs / res.evaluations:8.1f}")
    print(f"  per generation: evaluator       {1e3 * t_eval / gens:8.1f} ms  (objectives {1e3 * model_s / gens:.1f} ms, "
          f"reliability {1e3 * rel_s / gens:.1f} ms)")
    print(f"  per generation: pymoo + driver  {1e3 * t_over / gens:8.1f} ms  (selection, variation, survival, hypervolume)")
    tm = res.timings
    print(f"  per generation: checkpoint      {1e3 * tm['checkpoint_s'] / gens:8.1f} ms  (pickle, fsync, os.replace)")
    print(f"  set-up / final solutions        {tm['setup_s']:8.2f} s / {tm['final_s']:.2f} s  (objective ranges; "
          "quantities the search did not need)")
    print(f"  evaluator share of the run      {100 * t_eval / wall:8.1f} %")
    return wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", type=int, default=45)
    ap.add_argument("--generations", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    print(keep_freed_memory())
    settings = OptimiserSettings(population=args.population, generations=args.generations, seed=args.seed)
    from flexrbo_ros.model import parallel

    print(f"model threads: {parallel.default_threads()} (FLEXRBO_THREADS to change)")

    res, wall, tim = run("I-b", settings, 0.0)
    report(f"I-b R(l)=0 ({args.population} x {args.generations}, no reliability)", res, wall, tim)
    res, wall, tim = run("II-d", settings)
    wall = report(f"II-d ({args.population} x {args.generations}, FORM)", res, wall, tim)
    n_skip = sum(1 for s in res.solutions if not s["feasible"])
    rel = np.array([s["reliability"] for s in res.solutions])
    pot = np.array([s["actuator_power"] for s in res.solutions])
    print(f"  front: R_f {rel.min():.3f}..{rel.max():.3f}, Pot {pot.min():.4g}..{pot.max():.4g} W"
          + (f", {n_skip} infeasible" if n_skip else ""))
    ok = wall < TARGET_S
    print(f"II-d end to end {wall:.1f} s: target < {TARGET_S:.0f} s {'met' if ok else 'NOT met'} "
          f"(ratio {wall / TARGET_S:.2f} of the budget)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
