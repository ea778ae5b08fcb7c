"""The optimisation driver: GA / NSGA-II over a Table 3 problem, generation by generation.

Algorithms and operators (paper Sect. 4: "population size 45, 100 generations,
tournament selection strategy, crossover rate 0.8"); every choice is a field of
:class:`OptimiserSettings`:

- Type I: pymoo's ``GA`` (single objective, elitist (mu + lambda) survival on
  (constraint violation, objective)). Type II and III: ``NSGA2`` (Deb et al. 2002,
  the paper's [37]): rank-and-crowding survival with Deb's constraint domination.
- Initial population: uniform random in the design box (paper step (i)).
- Selection: binary tournament (``pressure=2``): GA compares constraint violation, then
  the objective; NSGA-II compares violation, then Pareto dominance, then crowding.
- Crossover: simulated binary crossover (SBX), applied to a mating with probability
  ``crossover_prob = 0.8`` (the paper's crossover rate), distribution index
  ``crossover_eta = 15`` (pymoo's default), each variable exchanged with probability 0.5.
- Mutation: polynomial mutation (PM) of every offspring, each variable with probability
  ``1 / n_var`` (Deb's usual choice), distribution index ``mutation_eta = 20``.
- ``pop_size`` offspring per generation; duplicates eliminated (pymoo default).
- 100 generations counts the initial population as the first (pymoo's ``n_gen``), so a
  paper-scale run evaluates 45 x 100 designs.
- The paper's "Pareto fraction 0.35" and "migration factor 0.1" are MATLAB
  ``gamultiobj`` settings with no NSGA-II meaning (model-decisions.md); not used.

Randomness: pymoo 0.6.2 draws every random number from ``algorithm.random_state``, a
``numpy.random.Generator`` seeded once in ``setup(seed=...)`` and passed to sampling,
selection, crossover, mutation and survival. The checkpoint pickles the whole
algorithm (population, generation counter, termination, that Generator with its exact
bit-generator state); the problem (which holds the evaluator, possibly a ROS client)
is left out by ``persistent_id`` and reattached on load; the file is signed with a
per-user key and refused unread when the signature fails (:mod:`.checkpoint`). So a
resumed run replays
exactly the random stream of an uninterrupted one, and since the evaluator is a
deterministic function of the design, it ends with exactly the same result.

Hypervolume: of the feasible non-dominated objective vectors of each generation, after
normalising F with fixed ideal/nadir points (see :func:`objective_bounds`), with
reference point 1.1 in every normalised objective (pymoo's ``HV``; one objective: the
length ``1.1 - f``). Fixed bounds make it comparable across generations and runs.
"""

from __future__ import annotations

import os
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2, binary_tournament
from pymoo.algorithms.soo.nonconvex.ga import GA, comp_by_cv_and_fitness
from pymoo.indicators.hv import HV
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.operators.sampling.rnd import FloatRandomSampling
from pymoo.operators.selection.tournament import TournamentSelection
from pymoo.termination import get_termination

from flexrbo_ros.model.objectives import operational_constraints
from flexrbo_ros.model.parameters import ManipulatorParameters

from .checkpoint import CHECKPOINT_FORMAT, CheckpointError, ensure_key, load_checkpoint, save_checkpoint
from .evaluation import EvaluationSettings, InProcessEvaluator
from .settings import OPTIMISER_OPTIONS, OptimiserSettings  # noqa: F401 - the optimiser's settings
from .problems import REPORTED, Evaluator, ProblemSpec, RBDOProblem, check_quantities, constraint_values, problem_spec, to_design

HV_REFERENCE = 1.1  #: reference point of the hypervolume in every normalised objective


def _ga_tournament(pop, P, random_state=None, **kwargs):
    """pymoo's GA tournament (violation, then objective; random on ties). A module-level
    function so that the algorithm pickles (pymoo's is wrapped by a local decorator)."""
    return comp_by_cv_and_fitness(pop, P, random_state=random_state, **kwargs)


