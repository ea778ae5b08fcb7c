"""Evaluators: objectives, constraints and reliability of a population.

The optimisation driver only ever sees a callable ``evaluator(X (K, 3)) -> {name: (K,)}``
(see :class:`~flexrbo_ros.optimisation.problems.RBDOProblem`). :class:`PopulationEvaluator`
holds what every evaluator does alike (which quantities a problem needs, which designs'
reliability may be left out, what the optimiser then sees); :class:`InProcessEvaluator`
computes in this process and the ROS optimiser node's evaluator asks the reliability
services. Everything returned is a deterministic function of the design (fixed seeds,
common random numbers for every design), which is what makes a resumed run equal an
uninterrupted one, and a run over ROS equal a run in process.

No work is done twice: :func:`evaluate_population` builds each design's mean-point system
once (:class:`~flexrbo_ros.model.dynamics.MeanSystem`) for its Table 1 quantities and the
``g(0)`` of its reliability analysis, and answers a design it has already computed in
this process (same bits, same parameters and settings) from :data:`DESIGN_CACHE`. Both
give the same bits as computing afresh, because a design's answer never depends on the
other designs of its call.

:func:`reliability` is the ONE place the optimisation calls the reliability library.
"""

from __future__ import annotations

import os
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Iterable, Mapping

import numpy as np

from flexrbo_ros.model import objectives as obj
from flexrbo_ros.model.dynamics import MeanSystem
from flexrbo_ros.model.parameters import Limits, ManipulatorParameters, validate_designs

from .problems import REPORTED, ProblemSpec, to_unit
from .settings import EVALUATION_OPTIONS, EvaluationSettings  # noqa: F401 - how a population is evaluated

#: the (K,) arrays of one reliability analysis per design
RELIABILITY_KEYS = ("reliability", "beta", "reliability_evaluations", "reliability_converged")
#: what a type II problem needs of every design to leave out the reliability of those
#: that violate h1 or h2 (:func:`violates_operational_constraints`)
OPERATIONAL_INPUTS = ("static_tip_deflection", "omega1")
#: designs :data:`DESIGN_CACHE` keeps (about 1 kB each: 20 MB); the environment variable
#: FLEXRBO_DESIGN_CACHE sets another number (0: none, e.g. to time repeated evaluations)
CACHE_DESIGNS = 20_000
#: FORM's methods, whose analyses a warm start may begin away from u = 0
WARM_METHODS = ("form", "is")


class DesignCache:
    """Answers already computed in this process, per design: each quantity's value and,
    for the reliability, the values of :data:`RELIABILITY_KEYS`.

    Keyed by the exact bits of the design and by the model parameters and evaluation
    settings (frozen dataclasses, compared in full: everything that changes an answer);
    at most ``designs`` designs (default :func:`cache_designs`, read on first use), the
    least recently used dropped first. ``hits`` / ``misses`` count designs looked up for a
    quantity, ``runs_saved`` the model runs of the reliability analyses answered here."""

    def __init__(self, designs: int | None = None):
        self._designs = designs
        self._scopes: dict[tuple, int] = {}  # (parameters, settings) -> a short id
        self._store: OrderedDict[tuple[int, bytes], dict] = OrderedDict()
        self.hits = self.misses = self.runs_saved = 0

    def entries(self, X: np.ndarray, params: ManipulatorParameters, settings: EvaluationSettings) -> list[dict]:
        """One dict per row of X (validated designs), shared with the cache: what is known
        of that design; a new design gets an empty one (filled by the caller)."""
        if len(self._scopes) >= max(1, self.designs):  # a server asked with ever new settings
            self._scopes.clear()
            self._store.clear()
        scope = self._scopes.setdefault((params, settings), len(self._scopes))
        out = []
        for x in X:
            key = (scope, x.tobytes())
            entry = self._store.pop(key, None)
            self._store[key] = entry = {} if entry is None else entry
            out.append(entry)
        while len(self._store) > self.designs:
            self._store.popitem(last=False)
        return out

    @property
    def designs(self) -> int:
        if self._designs is None:
            self._designs = cache_designs()
        return self._designs

    def missing(self, entries: list[dict], names: Iterable[str]) -> np.ndarray:
        """Indices of the entries that lack one of ``names``; counts the hits and misses."""
        names = list(names)
        miss = np.array([any(n not in e for n in names) for e in entries], bool)
        if names:
            self.misses += int(miss.sum())
            self.hits += int((~miss).sum())
        return np.flatnonzero(miss)

    def clear(self) -> None:
        self._scopes.clear()
        self._store.clear()
        self.hits = self.misses = self.runs_saved = 0


