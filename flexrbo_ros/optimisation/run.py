"""An optimisation run into a folder: the one pipeline every front end calls.

As pymoo's ``minimize()`` is the one entry that every pymoo front end calls, :class:`Run`
is the one way this project runs an optimisation into a folder: ``flexrbo optimise``, the
optimiser node (goals and headless runs) and ``flexrbo paper`` only present its outcome.
It makes the folder, finds or starts the checkpoint, removes an earlier run's results
once the new run has its first generation (never before: a run refused or failing at its
start leaves them as they were), runs :func:`~.driver.optimise` with the caller's
progress and cancel hooks, writes the result files, and says what the user should know
(:attr:`Run.notes`). A stopped run keeps its checkpoint; :attr:`Run.checkpoint_kept` tells
a front end whether there is one to resume.

:func:`run_bounds` runs one problem for several reliability bounds R(l), each into its
own ``R<value>/`` folder, and draws them together.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from .driver import OptimisationResult, optimise
from .output import (BOUND_PLOTS, RUN_FILES, bound_folder, checkpoint_path, clear_on_first_generation,
                     clear_run_files, plot_fronts_by_bound, plot_optima, write_outputs)
from .problems import ProblemSpec

#: what a fresh run removes of an earlier run in its folder once it has its first
#: generation (its own checkpoint is already written by then)
EARLIER_RESULTS = RUN_FILES[:-1] + BOUND_PLOTS


@dataclass
class RunOutcome:
    """What a run left: its result, the files it wrote and what the user should know."""

    result: OptimisationResult
    folder: Path | None
    files: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def written(self) -> bool:
        """False for a run cancelled before its first generation: nothing was written."""
        return bool(self.files) or self.folder is None


class Run:
    """One optimisation of ``spec`` into ``folder`` (None: nothing written); see the
    module docstring.

    ``resume`` continues the checkpoint in ``folder`` if there is one; ``clear`` names the
    result files of an earlier run that a fresh run removes (``keep_folders``: see
    :func:`~.output.clear_run_files`); ``note(text)`` is told each note as it happens;
    ``what`` names the folder in messages (``output_dir``, ``--out``)."""

    def __init__(self, spec: ProblemSpec, folder: str | os.PathLike | None = None, *, resume: bool = False,
                 plots: bool = True, clear: Sequence[str] = EARLIER_RESULTS, keep_folders: Sequence[Path] | None = (),
                 note: Callable[[str], None] | None = None, what: str = "output_dir"):
        self.spec = spec
        self.folder = Path(folder) if folder is not None else None
        self.checkpoint = checkpoint_path(self.folder) if self.folder is not None else None
        self.resume, self.plots, self.clear, self.keep_folders = resume, plots, tuple(clear), keep_folders
        self.what = what
        self.notes: list[str] = []
        self._note = note
        self._started = time.time()

    def say(self, text: str) -> None:
        self.notes.append(text)
        if self._note is not None:
            self._note(text)

    @property
    def checkpoint_kept(self) -> bool:
        """Whether this run wrote a checkpoint (the generations done can be resumed)."""
        return (self.checkpoint is not None and self.checkpoint.exists()
                and self.checkpoint.stat().st_mtime >= self._started - 1e-3)

    def _prepare(self) -> bool:
        """Make the folder; True when the run resumes a checkpoint."""
        if self.folder is None:
            return False
        if self.folder.exists() and not self.folder.is_dir():
            raise OSError(f"{self.what} {self.folder} is a file, not a folder")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OSError(f"{self.what} {self.folder} cannot be created: {exc.strerror or exc}") from None
        if self.resume and not self.checkpoint.exists():
            self.say(f"no checkpoint in {self.folder}, so the run started afresh")
        return self.resume and self.checkpoint.exists()

    def execute(self, *, progress: Callable | None = None, **options: Any) -> RunOutcome:
        """Run it: ``options`` are those of :func:`~.driver.optimise` (params, evaluation,
        settings, evaluators, resume_generations, cancel)."""
        resuming = self._prepare()
        if self.folder is not None and not resuming and self.clear:
            progress = clear_on_first_generation(progress, self.folder, self._removed, names=self.clear,
                                                 keep_folders=self.keep_folders)
        res = optimise(self.spec, checkpoint=self.checkpoint, resume=self.resume, progress=progress, **options)
        outcome = RunOutcome(res, self.folder, notes=self.notes)
        if self.folder is None or (res.status == "cancelled" and not res.history):
            return outcome  # nothing to write (cancelled before its first generation), nothing removed
        paths = write_outputs(res, self.folder, plots=self.plots)
        outcome.files = [str(p) for p in paths.values()] + ([str(self.checkpoint)] if self.checkpoint.exists() else [])
        return outcome

    def _removed(self, paths) -> None:
        self.say(f"removed the results of an earlier run in {self.folder}: {', '.join(p.name for p in paths)}")


def run(spec: ProblemSpec, folder: str | os.PathLike | None = None, *, resume: bool = False, plots: bool = True,
        note: Callable[[str], None] | None = None, **options: Any) -> RunOutcome:
    """:class:`Run` ``(spec, folder, ...).execute(**options)`` in one call."""
    return Run(spec, folder, resume=resume, plots=plots, note=note).execute(**options)


def run_bounds(spec: ProblemSpec, bounds: Sequence[float], folder: str | os.PathLike, *, resume: bool = False,
               plots: bool = True, note: Callable[[str, str], None] | None = None,
               start: Callable[[Run], Any] | None = None, **options: Any) -> list[RunOutcome]:
    """``spec`` for each reliability bound, one after the other, each into
    ``folder/R<value>/``; then what an earlier run left beside them goes, and the bounds
    are drawn together (type III: ``fronts.png``, Fig. 10; type I: ``optima.png``).

    ``note(label, text)``; ``start(run)`` is called before each bound's run, and its
    return value is passed as that run's ``progress``."""
    out = Path(folder)
    specs = [spec.with_min_reliability(r) for r in bounds]
    folders = [bound_folder(out, s.min_reliability) for s in specs]
    if len(set(folders)) < len(folders):
        raise ValueError("the reliability bounds must differ (to 12 significant digits: each has its folder "
                         "R<value>)")
    outcomes = []
    for s, sub in zip(specs, folders):
        job = Run(s, sub, resume=resume, plots=plots, clear=RUN_FILES[:-1], keep_folders=None,
                  note=None if note is None else (lambda text, label=s.label: note(label, text)), what="--out")
        outcomes.append(job.execute(progress=start(job) if start is not None else None, **options))
    clear_run_files(out, RUN_FILES + BOUND_PLOTS, keep_folders=folders)
    results = [o.result for o in outcomes]
    if plots and spec.rbo_type == "III":
        plot_fronts_by_bound(results, out / "fronts.png")
    elif plots and spec.rbo_type == "I":
        plot_optima(results, out / "optima.png")
    return outcomes