def make_algorithm(spec: ProblemSpec, settings: OptimiserSettings):
    """GA (type I) or NSGA-II (types II, III) with the documented operators."""

    common = dict(
        pop_size=settings.population,
        sampling=FloatRandomSampling(),
        crossover=SBX(prob=settings.crossover_prob, eta=settings.crossover_eta, prob_var=0.5),
        mutation=PM(prob=1.0, eta=settings.mutation_eta),  # per variable: 1 / n_var
        eliminate_duplicates=True,
    )
    if spec.n_obj == 1:
        sel = TournamentSelection(func_comp=_ga_tournament, pressure=settings.tournament_size)
        return GA(selection=sel, **common)
    if settings.tournament_size != 2:
        raise ValueError("NSGA-II's tournament is binary (tournament size 2)")
    return NSGA2(selection=TournamentSelection(func_comp=binary_tournament), **common)


def objective_bounds(spec: ProblemSpec, params: ManipulatorParameters, settings: EvaluationSettings,
                     n: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Fixed ideal and nadir points of pymoo's F for the hypervolume normalisation.

    Reliability spans [0, 1]. Every other objective is a cheap nominal quantity: its
    range over an ``n^3`` grid of the design box (in-process, no reliability)."""
    ideal, nadir = [], []
    grid = None
    for q, s in zip(spec.objectives, spec.signs):
        if q == "reliability":
            lo, hi = 0.0, 1.0
        else:
            if grid is None:
                z = np.linspace(0.0, 1.0, n)
                grid = to_design(np.stack(np.meshgrid(z, z, z, indexing="ij"), -1).reshape(-1, 3))
            from .evaluation import evaluate_population

            v = evaluate_population(grid, [q], params, settings)[q]
            lo, hi = float(v.min()), float(v.max())
        a, b = sorted((s * lo, s * hi))
        ideal.append(a)
        nadir.append(b if b > a else a + 1.0)
    return np.array(ideal), np.array(nadir)


def hypervolume(F: np.ndarray, ideal: np.ndarray, nadir: np.ndarray) -> float:
    """Hypervolume of F (n, M) normalised by ideal/nadir, reference 1.1 per objective."""
    F = np.atleast_2d(np.asarray(F, float))
    if F.size == 0:
        return 0.0
    if F.shape[1] == 1:
        f = (F[:, 0].min() - ideal[0]) / (nadir[0] - ideal[0])
        return float(max(0.0, HV_REFERENCE - f))
    # zero_to_one: pymoo normalises F by ideal/nadir only when asked to
    ind = HV(ref_point=np.full(F.shape[1], HV_REFERENCE), ideal=ideal, nadir=nadir, norm_ref_point=False,
             zero_to_one=True)
    return float(ind(F))


def probability_text(p: float) -> str:
    """A probability to 4 digits; near 1 as ``1 - q`` (0.99999987 is not 'reliability=1')
    and small ones in scientific notation (1e-20 and 2e-5 are not both 0.0000)."""
    if 0.9999 < p < 1.0:
        return f"1 - {1.0 - p:.2g}"
    return f"{p:.4g}"


@dataclass(frozen=True)
class GenerationRecord:
    """Progress of one generation (also the ROS action's feedback)."""

    generation: int  #: completed generations (1 = the initial population)
    generations: int  #: total of the run
    evaluations: int  #: designs evaluated so far
    model_runs: int  #: limit-state model runs of the reliability analyses so far
    n_nondominated: int  #: feasible non-dominated designs (type I: 1 when feasible)
    hypervolume: float
    best: tuple  #: type I: best objective (natural sign); else ()
    elapsed_s: float  #: wall time of the run so far (over resumes)
    evaluation_s: float  #: this generation: time in the evaluator
    overhead_s: float  #: this generation: time in pymoo and the driver's bookkeeping (not the checkpoint write)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["best"] = list(self.best)
        return d


@dataclass
class OptimisationResult:
    """A finished (or cancelled) run; :meth:`to_dict` is the result JSON of ``flexrbo optimise --json`` (and result.json)."""

    problem: ProblemSpec
    settings: OptimiserSettings
    evaluation: EvaluationSettings
    designs: np.ndarray  #: (n, 3) final solutions [I_m1, h, b]
    F: np.ndarray  #: (n, M) pymoo objectives (maximised ones negated)
    CV: np.ndarray  #: (n,) pymoo constraint violation
    solutions: list[dict]
    history: list[GenerationRecord]
    evaluations: int
    #: limit-state model runs of the search's reliability analyses; the final report of
    #: the solutions' quantities (every reported quantity, reliability included) is not counted
    model_runs: int
    elapsed_s: float
    status: str  #: "completed" or "cancelled"
    ideal: np.ndarray
    nadir: np.ndarray
    resumed: bool = False
    params: dict = field(default_factory=dict)
    #: wall time of this session by part [s]: setup, evaluation, pymoo, checkpoint, final
    timings: dict = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        """Every final solution satisfies every constraint."""
        return bool(len(self.CV)) and bool(np.all(self.CV <= 0))

    @property
    def success(self) -> bool:
        """The run went to its last generation and found feasible solutions (as
        ``scipy.optimize.OptimizeResult.success``)."""
        return self.status == "completed" and self.feasible

    @property
    def message(self) -> str:
        """One line: how the run ended."""
        n = len(self.solutions)
        return (f"{self.status} after {self.history[-1].generation if self.history else 0} generations "
                f"({self.evaluations} designs evaluated): {n} solution{'s' if n != 1 else ''}, "
                f"{'all feasible' if self.feasible else 'not all feasible (the least infeasible kept)'}")

    @property
    def objectives(self) -> np.ndarray:
        """(n, M) the final solutions' objective values, natural signs and SI units (the
        problem's ``objectives`` order; ``F`` is pymoo's, maximised ones negated)."""
        return self.F * self.problem.signs

    @property
    def hypervolume(self) -> float:
        """The last generation's normalised hypervolume (``history`` has every generation's)."""
        return self.history[-1].hypervolume if self.history else 0.0

    def summary(self, show: int = 6) -> str:
        """A few lines: how the run ended, then up to ``show`` solutions spread over the front."""
        spec = self.problem
        lines = [f"{spec.label}: {self.status}, {len(self.solutions)} solution(s), {self.evaluations} designs, "
                 f"{self.model_runs} model runs, {self.elapsed_s:.1f} s, hypervolume {self.hypervolume:.4f}"]
        n = len(self.solutions)
        picked = range(n) if n <= show else np.unique(np.linspace(0, n - 1, show).round().astype(int))
        for s in (self.solutions[k] for k in picked):
            d = s["design"]
            objs = ", ".join(f"{q}={s[q]:.5g}" for q in spec.objectives)
            extra = "" if "reliability" in spec.objectives else f", reliability={probability_text(s['reliability'])}"
            lines.append(f"  x_d=[{d[0]:.4e} {d[1]:.5f} {d[2]:.5f}]  {objs}{extra}"
                         f"{'' if s['feasible'] else '  (infeasible)'}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {
            "problem": self.problem.to_dict(),
            "settings": {
                "optimiser": self.settings.to_dict(),
                "algorithm": "GA" if self.problem.n_obj == 1 else "NSGA-II",
                "evaluation": self.evaluation.to_dict(),
                "hypervolume_normalisation": {"ideal": self.ideal.tolist(), "nadir": self.nadir.tolist(),
                                              "reference": HV_REFERENCE, "space": "pymoo F (maximised objectives negated)"},
            },
            "status": self.status,
            "feasible": self.feasible,
            "solutions": self.solutions,
            "evaluations": self.evaluations,
            "model_runs": self.model_runs,
            "elapsed_s": self.elapsed_s,
            "resumed": self.resumed,
            "timings": dict(self.timings),
            "hypervolume": [r.hypervolume for r in self.history],
            "history": [r.to_dict() for r in self.history],
            "parameters": self.params,
        }


def _run_key(spec, settings, evaluation, params) -> dict:
    return {"problem": spec.to_dict(), "optimiser": settings.to_dict(), "evaluation": evaluation.to_dict(),
            "parameters": params.to_dict()}


@dataclass
class RunState:
    """Everything a checkpoint holds: the pymoo algorithm (population, generation counter,
    termination, and its Generator with the exact bit-generator state) and the run's
    bookkeeping. ``key`` identifies the run (problem, settings, evaluation, parameters)."""

    key: dict
    algorithm: Any
    history: list[GenerationRecord]
    ideal: np.ndarray
    nadir: np.ndarray
    elapsed_s: float = 0.0
    model_runs: int = 0

    _FIELDS = ("key", "algorithm", "history", "ideal", "nadir", "elapsed_s", "model_runs")

    def to_checkpoint(self) -> dict:
        """The state as the plain dict a checkpoint pickles (format CHECKPOINT_FORMAT)."""
        return {"format": CHECKPOINT_FORMAT, **{name: getattr(self, name) for name in self._FIELDS}}

    @classmethod
    def from_checkpoint(cls, data: dict) -> "RunState":
        return cls(**{name: data[name] for name in cls._FIELDS})

    @property
    def generations_done(self) -> int:
        """Completed generations (``n_iter`` is the generation under way)."""
        return self.algorithm.n_iter - 1 if self.algorithm.is_initialized else 0

    def extend_to(self, generations: int, key: dict, ckpt: Path) -> None:
        """Let a resumed run end after ``generations`` (more or fewer than it was started
        with, but no fewer than it holds): a new ``n_gen`` termination, brought up to
        date, and the run's total in the history records so far."""
        done = self.generations_done
        if generations < done:
            raise CheckpointError(f"checkpoint {ckpt} holds {done} generations; generations must be at least "
                                  f"{done}, got {generations}")
        if self.key["optimiser"].get("generations") != generations:
            termination = get_termination("n_gen", generations)
            termination.perc = done / generations  # as pymoo's own update after generation `done`
            self.algorithm.termination = termination
            self.key = key
            self.history = [replace(h, generations=generations) for h in self.history]


def _with_defaults(key: dict) -> dict:
    """A checkpoint's run key with the settings added since it was written at their
    defaults (e.g. ``parameters.hub.frequencies``), so that an older checkpoint of the
    same run still matches."""
    out = dict(key)
    for group, build in (("parameters", ManipulatorParameters.from_dict),
                         ("optimiser", lambda d: OptimiserSettings(**d)),
                         ("evaluation", lambda d: EvaluationSettings(**d))):
        if isinstance(key.get(group), dict):
            try:
                out[group] = build(key[group]).to_dict()
            except (TypeError, ValueError):  # not one of ours: compared as it is
                pass
    return out


def _key_difference(a: dict, b: dict) -> list[str]:
    out = []
    for group in sorted(set(a) | set(b)):
        ga, gb = a.get(group, {}), b.get(group, {})
        if isinstance(ga, dict) and isinstance(gb, dict):
            out += [f"{group}.{k}" for k in sorted(set(ga) | set(gb)) if ga.get(k) != gb.get(k)]
        elif ga != gb:
            out.append(group)
    return out


# --------------------------------------------------------------------------- the front

def _front(algorithm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Z, F, CV) of the algorithm's current optimum (feasible non-dominated or the
    least infeasible)."""
    opt = algorithm.opt
    if opt is None or len(opt) == 0:
        return np.empty((0, 3)), np.empty((0, algorithm.problem.n_obj)), np.empty(0)
    return opt.get("X"), opt.get("F"), opt.get("CV").reshape(-1)


def _record(algorithm, spec, ideal, nadir, gens, model_runs, elapsed, t_eval, t_over) -> GenerationRecord:
    Z, F, CV = _front(algorithm)
    feas = CV <= 0
    Ff = F[feas]
    best = ()
    if spec.n_obj == 1 and len(Ff):
        best = (float(spec.signs[0] * Ff[:, 0].min()),)
    return GenerationRecord(
        generation=int(algorithm.n_iter - 1),
        generations=gens,
        evaluations=int(algorithm.evaluator.n_eval),
        model_runs=int(model_runs),
        n_nondominated=int(len(Ff) if spec.n_obj > 1 else min(1, len(Ff))),
        hypervolume=hypervolume(Ff, ideal, nadir),
        best=best,
        elapsed_s=float(elapsed),
        evaluation_s=float(t_eval),
        overhead_s=float(t_over),
    )


def _stored_values(opt, K: int) -> tuple[dict[str, np.ndarray], np.ndarray | None]:
    """The reported quantities the search stored on the solutions (finite only), and
    whether each one's reliability analysis converged (None: unknown)."""
    values: dict[str, np.ndarray] = {}
    for q in REPORTED:
        col = opt.get("q_" + q)
        if col is not None and np.asarray(col).dtype != object:
            col = np.asarray(col, float).reshape(-1)
            if col.shape == (K,) and np.all(np.isfinite(col)):
                values[q] = col
    conv = opt.get("q_reliability_converged")
    conv = np.asarray(conv, float).reshape(-1) if conv is not None and np.asarray(conv).dtype != object else None
    return values, conv


def _solution_records(spec, limits, X, CV, values, conv) -> list[dict]:
    """One record per solution: every reported quantity and every constraint, even those
    the problem does not impose."""
    K = len(X)
    imposed = list(constraint_values(spec, values, limits))
    h1, h2 = operational_constraints(values["static_tip_deflection"], values["omega1"], limits)
    all_cons = {"h1": h1, "h2": h2}
    if spec.reliability_constraint:
        all_cons["reliability"] = spec.min_reliability - values["reliability"]
    known = conv is not None and conv.shape == (K,)
    return [{"design": [float(v) for v in X[k]], **{q: float(values[q][k]) for q in REPORTED},
             "reliability_converged": bool(conv[k] == 1.0) if known and np.isfinite(conv[k]) else None,
             "constraints": {name: float(v[k]) for name, v in all_cons.items()},
             "imposed_constraints": imposed, "feasible": bool(CV[k] <= 0)}
            for k in range(K)]


def _solutions(spec, params, evaluation, algorithm, final_evaluator) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
    """The final solutions (ordered by the first objective, then the next) with every
    reported quantity under its natural sign; what the search did not compute is computed
    by ``final_evaluator``."""
    Z, F, CV = _front(algorithm)
    X = to_design(Z)
    K = len(X)
    if K == 0:
        return X, F, CV, []
    order = np.lexsort(F.T[::-1])
    X, F, CV = X[order], F[order], CV[order]
    opt = algorithm.opt[order]
    values, conv = _stored_values(opt, K)
    missing = [q for q in REPORTED if q not in values]
    if "reliability" in values and np.any(opt.get("reliability_skipped") == 1):
        missing.append("reliability")
    if missing:
        ev = final_evaluator if final_evaluator is not None else InProcessEvaluator(
            spec, params, evaluation, quantities=tuple(missing), skip_infeasible_reliability=False)
        raw = ev(X)
        values.update(check_quantities(raw, missing, K, X))
        if "reliability" in missing and "reliability_converged" in raw:
            conv = np.asarray(raw["reliability_converged"], float).reshape(-1)
    return X, F, CV, _solution_records(spec, params.limits, X, CV, values, conv)


# --------------------------------------------------------------------------- the run

def _checked(params, evaluation, settings) -> tuple[ManipulatorParameters, EvaluationSettings, OptimiserSettings]:
    for name, value, cls in (("params", params, ManipulatorParameters), ("evaluation", evaluation, EvaluationSettings),
                             ("settings", settings, OptimiserSettings)):
        if value is not None and not isinstance(value, cls):
            raise ValueError(f"{name} must be of type {cls.__name__} (or None for the defaults), got {type(value).__name__}")
    return params or ManipulatorParameters(), evaluation or EvaluationSettings(), settings or OptimiserSettings()


def _resumed_state(ckpt: Path, pb: RBDOProblem, spec, settings, evaluation, params,
                   resume_generations: bool) -> tuple[RunState, OptimiserSettings]:
    """The state of the checkpoint of this same run (any other is refused), to run until
    ``settings.generations`` or, with ``resume_generations``, its own total."""
    state = RunState.from_checkpoint(load_checkpoint(ckpt, pb))
    if resume_generations:  # continue the run as it was started, not to the default total
        settings = replace(settings, generations=int(state.key["optimiser"]["generations"]))
    key = _run_key(spec, settings, evaluation, params)
    diff = [d for d in _key_difference(_with_defaults(state.key), key) if d != "optimiser.generations"]
    if diff:
        raise CheckpointError(f"checkpoint {ckpt} belongs to a different run (differs in {', '.join(diff)})")
    state.extend_to(settings.generations, key, ckpt)
    return state, settings


def _fresh_state(pb: RBDOProblem, spec, settings, evaluation, params, objective_range) -> RunState:
    ideal, nadir = objective_range if objective_range is not None else objective_bounds(spec, params, evaluation)
    algorithm = make_algorithm(spec, settings)
    algorithm.setup(pb, termination=get_termination("n_gen", settings.generations), seed=settings.seed, verbose=False)
    return RunState(_run_key(spec, settings, evaluation, params), algorithm, [], np.asarray(ideal, float),
                    np.asarray(nadir, float))


def _generation(state: RunState, pb: RBDOProblem, spec, total: int, clock0: float) -> GenerationRecord:
    """One ask / evaluate / tell step of the algorithm, recorded (``clock0``: the
    ``perf_counter`` time at which the run, over its resumes, would have started)."""
    algorithm = state.algorithm
    t0 = time.perf_counter()
    infills = algorithm.ask()
    t1 = time.perf_counter()
    algorithm.evaluator.eval(pb, infills, algorithm=algorithm)
    t2 = time.perf_counter()
    state.model_runs += int(np.sum(np.asarray(infills.get("model_runs"), float)))
    algorithm.tell(infills=infills)
    t3 = time.perf_counter()
    rec = _record(algorithm, spec, state.ideal, state.nadir, total, state.model_runs,
                  t3 - clock0, t2 - t1, (t1 - t0) + (t3 - t2))
    state.history.append(rec)
    return rec


def optimise(
    problem: str | ProblemSpec,
    *,
    min_reliability: float | None = None,
    params: ManipulatorParameters | None = None,
    evaluation: EvaluationSettings | None = None,
    settings: OptimiserSettings | None = None,
    evaluator: Evaluator | None = None,
    final_evaluator: Evaluator | None = None,
    checkpoint: str | os.PathLike | None = None,
    resume: bool = False,
    resume_generations: bool = False,
    progress: Callable[[GenerationRecord], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    objective_range: tuple[np.ndarray, np.ndarray] | None = None,
) -> OptimisationResult:
    """Solve a Table 3 problem; one generation per ask/evaluate/tell step.

    Parameters
    ----------
    problem, min_reliability
        "I-a" ... "III-h" (or a :class:`ProblemSpec`) and its bound R(l).
    params
        Model parameters (default :class:`ManipulatorParameters`, the paper's and D1-D10).
    evaluation
        How objectives and reliability are computed (:class:`EvaluationSettings`:
        method, samples, seeds, uncertainty, fidelity; default FORM, lumped, linear).
    settings
        Optimiser settings (:class:`OptimiserSettings`: population, generations, seed,
        crossover; default the paper's 45 x 100, seed 1).
    evaluator
        ``evaluator(X (K, 3)) -> {quantity: (K,)}`` returning at least
        ``spec.required`` (default: :class:`InProcessEvaluator`).
    final_evaluator
        Computes the reported quantities the search did not need, for the final
        solutions (default in-process).
    checkpoint, resume
        Path of the checkpoint, written atomically after every generation. With
        ``resume`` an existing checkpoint of the same run (same problem, settings, seed,
        evaluation and model parameters) is continued; without one the run starts afresh.
        ``settings.generations`` may differ from the checkpoint's (no smaller than the
        generations it holds): a finished run is then extended, and ends exactly as an
        uninterrupted run of that many generations (NSGA-II and GA do not depend on the
        total). With ``resume_generations`` (the caller named no number of generations)
        a resumed run keeps the checkpoint's total instead.
    progress
        Called after every generation with a :class:`GenerationRecord`.
    cancel
        Polled before every generation; returning True stops the run after the last
        completed (and checkpointed) generation, with ``status="cancelled"``.
    objective_range
        (ideal, nadir) of F for the hypervolume (default :func:`objective_bounds`).

    Returns
    -------
    OptimisationResult
        ``solutions`` (the final non-dominated designs, each with every reported
        quantity, ``reliability_converged``, its constraints and ``feasible``),
        ``designs``/``F``/``CV``, ``history`` (one :class:`GenerationRecord` per
        generation), ``evaluations``, ``model_runs``, ``elapsed_s``, ``status``
        ("completed" or "cancelled"), ``resumed`` and ``timings``.
    """
    spec = problem if isinstance(problem, ProblemSpec) else problem_spec(problem)
    if min_reliability is not None:
        spec = spec.with_min_reliability(min_reliability)
    params, evaluation, settings = _checked(params, evaluation, settings)
    evaluator = evaluator if evaluator is not None else InProcessEvaluator(spec, params, evaluation)
    pb = RBDOProblem(spec, evaluator, params.limits)
    ckpt = Path(checkpoint) if checkpoint is not None else None
    if resume and ckpt is None:
        raise ValueError("resume needs the checkpoint to resume from (checkpoint=...; in the CLI, --out DIR)")
    t_start = time.perf_counter()
    if ckpt is not None:
        ensure_key()
    resumed = bool(resume and ckpt.exists())
    if resumed:
        state, settings = _resumed_state(ckpt, pb, spec, settings, evaluation, params, resume_generations)
    else:
        state = _fresh_state(pb, spec, settings, evaluation, params, objective_range)
    clock0 = t_start - state.elapsed_s
    timings = {"setup_s": time.perf_counter() - t_start, "evaluation_s": 0.0, "pymoo_s": 0.0, "checkpoint_s": 0.0}
    status = "completed"
    while state.algorithm.has_next():
        if cancel is not None and cancel():
            status = "cancelled"
            break
        rec = _generation(state, pb, spec, settings.generations, clock0)
        state.elapsed_s = rec.elapsed_s
        timings["evaluation_s"] += rec.evaluation_s
        timings["pymoo_s"] += rec.overhead_s
        if ckpt is not None:
            t_ckpt = time.perf_counter()
            save_checkpoint(ckpt, state.to_checkpoint(), pb)
            timings["checkpoint_s"] += time.perf_counter() - t_ckpt
        if progress is not None:
            progress(rec)
    return _result(state, spec, params, evaluation, settings, final_evaluator, status, resumed, timings, clock0)


def _result(state: RunState, spec, params, evaluation, settings, final_evaluator, status: str, resumed: bool,
            timings: dict, clock0: float) -> OptimisationResult:
    t_final = time.perf_counter()
    algorithm = state.algorithm
    if not algorithm.is_initialized:  # cancelled before the first generation
        X, F, CV, sols = np.empty((0, 3)), np.empty((0, spec.n_obj)), np.empty(0), []
    else:
        X, F, CV, sols = _solutions(spec, params, evaluation, algorithm, final_evaluator)
    timings["final_s"] = time.perf_counter() - t_final
    return OptimisationResult(
        problem=spec, settings=settings, evaluation=evaluation, designs=X, F=F, CV=CV, solutions=sols,
        history=list(state.history), evaluations=int(algorithm.evaluator.n_eval), model_runs=int(state.model_runs),
        elapsed_s=float(time.perf_counter() - clock0), status=status, ideal=state.ideal, nadir=state.nadir,
        resumed=resumed, params=params.to_dict(), timings=timings)
