"""Node-suite overhead (issue 6), measured in one run over real DDS (localhost, private domain).

Populations: the offspring of 45 designs of real II-d generations (recorded from an
in-process run, spread over its course: early ones are random, late ones crowd the front
and need a FORM analysis for nearly every design).

1. Per-generation evaluation (II-d: actuator power and FORM reliability, the infeasible
   designs' reliability skipped, exactly what the optimiser node asks) in-process
   (:class:`InProcessEvaluator`) against the same through the EvaluateDesigns service of
   one reliability worker (the optimiser node's :class:`RemoteEvaluator`).
   Target: under 1.3x.
2. The same populations split between 2 workers against 1 worker. No target: issue 18
   retired the 1.6x of issue 6 after measuring its ceiling (1.59x), printed here.
   Printed beside it: the in-process time of the slower of the two halves, whose ratio
   to the whole is what the split itself allows (each half pays its own FORM rounds,
   set by its slowest design), before DDS and the sharing of two cores; and what the
   machine allows two processes (the halves' job run alone and two at once in separate
   processes, :mod:`_machine`).

The three variants run in turn on each population (two workers stay up; the one-worker
variant addresses only the first), so that a change of load on this shared machine hits
them alike; per population the fastest of the repeats counts (the least disturbed by
other load), and the medians over the populations are compared. The service answers are checked against the in-process
ones (bitwise equal, whatever the split).

Usage: ``.venv/bin/python bench/bench_ros.py [--populations N] [--repeat R] [--population K]``
(``--population``: designs per generation, 45 by default; larger generations show how the
speed-up grows when the per-call costs weigh less)
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import threading
import time

import numpy as np

from _timing import keep_freed_memory  # noqa: E402 - bench/ is on sys.path when run as a script

POPULATION = 45  #: the paper's population size, for which the targets are set


def recorded_populations(n: int, generations: int = 40, population: int = POPULATION) -> list[np.ndarray]:
    """``n`` populations of an in-process II-d run (``population`` designs each), evenly spread."""
    from flexrbo_ros.optimisation.driver import OptimiserSettings, optimise
    from flexrbo_ros.optimisation.evaluation import InProcessEvaluator
    from flexrbo_ros.optimisation.problems import problem_spec

    spec = problem_spec("II-d")
    ev = InProcessEvaluator(spec)
    seen: list[np.ndarray] = []

    def record(X):
        seen.append(np.array(X))
        return ev(X)

    optimise(spec, evaluator=record, settings=OptimiserSettings(population=population, generations=generations))
    full = [X for X in seen if len(X) == population]
    idx = np.linspace(0, len(full) - 1, n).round().astype(int)
    return [full[i] for i in idx]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--populations", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--population", type=int, default=POPULATION,
                    help=f"designs per generation (default {POPULATION}, the paper's; the targets are set for it)")
    args = ap.parse_args()
    print(keep_freed_memory())  # the workers do the same (spin_node)
    # each population is evaluated several times: with the processes' caches of answers
    # (flexrbo_ros.optimisation.evaluation) every repeat would be a lookup, here and in the workers
    os.environ["FLEXRBO_DESIGN_CACHE"] = "0"

    from flexrbo_ros.cli.up import Suite, free_domain_id
    from flexrbo_ros.optimisation.evaluation import EvaluationSettings, InProcessEvaluator
    from flexrbo_ros.optimisation.problems import problem_spec

    domain = free_domain_id()
    os.environ.update({"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    for var in ("ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY"):
        os.environ.pop(var, None)

    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.node import Node

    from flexrbo_ros.nodes.server_pool import PoolSettings, RemoteEvaluator, ServerPool
    from flexrbo_ros.nodes.work_split import balanced_chunks

    spec = problem_spec("II-d")
    pops = recorded_populations(args.populations, population=args.population)
    # like with like: the in-process evaluator in one thread, as each worker runs
    # (reliability_node model_threads=1); the overhead is then the services' own
    from flexrbo_ros.model import parallel

    parallel.set_threads(1)
    local = InProcessEvaluator(spec)

    suite = Suite(2, simulator=False, optimiser=False)
    suite.start()
    rclpy.init()
    node = Node("bench_ros", namespace="/flexrbo")
    ex = MultiThreadedExecutor(num_threads=4)
    ex.add_node(node)
    threading.Thread(target=ex.spin, daemon=True).start()
    try:
        pool1 = ServerPool(node, PoolSettings(), include=lambda name: "/reliability_1/" in name)
        pool2 = ServerPool(node, PoolSettings())
        deadline = time.monotonic() + 30
        while len(pool2.ready()) < 2 or len(pool1.ready()) < 1:
            if time.monotonic() > deadline:
                raise RuntimeError("the two workers were not discovered within 30 s")
            time.sleep(0.1)
        halves = balanced_chunks(args.population, 2)  # the split of the two-worker call

        variants = {
            "local": local,
            "one": RemoteEvaluator(spec, settings=EvaluationSettings(), pool=pool1, n_chunks=1),
            "two": RemoteEvaluator(spec, settings=EvaluationSettings(), pool=pool2, n_chunks=2),
        }
        for f in variants.values():  # warm-up: imports and caches in every process
            f(pops[0])
        keys = (*variants, "half", "one_server", "two_server")
        times = {k: [] for k in keys}
        equal = True
        for X in pops:
            per = {k: [] for k in keys}
            answers = {}
            for _ in range(args.repeat):
                for k, f in variants.items():
                    t = time.perf_counter()
                    answers[k] = f(X)
                    per[k].append(time.perf_counter() - t)
                    if k != "local":  # the slowest worker's own time from request to response
                        per[k + "_server"].append(max(f.pool.last_report.server_s))
                slowest = 0.0
                for lo, hi in halves:
                    t = time.perf_counter()
                    local(X[lo:hi])
                    slowest = max(slowest, time.perf_counter() - t)
                per["half"].append(slowest)
            for k in per:  # the fastest of the repeats: least disturbed by other load
                times[k].append(min(per[k]))
            for k in ("one", "two"):
                for q in ("actuator_power", "reliability", "reliability_evaluations", "reliability_skipped"):
                    equal &= bool(np.array_equal(answers["local"][q], answers[k][q]))
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown()
        suite.stop()

    from _machine import two_process_ceiling

    t_alone, t_together, machine = two_process_ceiling([X[lo:hi] for X in pops for lo, hi in halves[:1]])
    med = {k: statistics.median(v) for k, v in times.items()}
    overhead = med["one"] / med["local"]
    speedup = med["one"] / med["two"]
    print(f"bench_ros: II-d, {len(pops)} recorded populations of {args.population} designs, best of {args.repeat} "
          f"runs each, ROS domain {domain} (localhost), {os.cpu_count()} cores")
    print(f"  in-process evaluator        {med['local'] * 1e3:8.1f} ms per generation")
    print(f"  EvaluateDesigns, 1 worker   {med['one'] * 1e3:8.1f} ms per generation   "
          f"overhead {overhead:.3f}x (target < 1.3x)")
    print(f"  EvaluateDesigns, 2 workers  {med['two'] * 1e3:8.1f} ms per generation   "
          f"speed-up {speedup:.2f}x over 1 worker")
    print(f"  in-process, the slower half     {med['half'] * 1e3:8.1f} ms per generation   "
          f"{med['local'] / med['half']:.2f}x: the split's own ceiling (no DDS, no second process)")
    print(f"  the machine: one half's job in 2 processes at once takes {t_together / t_alone:.2f}x its time alone, "
          f"so 2 workers could gain {machine:.2f}x at most here")
    print(f"  in the workers (their elapsed_s, the slower one) {med['one_server'] * 1e3:.1f} ms with 1, "
          f"{med['two_server'] * 1e3:.1f} ms with 2 ({med['one_server'] / med['two_server']:.2f}x): "
          f"the rest of each call is transport and waiting")
    print("  per population [ms] (local / 1 worker / 2 workers): "
          + ", ".join(f"{a * 1e3:.0f}/{b * 1e3:.0f}/{c * 1e3:.0f}"
                      for a, b, c in zip(times["local"], times["one"], times["two"])))
    print(f"  service answers equal to in-process (1 and 2 workers): {equal}")
    ok = overhead < 1.3 and equal
    print(f"  targets {'met' if ok else 'NOT met'}")
    return 0 if ok else 1  # like every bench: a missed target fails `make bench`


if __name__ == "__main__":
    sys.exit(main())
