"""Result files of a run: JSON, CSV and PNG plots in the style of the paper's Figs. 9-10.

Every file is written atomically (see :mod:`flexrbo_ros.atomic`). Plots use matplotlib's Agg
backend (no display needed, :mod:`flexrbo_ros.plotting`); each objective is drawn under its
natural sign, with its name in words and its unit; titles say the problem in words with
the limits of the run; a plot of a problem without a feasible design says so.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from flexrbo_ros.jsonable import to_jsonable

from flexrbo_ros.atomic import atomic_write_json, atomic_write_text
from flexrbo_ros.model.parameters import Limits
from flexrbo_ros.plotting import NO_FEASIBLE, pyplot, save_png, say_no_feasible_design
from .driver import HV_REFERENCE, OptimisationResult
from .problems import QUANTITIES, REPORTED

RESULT_JSON = "result.json"
SOLUTIONS_CSV = "solutions.csv"
HISTORY_CSV = "history.csv"
FRONT_PNG = "front.png"
HYPERVOLUME_PNG = "hypervolume.png"
CHECKPOINT = "checkpoint.pkl"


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


def axis_label(q: str) -> str:
    """A quantity's name in words with its symbol and unit, e.g. 'mass m [kg]'."""
    sense, unit, words = QUANTITIES[q]
    return f"{words} [{unit}]"


def _limits(result: OptimisationResult) -> Limits:
    """The constraint limits the run was computed with (defaults where its parameters lack them)."""
    given = (result.params or {}).get("limits") or {}
    return Limits(**{k: v for k, v in given.items() if k in Limits.__dataclass_fields__})


def problem_title(result: OptimisationResult, *, each_bound: bool = False) -> str:
    """The problem in words: what it minimises and maximises, and subject to what (with
    the limits of the run; ``each_bound``: 'R(l)' for a plot over several bounds), for
    the titles of its plots."""
    spec, lim = result.problem, _limits(result)
    goals = " and ".join(f"{'minimise' if QUANTITIES[q][0] == 'min' else 'maximise'} {QUANTITIES[q][2]}"
                         for q in spec.objectives)
    cons = []
    if spec.operational_constraints:
        cons += [rf"$y_t \leq$ {1e3 * lim.static_deflection:g} mm", rf"$\omega_1 \geq$ {lim.min_frequency:g} rad/s"]
    if spec.reliability_constraint:
        cons.append(r"$R_f \geq R(l)$" if each_bound else rf"$R_f \geq$ {spec.min_reliability:g}")
    line2 = "subject to " + ", ".join(cons) if cons else "no constraints"
    if "reliability" in spec.objectives or spec.reliability_constraint:
        line2 += rf"; $R_f = P(\delta \leq$ {1e3 * lim.vibration:g} mm$)$"
    return f"{spec.name}: {goals}\n{line2}"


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


def why_infeasible(result: OptimisationResult) -> str:
    """Why a run has no feasible design, in a line: the most reliable design it found
    against its bound, or that every solution breaks a constraint."""
    if not result.solutions:
        return "the run returned no design"
    spec = result.problem
    if spec.reliability_constraint:
        best = max(s["reliability"] for s in result.solutions)
        if best < spec.min_reliability:
            shown = f"1 - {1.0 - best:.1e}" if 0.9999 < best < 1.0 else f"{best:.4f}"  # not a rounded '1.0000 < 1'
            return f"most reliable design found: R_f = {shown} < R(l) = {spec.min_reliability:g}"
    return "every design found breaks a constraint"


def _set_axis_labels(ax, xq: str, yq: str) -> None:
    ax.set_xlabel(axis_label(xq))
    ax.set_ylabel(axis_label(yq))
    ax.grid(alpha=0.3)


