"""What two processes gain on this machine: the hardware's own ceiling for two workers.

Two processes that each run the same CPU-bound job at once, on a machine with 2 cores,
finish in the time of one alone only if the cores share nothing. Virtual CPUs that are
hyperthreads of one host core, a shared cache, memory bandwidth or other tenants make
each slower; then no split of the work between two workers can reach 2x. This measures
it with the job a reliability worker does (the in-process II-d evaluator, one thread):
``2 * t_alone / t_together`` is the most two workers can gain here, before any DDS or
load-balancing cost.
"""

from __future__ import annotations

import multiprocessing as mp
import queue
import time


def _job(populations, rounds: int, ready, start, out) -> None:
    import os

    os.environ["FLEXRBO_DESIGN_CACHE"] = "0"  # the rounds repeat the populations: compute them each time
    from flexrbo_ros.allocator import keep_freed_memory
    from flexrbo_ros.model import parallel
    from flexrbo_ros.optimisation.evaluation import InProcessEvaluator
    from flexrbo_ros.optimisation.problems import problem_spec

    keep_freed_memory()
    parallel.set_threads(1)  # as each worker (model_threads = 1)
    ev = InProcessEvaluator(problem_spec("II-d"))
    for X in populations:  # warm-up: imports and caches
        ev(X)
    ready.put(True)
    start.wait()
    t = time.perf_counter()
    for _ in range(rounds):
        for X in populations:
            ev(X)
    out.put(time.perf_counter() - t)


def _run(ctx, populations, rounds: int, n: int) -> float:
    """Wall time [s] of the job in each of ``n`` processes started together (the slowest)."""
    ready, start, out = ctx.Queue(), ctx.Event(), ctx.Queue()
    procs = [ctx.Process(target=_job, args=(populations, rounds, ready, start, out)) for _ in range(n)]
    for p in procs:
        p.start()
    def collect(q, what: str) -> list:
        got = []
        while len(got) < len(procs):
            try:
                got.append(q.get(timeout=1.0))
            except queue.Empty:
                if any(p.exitcode not in (None, 0) for p in procs):
                    raise RuntimeError(f"a benchmark process died before it {what}") from None
        return got

    collect(ready, "warmed up")  # every process warmed up before any starts the clock
    start.set()
    times = collect(out, "finished")
    for p in procs:
        p.join()
    return max(times)


def two_process_ceiling(populations, rounds: int = 3, repeat: int = 3) -> tuple[float, float, float]:
    """(t_alone, t_together, 2 * t_alone / t_together): the fastest of ``repeat`` runs of
    each, alternated so that a change of load hits both alike."""
    ctx = mp.get_context("spawn")
    alone, together = [], []
    for _ in range(repeat):
        alone.append(_run(ctx, populations, rounds, 1))
        together.append(_run(ctx, populations, rounds, 2))
    a, b = min(alone), min(together)
    return a, b, 2.0 * a / b