def cache_designs() -> int:
    """The designs the process's cache keeps: FLEXRBO_DESIGN_CACHE, else :data:`CACHE_DESIGNS`."""
    env = os.environ.get("FLEXRBO_DESIGN_CACHE", "").strip()
    if not env:
        return CACHE_DESIGNS
    if not env.isdigit():
        raise ValueError(f"FLEXRBO_DESIGN_CACHE must be a number of designs >= 0, got {env!r}")
    return int(env)


#: the process's cache of answers (each process, e.g. each reliability worker, has its own)
DESIGN_CACHE = DesignCache()


@dataclass
class WarmStarts:
    """The design points of the designs one run has analysed with FORM: a new analysis
    starts from the design point of the nearest of them (distance in Table 6's unit cube).

    Off by default (``InProcessEvaluator(warm_start=True)``). A warm start changes FORM's
    iterates, so an answer then depends on the designs analysed before it, not on the
    design alone: a run resumed from a checkpoint, or one over ROS (whose services start
    at u = 0), is then not the same bits. And it does not always stay within FORM's own
    tolerance of a cold start (:func:`~flexrbo_ros.reliability.limit_state.beta_tolerance`):
    over a II-d run a few analyses in a thousand reach a design point nearer the origin
    than the cold start's, and with one common input (Eq. 19, the default) a warm start
    can end on a farther root of ``g(xi) = 0`` than the cold start's (bench/bench_warm_start.py)."""

    unit: np.ndarray = field(default_factory=lambda: np.empty((0, 3)))
    points: np.ndarray | None = None

    def starts(self, X: np.ndarray) -> np.ndarray | None:
        """(K, dim) starts for designs X (K, 3), None before any design point is known."""
        if self.points is None or not len(self.points):
            return None
        z = to_unit(X)
        d2 = ((z[:, None, :] - self.unit[None, :, :]) ** 2).sum(axis=2)
        return self.points[d2.argmin(axis=1)]

    def add(self, X: np.ndarray, points: np.ndarray) -> None:
        """Designs X (K, 3) and their design points (K, dim); rows without one (NaN) are left out."""
        ok = np.all(np.isfinite(points), axis=1)
        self.unit = np.concatenate([self.unit, to_unit(X[ok])])
        self.points = points[ok] if self.points is None else np.concatenate([self.points, points[ok]])