def plot_front(result: OptimisationResult, path, type1: Sequence[OptimisationResult] = ()) -> None:
    """A type II or III front (feasible designs, natural signs); type I optima over it,
    each with its bound R(l) dotted (Fig. 9 style); 'no feasible design' where there is none."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.6))
    xq, yq = _axes_of(result.problem)
    x, y = _values(result, xq), _values(result, yq)
    o = np.argsort(x)
    ax.plot(x[o], y[o], "o", ms=4, mfc="none", color="C0",
            label=f"{result.problem.label} front: {len(x)} feasible designs")
    for k, r in enumerate(type1):
        colour, marker = f"C{k + 1}", "*^sD"[k % 4]
        xr, yr = _values(r, xq), _values(r, yq)
        label = f"{r.problem.name} optimum for $R_f \\geq$ {r.problem.min_reliability:g}"
        ax.plot(xr, yr, marker, ms=12, ls="none", color=colour, mec="k", mew=0.6,
                label=label if len(xr) else f"{label}: {NO_FEASIBLE}")
        if xq == "reliability":
            ax.axvline(r.problem.min_reliability, color=colour, lw=0.9, ls=":")
    if type1 and xq == "reliability":
        ax.plot([], [], ":", color="0.4", label="bound R(l) of the optimum of that colour")
    if not len(x):
        say_no_feasible_design(ax, why_infeasible(result), empty=not any(len(_values(r, xq)) for r in type1))
    _set_axis_labels(ax, xq, yq)
    ax.legend(fontsize=7.5)
    ax.set_title(problem_title(result), fontsize=9)
    save_png(fig, path)


def plot_fronts_by_bound(results: Sequence[OptimisationResult], path) -> None:
    """Type III fronts, one panel per bound R(l) on shared axes, the lowest bound's front
    in grey behind the others for reference (Fig. 10 style: overlaid, the fronts hide each
    other); a bound without a feasible design says so."""
    plt = pyplot()
    n = len(results)
    cols = min(n, 2)
    rows = -(-n // cols)
    fig, axs = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.9 * rows), sharex=True, sharey=True, squeeze=False)
    xq, yq = _axes_of(results[0].problem)
    ref = results[0]
    xr, yr = _values(ref, xq), _values(ref, yq)
    for k, (ax, r) in enumerate(zip(axs.ravel(), results)):
        x, y = _values(r, xq), _values(r, yq)
        if k and len(xr):
            ax.plot(xr, yr, "o", ms=3, color="0.75", label=f"front for $R_f \\geq$ {ref.problem.min_reliability:g}")
        ax.plot(x, y, "o", ms=4, mfc="none", color=f"C{k}", label=f"{len(x)} feasible designs")
        ax.set_title(f"$R_f \\geq$ {r.problem.min_reliability:g}", fontsize=10)
        if not len(x):
            say_no_feasible_design(ax, why_infeasible(r))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7.5)
    for ax in axs.ravel()[n:]:
        ax.set_visible(False)
    for ax in axs[-1]:
        ax.set_xlabel(axis_label(xq))
        ax.xaxis.set_tick_params(labelbottom=True)
    for ax in axs[:, 0]:
        ax.set_ylabel(axis_label(yq))
    fig.suptitle(problem_title(ref, each_bound=True), fontsize=10)
    fig.tight_layout()
    save_png(fig, path)


def plot_convergence(results: Iterable[OptimisationResult], path) -> None:
    """Progress per generation: for GA runs (one objective) the best feasible objective
    in its unit; for NSGA-II runs the hypervolume of the feasible front (objectives scaled
    to [0, 1] by their fixed range, reference point HV_REFERENCE in each)."""
    plt = pyplot()
    from matplotlib.ticker import MaxNLocator

    results = list(results)
    single = all(r.problem.n_obj == 1 for r in results)
    fig, ax = plt.subplots(figsize=(6.0, 3.9))
    for k, r in enumerate(results):
        g = [h.generation for h in r.history]
        v = [(h.best[0] if h.best else np.nan) for h in r.history] if single else [h.hypervolume for h in r.history]
        ax.plot(g, v, ".-", ms=4, color=f"C{k}", label=r.problem.label)
    ax.set_xlabel("generation (the initial population is 1)")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    if single:
        qs = {r.problem.objectives[0] for r in results}
        q = qs.pop() if len(qs) == 1 else None
        ax.set_ylabel(f"best feasible {axis_label(q)}" if q else "best feasible objective")
        if all(not h.best for r in results for h in r.history):
            say_no_feasible_design(ax, "in any generation")
        ax.set_title(f"GA: best feasible design per generation\n{problem_title(results[0])}", fontsize=9)
    else:
        ax.set_ylabel("hypervolume of the feasible front [-]")
        ax.set_title("NSGA-II: hypervolume of the feasible front per generation\n(objectives scaled to [0, 1] by "
                     f"their range over the design box, reference point {HV_REFERENCE:g} in each)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save_png(fig, path)


def plot_optima(results: Sequence[OptimisationResult], path) -> None:
    """Type I optima for several bounds R(l): the objective against the reliability
    reached, each bound dotted in the colour of its optimum."""
    plt = pyplot()
    q = results[0].problem.objectives[0]
    fig, ax = plt.subplots(figsize=(6.0, 4.4))
    for k, r in enumerate(results):
        colour, marker = f"C{k + 1}", "*^sD"[k % 4]
        x, y = _values(r, "reliability"), _values(r, q)
        label = f"optimum for $R_f \\geq$ {r.problem.min_reliability:g}"
        ax.plot(x, y, marker, ms=12, ls="none", color=colour, mec="k", mew=0.6,
                label=label if len(x) else f"{label}: {NO_FEASIBLE}")
        ax.axvline(r.problem.min_reliability, color=colour, lw=0.9, ls=":")
    ax.plot([], [], ":", color="0.4", label="bound R(l) of the optimum of that colour")
    if not any(len(_values(r, q)) for r in results):
        say_no_feasible_design(ax, why_infeasible(results[-1]), empty=True)
    _set_axis_labels(ax, "reliability", q)
    ax.legend(fontsize=7.5)
    ax.set_title(problem_title(results[0], each_bound=True), fontsize=9)
    save_png(fig, path)


#: every file a run writes into its folder (the checkpoint included)
RUN_FILES = (RESULT_JSON, SOLUTIONS_CSV, HISTORY_CSV, FRONT_PNG, HYPERVOLUME_PNG, CHECKPOINT)
def write_outputs(result: OptimisationResult, out_dir, *, plots: bool = True) -> dict[str, Path]:
    """result.json, solutions.csv, history.csv, hypervolume.png (progress per generation:
    the hypervolume, or a GA's best objective) and (two objectives) front.png into
    ``out_dir``; returns the paths. Without ``plots``, plots of an
    earlier run are left to the caller (:class:`~.run.Run` removes those it wrote)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / RESULT_JSON, "csv": out / SOLUTIONS_CSV, "history": out / HISTORY_CSV}
    atomic_write_json(paths["json"], result_json(result))
    atomic_write_text(paths["csv"], solutions_csv(result))
    atomic_write_text(paths["history"], history_csv(result))
    if plots and result.history:
        paths["hypervolume"] = out / HYPERVOLUME_PNG
        plot_convergence([result], paths["hypervolume"])
        if result.problem.n_obj == 2:  # without a feasible design, the plot says so
            paths["front"] = out / FRONT_PNG
            plot_front(result, paths["front"])
    return paths


def result_json(result: OptimisationResult) -> dict:
    """The result as strict-JSON data (non-finite numbers become null)."""
    return to_jsonable(result.to_dict())


__all__ = ["write_outputs", "RUN_FILES", "result_json", "solutions_csv", "history_csv", "plot_front",
           "plot_fronts_by_bound", "plot_convergence", "plot_optima", "problem_title", "axis_label",
           "why_infeasible", "CHECKPOINT"]
