"""An optimisation run into a folder: the one pipeline every front end calls.

As pymoo's ``minimize()`` is the one entry that every pymoo front end calls, :class:`Run`
is the one way this project runs an optimisation into a folder: ``flexrbo optimise``, the
optimiser node (goals and headless runs) and ``flexrbo paper`` only present its outcome.
It makes the folder, finds or starts the checkpoint, runs :func:`~.driver.optimise` with
the caller's progress and cancel hooks, writes the result files, and says what the user
should know (:attr:`Run.notes`). A stopped run keeps its checkpoint;
:attr:`Run.checkpoint_kept` tells a front end whether there is one to resume.

A run touches only what it wrote: every file it writes is listed in the folder's
``manifest.json``. A fresh run removes an earlier run's files (those its manifest lists)
once it has its first generation, never before (a run refused or failing at its start
leaves them as they were), and refuses a folder where files of its names exist that no
run wrote. With a results ``root`` (the optimiser node's), the folder must lie inside it.

:func:`run_bounds` runs one problem for several reliability bounds R(l), each into its
own ``R<value>/`` folder, and draws them together.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

from flexrbo_ros.atomic import atomic_write_json
from flexrbo_ros.options import has_control_characters

from .driver import OptimisationResult, optimise
from .output import CHECKPOINT, FRONT_PNG, HYPERVOLUME_PNG, RUN_FILES, plot_fronts_by_bound, plot_optima, write_outputs
from .problems import ProblemSpec

#: the list of the files a run wrote into its folder
MANIFEST = "manifest.json"
#: what a run with several bounds R(l) writes beside its R<value>/ folders
BOUND_PLOTS = ("fronts.png", "optima.png")
#: what a fresh run removes of an earlier run in its folder once it has its first
#: generation (its own checkpoint is written by then)
EARLIER_RESULTS = RUN_FILES[:-1] + BOUND_PLOTS


def bound_folder(out_dir, min_reliability: float) -> Path:
    """``out_dir/R<value>``: the folder of one bound R(l) of a run with several."""
    return Path(out_dir) / f"R{float(min_reliability):.12g}"


def checkpoint_path(out_dir) -> Path:
    return Path(out_dir) / CHECKPOINT


# ----------------------------------------------------------------------------- folders
def inside_root(root: str | os.PathLike, path: str | os.PathLike) -> Path:
    """``path`` (a relative one taken from ``root``) as a folder inside ``root``, symlinks
    followed; ValueError otherwise. The message repeats ``path`` as given and names no
    other path."""
    text = os.fspath(path)
    if has_control_characters(text):
        raise ValueError(f"output_dir holds a control character: {text!r}")
    base = Path(root).resolve()
    real = (base / text).resolve()  # an absolute path replaces base
    if real != base and base not in real.parents:
        raise ValueError(f"output_dir {text!r} is outside the optimiser's results root (give a folder inside it; a "
                         f"relative one is taken from it)")
    return real


def read_manifest(folder: Path) -> set[str]:
    """The names of the files a run wrote into ``folder`` (none without a manifest)."""
    try:
        names = json.loads((folder / MANIFEST).read_text()).get("files", [])
    except (OSError, ValueError, AttributeError):
        return set()
    return {n for n in names if isinstance(n, str) and "/" not in n}


def write_manifest(folder: Path, names: Iterable[str]) -> None:
    atomic_write_json(folder / MANIFEST, {"files": sorted(set(names)), "written_by": "flexrbo_ros"})


def remove_listed(folder: Path, names: Iterable[str], *, keep_folders: Iterable[Path] | None = None) -> list[Path]:
    """Remove ``names`` from ``folder`` where its manifest lists them, and unless
    ``keep_folders`` is None the ``R<value>/`` folders of an earlier run with several bounds
    that are not among them (only when a run wrote everything they hold). Returns what went."""
    listed = read_manifest(folder)
    removed = [folder / n for n in names if n in listed and (folder / n).is_file()]
    for p in removed:
        p.unlink()
    if keep_folders is not None:
        keep = {Path(k).resolve() for k in keep_folders}
        for d in sorted(folder.glob("R*")):
            if d.is_dir() and d.resolve() not in keep and {f.name for f in d.iterdir()} <= read_manifest(d) | {MANIFEST}:
                for f in d.iterdir():
                    f.unlink()
                d.rmdir()
                removed.append(d)
    return removed


def refuse_foreign(folder: Path, names: Iterable[str], what: str) -> None:
    """OSError when ``folder`` holds a file of ``names`` that no run wrote there: a run
    overwrites and removes only its own files."""
    listed = read_manifest(folder)
    foreign = [n for n in names if (folder / n).exists() and n not in listed]
    if foreign:
        raise OSError(f"{what} {folder} holds {', '.join(foreign)}, which no flexrbo run wrote there (its {MANIFEST} "
                      f"does not list them): remove them or choose another folder")


@dataclass
class RunOutcome:
    """What a run left: its result, the files it wrote and what the user should know."""

    result: OptimisationResult
    folder: Path | None
    files: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


class Run:
    """One optimisation of ``spec`` into ``folder`` (None: nothing written); see the
    module docstring.

    ``resume`` continues the checkpoint in ``folder`` if there is one; ``clear`` names the
    result files of an earlier run that a fresh run removes (``keep_folders``: see
    :func:`remove_listed`); ``protect`` refuses a folder holding files of these names that
    no run wrote (off for a folder its caller owns, the report's); ``root`` confines the
    folder; ``note(text)`` is told each note as it happens; ``what`` names the folder in
    messages (``output_dir``, ``--out``)."""

    def __init__(self, spec: ProblemSpec, folder: str | os.PathLike | None = None, *, resume: bool = False,
                 plots: bool = True, clear: Sequence[str] = EARLIER_RESULTS, keep_folders: Sequence[Path] | None = (),
                 protect: bool = True, root: str | os.PathLike | None = None,
                 note: Callable[[str], None] | None = None, what: str = "output_dir"):
        self.spec, self.what, self.root = spec, what, root
        self.folder = None if folder is None else (inside_root(root, folder) if root is not None else Path(folder))
        self.checkpoint = checkpoint_path(self.folder) if self.folder is not None else None
        self.resume, self.plots, self.clear, self.keep_folders, self.protect = resume, plots, tuple(clear), keep_folders, protect
        self.notes: list[str] = []
        self._note = note
        self._written: set[str] = set()

    def say(self, text: str) -> None:
        self.notes.append(text)
        if self._note is not None:
            self._note(text)

    @property
    def checkpoint_kept(self) -> bool:
        """Whether the folder holds this run's checkpoint (written by it, or the one it
        resumed): the generations done can be resumed."""
        return self.checkpoint is not None and CHECKPOINT in self._written and self.checkpoint.exists()

    def _prepare(self) -> bool:
        """Make the folder and check what it holds; True when the run resumes a checkpoint."""
        if self.folder.exists() and not self.folder.is_dir():
            raise OSError(f"{self.what} {self.folder} is a file, not a folder")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OSError(f"{self.what} {self.folder} cannot be created: {exc.strerror or exc}") from None
        if self.root is not None:
            inside_root(self.root, self.folder)  # made just now: no symlink out of the root since the check
        resuming = self.resume and self.checkpoint.exists()
        if self.resume and not resuming:
            self.say(f"no checkpoint in {self.folder}, so the run started afresh")
        if self.protect and not resuming:
            refuse_foreign(self.folder, self.clear + (CHECKPOINT,), self.what)
        return resuming

    def _first_generation(self, progress: Callable | None) -> Callable:
        """``progress`` that, after the run's first generation, removes what an earlier run
        wrote (the checkpoint is the new run's by then) and lists the new checkpoint."""
        done = [False]

        def wrapped(rec) -> None:
            if not done[0]:
                done[0] = True
                removed = remove_listed(self.folder, self.clear, keep_folders=self.keep_folders)
                if removed:
                    self.say(f"removed the results of an earlier run in {self.folder}: "
                             f"{', '.join(p.name for p in removed)}")
                self._written = {CHECKPOINT}
                write_manifest(self.folder, self._written)
            if progress is not None:
                progress(rec)

        return wrapped

    def execute(self, *, progress: Callable | None = None, **options: Any) -> RunOutcome:
        """Run it: ``options`` are those of :func:`~.driver.optimise` (params, evaluation,
        settings, evaluators, resume_generations, cancel)."""
        if self.folder is None:
            return RunOutcome(optimise(self.spec, progress=progress, **options), None, notes=self.notes)
        resuming = self._prepare()
        if resuming:
            self._written = read_manifest(self.folder) | {CHECKPOINT}
        else:
            progress = self._first_generation(progress)
        res = optimise(self.spec, checkpoint=self.checkpoint, resume=self.resume, progress=progress, **options)
        outcome = RunOutcome(res, self.folder, notes=self.notes)
        if res.status == "cancelled" and not res.history:
            return outcome  # cancelled before its first generation: nothing written, nothing removed
        if not self.plots:  # no plots of an earlier run beside these results
            remove_listed(self.folder, (FRONT_PNG, HYPERVOLUME_PNG))
        paths = write_outputs(res, self.folder, plots=self.plots)
        self._written = (self._written - {FRONT_PNG, HYPERVOLUME_PNG}) | {p.name for p in paths.values()}
        write_manifest(self.folder, self._written)
        outcome.files = [str(p) for p in paths.values()] + ([str(self.checkpoint)] if self.checkpoint.exists() else [])
        return outcome


def run(spec: ProblemSpec, folder: str | os.PathLike | None = None, *, resume: bool = False, plots: bool = True,
        note: Callable[[str], None] | None = None, **options: Any) -> RunOutcome:
    """:class:`Run` ``(spec, folder, ...).execute(**options)`` in one call."""
    return Run(spec, folder, resume=resume, plots=plots, note=note).execute(**options)


def run_bounds(spec: ProblemSpec, bounds: Sequence[float], folder: str | os.PathLike, *, resume: bool = False,
               plots: bool = True, note: Callable[[str, str], None] | None = None,
               start: Callable[[Run], Any] | None = None, **options: Any) -> list[RunOutcome]:
    """``spec`` for each reliability bound, one after the other, each into
    ``folder/R<value>/``; then what an earlier run wrote beside them goes, and the bounds
    are drawn together (type III: ``fronts.png``, Fig. 10; type I: ``optima.png``).

    ``note(label, text)``; ``start(run)`` is called before each bound's run, and its
    return value is passed as that run's ``progress``."""
    out = Path(folder)
    specs = [spec.with_min_reliability(r) for r in bounds]
    folders = [bound_folder(out, s.min_reliability) for s in specs]
    if len(set(folders)) < len(folders):
        raise ValueError("the reliability bounds must differ (to 12 significant digits: each has its folder "
                         "R<value>)")
    if out.is_dir():
        refuse_foreign(out, BOUND_PLOTS, "--out")
    outcomes = []
    for s, sub in zip(specs, folders):
        job = Run(s, sub, resume=resume, plots=plots, clear=RUN_FILES[:-1], keep_folders=None,
                  note=None if note is None else (lambda text, label=s.label: note(label, text)), what="--out")
        outcomes.append(job.execute(progress=start(job) if start is not None else None, **options))
    remove_listed(out, RUN_FILES + BOUND_PLOTS, keep_folders=folders)
    written = set()
    if plots and spec.rbo_type == "III":
        plot_fronts_by_bound([o.result for o in outcomes], out / "fronts.png")
        written.add("fronts.png")
    elif plots and spec.rbo_type == "I":
        plot_optima([o.result for o in outcomes], out / "optima.png")
        written.add("optima.png")
    write_manifest(out, written)
    return outcomes
