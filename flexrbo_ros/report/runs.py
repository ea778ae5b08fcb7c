"""The report's optimisation runs (Table 3 problems), each in ``out/runs/<problem>[/R<bound>]/``
with its result files and a checkpoint, so an interrupted report resumes where it stopped.

The runs are independent and each is a deterministic function of its problem, scale and
parameters, so :class:`RunPool` computes them ahead in worker processes (one per core,
each with one model thread) while the report's other sections compute in this one: the
same results, in about half the time on two free cores."""

from __future__ import annotations

import concurrent.futures
import hashlib
import multiprocessing
import time
from pathlib import Path
from typing import Callable, Iterable

from flexrbo_ros.atomic import atomic_write_text

#: the file beside a run's checkpoint naming the library code it was computed with
CODE_FILE = "code.sha256"


def library_fingerprint() -> str:
    """SHA-256 of the numerical library's source (model, reliability, optimisation): a
    report resumes only runs computed by the same code, so it never shows results of an
    older model."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(p for sub in ("model", "reliability", "optimisation") for p in (root / sub).glob("*.py")):
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def run_problem(ctx, name: str, bound: float | None):
    """Problem ``name`` with reliability bound ``bound`` at the report's scale: the
    OptimisationResult of :func:`compute_run`, from ``ctx.runs`` (a :class:`RunPool`)
    when the report computes its runs ahead."""
    if ctx.runs is not None:
        return ctx.runs.result(name, bound)
    return compute_run(ctx.out, ctx.params, ctx.scale, ctx.note, name, bound)


def compute_run(out: Path, params, scale, note: Callable[[str], None], name: str, bound: float | None):
    """Problem ``name`` with reliability bound ``bound`` at ``scale``, through the run
    pipeline (:class:`flexrbo_ros.optimisation.run.Run`) in ``out/runs/``: resumed from
    its folder when that holds a run of the same scale, parameters and code, else run
    afresh; the OptimisationResult returned."""
    from flexrbo_ros.optimisation.checkpoint import CheckpointError
    from flexrbo_ros.optimisation.problems import problem_spec
    from flexrbo_ros.optimisation.run import Run, bound_folder, checkpoint_path
    from flexrbo_ros.optimisation.settings import EvaluationSettings, OptimiserSettings

    spec = problem_spec(name, bound)
    folder = bound_folder(out / "runs" / name, bound) if spec.reliability_constraint else out / "runs" / name
    t = time.perf_counter()
    options = dict(params=params, evaluation=EvaluationSettings(),
                   settings=OptimiserSettings(population=scale.population, generations=scale.generations,
                                              seed=scale.seed))
    code = library_fingerprint()
    stamp = folder / CODE_FILE
    same_code = stamp.is_file() and stamp.read_text().strip() == code
    if checkpoint_path(folder).exists() and not same_code:
        note(f"{spec.label}: the run in {folder} was computed by other library code; running it afresh")
    stamped = [same_code]

    def stamp_code(_record) -> None:  # after the first generation this code checkpointed: a stop resumes it
        if not stamped[0]:
            atomic_write_text(stamp, code + "\n")
            stamped[0] = True

    options["progress"] = stamp_code
    try:  # the report owns its runs' folders: nothing of an earlier run there is kept apart
        outcome = Run(spec, folder, resume=same_code, clear=(), protect=False).execute(**options)
    except CheckpointError as exc:  # another scale, other parameters, or not resumable: run it afresh
        note(f"{spec.label}: {str(exc).removesuffix('; start the run afresh')}; running it afresh")
        stamped[0] = False
        outcome = Run(spec, folder, clear=(), protect=False).execute(**options)
    res = outcome.result
    note(f"{spec.label}: {len(res.solutions)} solution(s), {res.evaluations} designs in {time.perf_counter() - t:.1f} s")
    return res


def _start_worker() -> None:
    """A worker process as the ``flexrbo`` command is, with one model thread: the
    workers share the cores among themselves."""
    from flexrbo_ros.allocator import keep_freed_memory
    from flexrbo_ros.model import parallel

    keep_freed_memory()
    parallel.set_threads(1)


def _compute_in_worker(out: Path, params, scale, name: str, bound: float | None):
    """:func:`compute_run` in a worker process: (its OptimisationResult, its notes), the
    notes for the report's own ``note`` to say (it may not be callable from here)."""
    notes: list[str] = []
    return compute_run(out, params, scale, notes.append, name, bound), notes


class RunPool:
    """The report's runs computed ahead in ``workers`` processes (spawned: nothing of this
    process's threads is inherited), the costliest first: those that need the reliability.
    :meth:`result` waits for a run submitted (and passes on its notes), or computes one
    that was not."""

    def __init__(self, ctx, workers: int):
        self._ctx = ctx
        self._pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=workers, mp_context=multiprocessing.get_context("spawn"), initializer=_start_worker)
        self._runs: dict[tuple[str, float | None], concurrent.futures.Future] = {}

    def submit(self, runs: Iterable[tuple[str, float | None]]) -> None:
        from flexrbo_ros.optimisation.problems import problem_spec

        runs = list(runs)
        for name, bound in sorted(runs, key=lambda r: not problem_spec(*r).needs_reliability):
            self._runs[(name, bound)] = self._pool.submit(_compute_in_worker, self._ctx.out, self._ctx.params,
                                                          self._ctx.scale, name, bound)

    def result(self, name: str, bound: float | None):
        future = self._runs.get((name, bound))
        if future is None:
            return compute_run(self._ctx.out, self._ctx.params, self._ctx.scale, self._ctx.note, name, bound)
        res, notes = future.result()
        for line in notes:
            self._ctx.note(line)
        return res

    def close(self, finished: bool = True) -> None:
        """Stop the workers; runs not started are dropped (their folders untouched). When
        the report did not finish (an error, Ctrl-C), the runs under way stop at once too:
        each keeps its checkpoint (written atomically after every generation)."""
        if not finished:  # ProcessPoolExecutor has no public way to stop a task under way
            for proc in list(getattr(self._pool, "_processes", {}).values()):
                proc.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)