def reliability(X: np.ndarray, params: ManipulatorParameters, settings: EvaluationSettings, *,
                mean: MeanSystem | None = None, u0: np.ndarray | None = None
                ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """R_f of K designs (K, 3) in one batched call of the reliability library: the (K,)
    arrays of :data:`RELIABILITY_KEYS` (``reliability_evaluations``: model runs), and the
    design points (K, dim) in standard-normal space (NaN rows: none). ``mean``: the
    designs' mean-point system; ``u0``: FORM's starts (K, dim) (default u = 0)."""
    from flexrbo_ros.reliability.limit_state import design_reliability

    if len(X) == 0:
        return {k: np.empty(0) for k in RELIABILITY_KEYS}, np.empty((0, 0))
    starts = {} if u0 is None else {"u0": u0}
    res = design_reliability(X, params, method=settings.method, samples=settings.samples, seed=settings.seed,
                             fidelity=settings.fidelity, uncertainty=settings.uncertainty, mean=mean, **starts)
    dim = len(res[0].variable_names)
    points = np.array([np.full(dim, np.nan) if r.design_point is None else r.design_point for r in res])
    return {
        "reliability": np.array([float(r.reliability) for r in res]),
        "beta": np.array([float(r.beta) for r in res]),
        "reliability_evaluations": np.array([int(r.evaluations) for r in res], dtype=float),
        "reliability_converged": np.array([bool(r.converged) for r in res], dtype=float),
    }, points


def _nominal(X, want, params: ManipulatorParameters, settings: EvaluationSettings,
             mean: MeanSystem) -> dict[str, np.ndarray]:
    """The cheap Table 1 quantities of ``want`` (everything but the reliability); ``mean``
    the designs' mean-point system."""
    out: dict[str, np.ndarray] = {}
    if "mass" in want:
        out["mass"] = obj.mass(X, params)
    if "static_tip_deflection" in want:
        out["static_tip_deflection"] = obj.static_tip_deflection(X, params)
    if "omega1" in want:
        out["omega1"] = mean.frequencies()[:, 0].copy()
    if "actuator_power" in want:
        out["actuator_power"] = obj.actuator_power(X, params, mean)
    if "sigma_omega1" in want:
        out["sigma_omega1"] = obj.sigma_omega1(
            X, params, n_samples=settings.sigma_samples, seed=settings.sigma_seed,
            uncertainty=settings.uncertainty)
    return out

def violates_operational_constraints(values: Mapping[str, np.ndarray], limits: Limits) -> np.ndarray:
    """(K,) bool: designs with h1 > 0 or h2 > 0, from their static tip deflection and
    omega_1: the designs whose reliability a type II problem may leave out."""
    h1, h2 = obj.operational_constraints(values["static_tip_deflection"], values["omega1"], limits)
    return (h1 > 0) | (h2 > 0)


def _column(entries: list[dict], name: str) -> np.ndarray:
    return np.array([e[name] for e in entries], dtype=float)


def _reliability_rows(X, entries, todo, params, settings, mean: MeanSystem, warm: WarmStarts | None,
                      cache: DesignCache) -> None:
    """Fill the reliability of the designs ``todo`` (indices) into their entries: from
    the cache, else computed in one call (from warm starts when ``warm`` is given; those
    answers are kept out of the cache, which holds answers of the design alone)."""
    warm = warm if settings.method in WARM_METHODS else None
    rows = todo if warm is not None else todo[cache.missing([entries[k] for k in todo], ["reliability"])]
    cache.runs_saved += int(sum(entries[k]["reliability_evaluations"] for k in np.setdiff1d(todo, rows)))
    if not len(rows):
        return
    vals, points = reliability(X[rows], params, settings, mean=mean.take(rows),
                               u0=None if warm is None else warm.starts(X[rows]))
    if warm is not None:  # a start only from an analysis that converged
        warm.add(X[rows], np.where(vals["reliability_converged"][:, None] == 1.0, points, np.nan))
    for i, k in enumerate(rows):
        if warm is None:
            entries[k].update({name: float(v[i]) for name, v in vals.items()})
        else:  # this call's answer only: a private entry
            entries[k] = {**entries[k], **{name: float(v[i]) for name, v in vals.items()}}


def evaluate_population(
    X,
    quantities: Iterable[str],
    params: ManipulatorParameters,
    settings: EvaluationSettings,
    *,
    skip_reliability: np.ndarray | None = None,
    skip_infeasible_reliability: bool = False,
    timings: dict | None = None,
    mean: MeanSystem | None = None,
    cache: DesignCache | None = None,
    warm: WarmStarts | None = None,
) -> dict[str, np.ndarray]:
    """The named quantities (natural signs, SI) of designs X (K, 3), computing only those.

    ``skip_reliability`` (K,) bool: designs whose R_f is not computed (reported as NaN,
    with 0 model runs). ``skip_infeasible_reliability``: also return static_tip_deflection
    and omega1, and skip the designs that :func:`violates_operational_constraints`.
    ``timings`` (optional dict) accumulates ``model_s`` and ``reliability_s``. ``mean``:
    the designs' mean-point system if built already; ``cache`` (default
    :data:`DESIGN_CACHE`) answers designs computed before; ``warm``: the run's
    :class:`WarmStarts` (default None: every FORM analysis starts at u = 0)."""
    X = validate_designs(X, params)
    want = list(dict.fromkeys(quantities))
    unknown = [q for q in want if q not in REPORTED]
    if unknown:
        raise ValueError(f"unknown quantities {unknown}; expected some of {REPORTED}")
    cache = DESIGN_CACHE if cache is None else cache
    mean = MeanSystem.of(X, params, mean)
    t0 = time.perf_counter()
    entries = cache.entries(X, params, settings)
    nominal = [q for q in want if q != "reliability"]
    if skip_infeasible_reliability and "reliability" in want:
        nominal += [q for q in OPERATIONAL_INPUTS if q not in nominal]
    rows = cache.missing(entries, nominal)
    if len(rows):
        for name, v in _nominal(X[rows], nominal, params, settings, mean.take(rows)).items():
            for i, k in enumerate(rows):
                entries[k][name] = float(v[i])
    out = {q: _column(entries, q) for q in nominal}
    t1 = time.perf_counter()
    if "reliability" in want:
        todo = np.ones(len(X), bool) if skip_reliability is None else ~np.asarray(skip_reliability, bool)
        if skip_infeasible_reliability:
            todo &= ~violates_operational_constraints(out, params.limits)
        _reliability_rows(X, entries, np.flatnonzero(todo), params, settings, mean, warm, cache)
        for name in RELIABILITY_KEYS:
            out[name] = np.array([e[name] if ok else np.nan for e, ok in zip(entries, todo)], dtype=float)
        out["reliability_evaluations"][~todo] = 0.0
    if timings is not None:
        timings["model_s"] = timings.get("model_s", 0.0) + (t1 - t0)
        timings["reliability_s"] = timings.get("reliability_s", 0.0) + (time.perf_counter() - t1)
    return out


@dataclass
class PopulationEvaluator:
    """What every evaluator of a problem does alike; subclasses implement :meth:`compute`.

    ``quantities`` default to what the problem needs (``spec.required``); pass
    :data:`~flexrbo_ros.optimisation.problems.REPORTED` for a full report.

    ``skip_infeasible_reliability`` (default True) leaves R_f out (NaN, then 0 in the
    value pymoo sees, flagged in ``reliability_skipped``) for designs that violate h1 or h2
    when R_f is only an objective (type II). That changes nothing in the search: pymoo's
    NSGA-II never reads the objectives of an infeasible design (survival splits by
    feasibility and orders the infeasible ones by constraint violation; the binary
    tournament compares violations whenever one side is infeasible). It is not done when
    R_f enters a constraint, because then it is part of the violation.

    ``model_runs`` counts the limit-state evaluations of the reliability analyses (an
    answer from the cache counts the runs it took when it was computed, so the count is
    a function of the designs alone).
    """

    spec: ProblemSpec
    params: ManipulatorParameters = field(default_factory=ManipulatorParameters)
    settings: EvaluationSettings = field(default_factory=EvaluationSettings)
    quantities: tuple[str, ...] | None = None
    skip_infeasible_reliability: bool = True
    model_runs: int = 0

    @property
    def wanted(self) -> tuple[str, ...]:
        return tuple(self.quantities) if self.quantities is not None else self.spec.required

    @property
    def skips(self) -> bool:
        """Whether designs that violate h1/h2 go without their reliability (see above)."""
        return (self.skip_infeasible_reliability and self.quantities is None and "reliability" in self.wanted
                and self.spec.operational_constraints and not self.spec.reliability_constraint)

    def compute(self, X: np.ndarray, want: tuple[str, ...], skip: bool) -> dict[str, np.ndarray]:
        """The quantities ``want`` of X; with ``skip``, also static_tip_deflection and
        omega1, and R_f NaN where :func:`violates_operational_constraints`."""
        raise NotImplementedError

    def __call__(self, X) -> dict[str, np.ndarray]:
        X = validate_designs(X, self.params)
        skip = self.skips
        out = dict(self.compute(X, self.wanted, skip))
        if skip:
            skipped = violates_operational_constraints(out, self.params.limits)
            out["reliability"] = np.where(skipped, 0.0, out["reliability"])  # never read by NSGA-II (see above)
            out["reliability_skipped"] = skipped.astype(float)
        if "reliability_evaluations" in out:
            self.model_runs += int(np.nansum(out["reliability_evaluations"]))
        return out


@dataclass
class InProcessEvaluator(PopulationEvaluator):
    """The default evaluator: the model and reliability libraries in this process.

    ``timings`` accumulates ``model_s`` / ``reliability_s``. ``warm_start`` (default
    False) starts each FORM analysis from the design point of the nearest design this
    evaluator analysed before (:class:`WarmStarts`, which says why it is off by default)."""

    timings: dict = field(default_factory=dict)
    warm_start: bool = False
    warm: WarmStarts = field(default_factory=WarmStarts, repr=False)

    def compute(self, X: np.ndarray, want: tuple[str, ...], skip: bool) -> dict[str, np.ndarray]:
        return evaluate_population(X, want, self.params, self.settings, skip_infeasible_reliability=skip,
                                   timings=self.timings, warm=self.warm if self.warm_start else None)
