"""Result files of a run: JSON, CSV and PNG plots in the style of the paper's Figs. 9-10.

Every file is written atomically (see :mod:`flexrbo_ros.atomic`). Plots use matplotlib's Agg
backend (no display needed); each objective is drawn under its natural sign.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from flexrbo_ros.jsonable import to_jsonable

from flexrbo_ros.atomic import atomic_write_bytes, atomic_write_json, atomic_write_text
from .driver import OptimisationResult
from .problems import QUANTITIES, REPORTED

RESULT_JSON = "result.json"
SOLUTIONS_CSV = "solutions.csv"
HISTORY_CSV = "history.csv"
FRONT_PNG = "front.png"
HYPERVOLUME_PNG = "hypervolume.png"
CHECKPOINT = "checkpoint.pkl"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def solutions_csv(result: OptimisationResult) -> str:
    """The solutions as CSV: design, every reported quantity, whether the reliability
    analysis converged (1/0, empty if unknown), every constraint, the constraints the
    problem imposes (space separated), feasible."""
    buf = io.StringIO()
    cons = sorted({c for s in result.solutions for c in s["constraints"]}, key=["h1", "h2", "reliability"].index)
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["I_m1", "h", "b", *REPORTED, "reliability_converged", *[f"constraint_{c}" for c in cons],
                "imposed_constraints", "feasible"])
    for s in result.solutions:
        conv = s.get("reliability_converged")
        w.writerow([*(repr(v) for v in s["design"]), *(repr(s[q]) for q in REPORTED), "" if conv is None else int(conv),
                    *(repr(s["constraints"][c]) for c in cons), " ".join(s.get("imposed_constraints", [])),
                    int(s["feasible"])])
    return buf.getvalue()


def history_csv(result: OptimisationResult) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = ["generation", "evaluations", "model_runs", "n_nondominated", "hypervolume", "elapsed_s", "evaluation_s", "overhead_s"]
    w.writerow(cols + (["best"] if result.problem.n_obj == 1 else []))
    for r in result.history:
        d = r.to_dict()
        w.writerow([repr(d[c]) if isinstance(d[c], float) else d[c] for c in cols]
                   + ([repr(d["best"][0]) if d["best"] else ""] if result.problem.n_obj == 1 else []))
    return buf.getvalue()


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    return buf.getvalue()


def _axes_of(problem) -> tuple[str, str]:
    """(x, y) quantities of a front plot: R_f on x for type II, the first objective on x
    for type III; type I optima are drawn in the plane of their type II front."""
    objs = problem.objectives
    if "reliability" in objs:
        other = [q for q in objs if q != "reliability"][0]
        return "reliability", other
    return objs[0], objs[1]


def _values(result: OptimisationResult, q: str, feasible_only: bool = True) -> np.ndarray:
    sols = [s for s in result.solutions if s["feasible"] or not feasible_only]
    return np.array([s[q] for s in sols], dtype=float)


def plot_front(result: OptimisationResult, path, type1: Sequence[OptimisationResult] = ()) -> None:
    """A type II or III front (natural signs); type I optima over it (Fig. 9 style)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    xq, yq = _axes_of(result.problem)
    ax.plot(_values(result, xq), _values(result, yq), "o", ms=4, mfc="none", color="C0",
            label=f"{result.problem.label} front")
    for k, r in enumerate(type1):
        x, y = _values(r, xq), _values(r, yq)
        if len(x):
            ax.plot(x, y, marker="*^sD"[k % 4], ms=11, ls="none", color=f"C{k + 1}",
                    label=f"{r.problem.name} optimum, R(l)={r.problem.min_reliability:g}")
    ax.set_xlabel(QUANTITIES[xq][2])
    ax.set_ylabel(QUANTITIES[yq][2])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(result.problem.description, fontsize=9)
    atomic_write_bytes(path, _png(fig))
    plt.close(fig)


