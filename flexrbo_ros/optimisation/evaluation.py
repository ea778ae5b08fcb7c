"""Evaluators: objectives, constraints and reliability of a population.

The optimisation driver only ever sees a callable ``evaluator(X (K, 3)) -> {name: (K,)}``
(see :class:`~flexrbo_ros.optimisation.problems.RBDOProblem`). :class:`PopulationEvaluator`
holds what every evaluator does alike (which quantities a problem needs, which designs'
reliability may be left out, what the optimiser then sees); :class:`InProcessEvaluator`
computes in this process and the ROS optimiser node's evaluator asks the reliability
services. Everything returned is a deterministic function of the design (fixed seeds,
common random numbers for every design), which is what makes a resumed run equal an
uninterrupted one, and a run over ROS equal a run in process.

:func:`reliability` is the ONE place the optimisation calls the reliability library.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Iterable, Mapping

import numpy as np

from flexrbo_ros.model import objectives as obj
from flexrbo_ros.model.parameters import Limits, ManipulatorParameters, validate_designs

from .problems import REPORTED, ProblemSpec
from .settings import EVALUATION_OPTIONS, EvaluationSettings  # noqa: F401 - how a population is evaluated

#: the (K,) arrays of one reliability analysis per design
RELIABILITY_KEYS = ("reliability", "beta", "reliability_evaluations", "reliability_converged")


def reliability(X: np.ndarray, params: ManipulatorParameters, settings: EvaluationSettings) -> dict[str, np.ndarray]:
    """R_f of K designs (K, 3) in one batched call of the reliability library: the (K,)
    arrays of :data:`RELIABILITY_KEYS` (``reliability_evaluations``: model runs)."""
    from flexrbo_ros.reliability.limit_state import design_reliability

    if len(X) == 0:
        return {k: np.empty(0) for k in RELIABILITY_KEYS}
    res = design_reliability(X, params, method=settings.method, samples=settings.samples, seed=settings.seed,
                             fidelity=settings.fidelity, uncertainty=settings.uncertainty)
    return {
        "reliability": np.array([float(r.reliability) for r in res]),
        "beta": np.array([float(r.beta) for r in res]),
        "reliability_evaluations": np.array([int(r.evaluations) for r in res], dtype=float),
        "reliability_converged": np.array([bool(r.converged) for r in res], dtype=float),
    }


def _nominal(X, want, params: ManipulatorParameters, settings: EvaluationSettings) -> dict[str, np.ndarray]:
    """The cheap Table 1 quantities of ``want`` (everything but the reliability)."""
    out: dict[str, np.ndarray] = {}
    if "mass" in want:
        out["mass"] = obj.mass(X, params)
    if "static_tip_deflection" in want:
        out["static_tip_deflection"] = obj.static_tip_deflection(X, params)
    if "omega1" in want:
        out["omega1"] = obj.natural_frequencies(X, params, n=1)[:, 0].copy()
    if "actuator_power" in want:
        out["actuator_power"] = obj.actuator_power(X, params)
    if "sigma_omega1" in want:
        out["sigma_omega1"] = obj.sigma_omega1(
            X, params, n_samples=settings.sigma_samples, seed=settings.sigma_seed, uncertainty=settings.uncertainty)
    return out


def evaluate_population(
    X,
    quantities: Iterable[str],
    params: ManipulatorParameters,
    settings: EvaluationSettings,
    *,
    skip_reliability: np.ndarray | None = None,
    timings: dict | None = None,
) -> dict[str, np.ndarray]:
    """The named quantities (natural signs, SI) of designs X (K, 3), computing only those.

    ``skip_reliability`` (K,) bool: designs whose R_f is not computed (reported as NaN).
    ``timings`` (optional dict) accumulates ``model_s`` and ``reliability_s``."""
    X = validate_designs(X, params)
    want = list(dict.fromkeys(quantities))
    unknown = [q for q in want if q not in REPORTED]
    if unknown:
        raise ValueError(f"unknown quantities {unknown}; expected some of {REPORTED}")
    t0 = time.perf_counter()
    out = _nominal(X, want, params, settings)
    t1 = time.perf_counter()
    if "reliability" in want:
        K = len(X)
        todo = np.ones(K, bool) if skip_reliability is None else ~np.asarray(skip_reliability, bool)
        rel = {k: np.full(K, np.nan) for k in RELIABILITY_KEYS}
        if todo.any():
            for k, v in reliability(X[todo], params, settings).items():
                rel[k][todo] = v
        rel["reliability_evaluations"][~todo] = 0.0
        out.update(rel)
    if timings is not None:
        timings["model_s"] = timings.get("model_s", 0.0) + (t1 - t0)
        timings["reliability_s"] = timings.get("reliability_s", 0.0) + (time.perf_counter() - t1)
    return out


def violates_operational_constraints(values: Mapping[str, np.ndarray], limits: Limits) -> np.ndarray:
    """(K,) bool: designs with h1 > 0 or h2 > 0, from their static tip deflection and
    omega_1: the designs whose reliability a type II problem may leave out."""
    h1, h2 = obj.operational_constraints(values["static_tip_deflection"], values["omega1"], limits)
    return (h1 > 0) | (h2 > 0)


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

    ``model_runs`` counts the limit-state evaluations of the reliability analyses.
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

    ``timings`` accumulates ``model_s`` / ``reliability_s``."""

    timings: dict = field(default_factory=dict)

    def compute(self, X: np.ndarray, want: tuple[str, ...], skip: bool) -> dict[str, np.ndarray]:
        if not skip:
            return evaluate_population(X, want, self.params, self.settings, timings=self.timings)
        first = evaluate_population(X, [q for q in want if q != "reliability"] + ["static_tip_deflection", "omega1"],
                                    self.params, self.settings, timings=self.timings)
        mask = violates_operational_constraints(first, self.params.limits)
        rest = evaluate_population(X, ["reliability"], self.params, self.settings, skip_reliability=mask,
                                   timings=self.timings)
        return {**first, **rest}
