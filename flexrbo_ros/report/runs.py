"""The report's optimisation runs (Table 3 problems), each in ``out/runs/<problem>[/R<bound>]/``
with its result files and a checkpoint, so an interrupted report resumes where it stopped."""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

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
    """Problem ``name`` with reliability bound ``bound`` at the report's scale, through the
    run pipeline (:class:`flexrbo_ros.optimisation.run.Run`): resumed from its folder when
    that holds a run of the same scale, parameters and code, else run afresh; the
    OptimisationResult returned."""
    from flexrbo_ros.optimisation.checkpoint import CheckpointError
    from flexrbo_ros.optimisation.problems import problem_spec
    from flexrbo_ros.optimisation.run import Run, checkpoint_path
    from flexrbo_ros.optimisation.settings import EvaluationSettings, OptimiserSettings

    spec = problem_spec(name, bound)
    folder = ctx.out / "runs" / name / (f"R{bound:g}" if spec.reliability_constraint else "")
    t = time.perf_counter()
    options = dict(params=ctx.params, evaluation=EvaluationSettings(),
                   settings=OptimiserSettings(population=ctx.scale.population, generations=ctx.scale.generations,
                                              seed=ctx.scale.seed))
    code = library_fingerprint()
    stamp = folder / CODE_FILE
    same_code = stamp.is_file() and stamp.read_text().strip() == code
    if checkpoint_path(folder).exists() and not same_code:
        ctx.note(f"{spec.label}: the run in {folder} was computed by other library code; running it afresh")
    try:  # the report owns its runs' folders: nothing of an earlier run there is kept apart
        outcome = Run(spec, folder, resume=same_code, clear=(), protect=False).execute(**options)
    except CheckpointError as exc:  # another scale, other parameters, or not resumable: run it afresh
        ctx.note(f"{spec.label}: {str(exc).removesuffix('; start the run afresh')}; running it afresh")
        outcome = Run(spec, folder, clear=(), protect=False).execute(**options)
    atomic_write_text(stamp, code + "\n")
    res = outcome.result
    ctx.note(f"{spec.label}: {len(res.solutions)} solution(s), {res.evaluations} designs in {time.perf_counter() - t:.1f} s")
    return res