def plot_fronts_by_bound(results: Sequence[OptimisationResult], path) -> None:
    """Type III fronts for several R(l) in one plane (Fig. 10 style)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    xq, yq = _axes_of(results[0].problem)
    for k, r in enumerate(results):
        x, y = _values(r, xq), _values(r, yq)
        o = np.argsort(x)
        ax.plot(x[o], y[o], "o-", ms=4, lw=0.8, mfc="none", color=f"C{k}",
                label=f"R(l)={r.problem.min_reliability:g} ({len(x)} solutions)")
    ax.set_xlabel(QUANTITIES[xq][2])
    ax.set_ylabel(QUANTITIES[yq][2])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{results[0].problem.name}: {results[0].problem.description}", fontsize=9)
    atomic_write_bytes(path, _png(fig))
    plt.close(fig)


def plot_optima(results: Sequence[OptimisationResult], path) -> None:
    """Type I optima against their bound R(l) (objective over reliability)."""
    plt = _pyplot()
    q = results[0].problem.objectives[0]
    fig, ax = plt.subplots(figsize=(5.0, 3.8))
    for k, r in enumerate(results):
        for s in r.solutions:
            ax.plot(s["reliability"], s[q], "*^sD"[k % 4], ms=10, color=f"C{k + 1}",
                    label=f"R(l)={r.problem.min_reliability:g}")
    ax.set_xlabel(QUANTITIES["reliability"][2])
    ax.set_ylabel(QUANTITIES[q][2])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    atomic_write_bytes(path, _png(fig))
    plt.close(fig)


def plot_hypervolume(results: Iterable[OptimisationResult], path) -> None:
    """Hypervolume (normalised objectives) per generation of one or more runs."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for k, r in enumerate(results):
        g = [h.generation for h in r.history]
        ax.plot(g, [h.hypervolume for h in r.history], color=f"C{k}", label=r.problem.label)
    ax.set_xlabel("generation")
    ax.set_ylabel("hypervolume (normalised F, ref. 1.1)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    atomic_write_bytes(path, _png(fig))
    plt.close(fig)


#: every file a run writes into its folder (the checkpoint included)
RUN_FILES = (RESULT_JSON, SOLUTIONS_CSV, HISTORY_CSV, FRONT_PNG, HYPERVOLUME_PNG, CHECKPOINT)
#: what a run with several bounds R(l) writes beside its R<value>/ folders
BOUND_PLOTS = ("fronts.png", "optima.png")


def bound_folder(out_dir, min_reliability: float) -> Path:
    """``out_dir/R<value>``: the folder of one bound R(l) of a run with several."""
    return Path(out_dir) / f"R{float(min_reliability):.12g}"


def clear_run_files(out_dir, names: Iterable[str] = RUN_FILES, *, keep_folders: Iterable[Path] | None = None) -> list[Path]:
    """Remove the files an earlier run left in ``out_dir``, so that a folder never mixes
    two runs: ``names``, and unless ``keep_folders`` is None, also the ``R<value>/`` folders
    of an earlier run with several bounds that are not among them (only when they hold
    nothing but run files). Returns what was removed."""
    removed = []
    for name in names:
        p = Path(out_dir) / name
        if p.is_file():
            p.unlink()
            removed.append(p)
    if keep_folders is not None:
        keep = {Path(k).resolve() for k in keep_folders}
        for d in sorted(Path(out_dir).glob("R*")):
            if d.is_dir() and d.resolve() not in keep and all(f.name in RUN_FILES for f in d.iterdir()):
                for f in d.iterdir():
                    f.unlink()
                d.rmdir()
                removed.append(d)
    return removed


def clear_on_first_generation(progress, out_dir, note, *, names: Iterable[str] = RUN_FILES[:-1],
                              keep_folders: Iterable[Path] | None = None):
    """``progress`` that first removes an earlier run's files from ``out_dir`` (see
    :func:`clear_run_files`; the checkpoint is left out, the new run has just written
    its own) once the new run has finished its first generation: a run refused or
    failing at its start leaves the earlier results as they were. ``note(removed)`` is
    called with what was removed, if anything."""
    state = {"done": False}

    def wrapped(rec):
        if not state["done"]:
            state["done"] = True
            removed = clear_run_files(out_dir, names, keep_folders=keep_folders)
            if removed:
                note(removed)
        if progress is not None:
            progress(rec)

    return wrapped


def write_outputs(result: OptimisationResult, out_dir, *, plots: bool = True) -> dict[str, Path]:
    """result.json, solutions.csv, history.csv and (two objectives) front.png,
    hypervolume.png into ``out_dir``; returns the paths. Without ``plots``, plots of an
    earlier run are removed."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if not plots:
        clear_run_files(out, (FRONT_PNG, HYPERVOLUME_PNG))
    paths = {"json": out / RESULT_JSON, "csv": out / SOLUTIONS_CSV, "history": out / HISTORY_CSV}
    atomic_write_json(paths["json"], result_json(result))
    atomic_write_text(paths["csv"], solutions_csv(result))
    atomic_write_text(paths["history"], history_csv(result))
    if plots and result.history:
        paths["hypervolume"] = out / HYPERVOLUME_PNG
        plot_hypervolume([result], paths["hypervolume"])
        if result.problem.n_obj == 2 and result.solutions:
            paths["front"] = out / FRONT_PNG
            plot_front(result, paths["front"])
    return paths


def result_json(result: OptimisationResult) -> dict:
    """The result as strict-JSON data (non-finite numbers become null)."""
    return to_jsonable(result.to_dict())


def checkpoint_path(out_dir) -> Path:
    return Path(out_dir) / CHECKPOINT


__all__ = ["write_outputs", "clear_run_files", "clear_on_first_generation", "bound_folder", "RUN_FILES",
           "BOUND_PLOTS", "result_json", "solutions_csv", "history_csv", "plot_front",
           "plot_fronts_by_bound", "plot_optima", "plot_hypervolume", "checkpoint_path", "CHECKPOINT"]
