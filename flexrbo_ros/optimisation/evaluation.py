"""The in-process evaluator: objectives, constraints and reliability of a population.

The optimisation driver only ever sees a callable ``evaluator(X (K, 3)) -> {name: (K,)}``
(see :class:`~flexrbo_ros.optimisation.problems.RBDOProblem`). This module provides the
default one, which calls the model and reliability libraries in this process; the ROS
optimiser node replaces it by one that calls the evaluation services. Everything it
returns is a deterministic function of the design (fixed seeds, common random numbers
for every design), which is what makes a resumed run equal an uninterrupted one.

:func:`reliability` is the ONE place that calls the reliability library.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Iterable

import numpy as np

from flexrbo_ros.model import objectives as obj
from flexrbo_ros.model.parameters import ManipulatorParameters, validate_designs

from .problems import REPORTED, ProblemSpec, constraint_values

RELIABILITY_METHODS = ("form", "mcs", "lhs", "is")
UNCERTAINTY_MODES = ("lumped", "field")
FIDELITIES = ("linear", "nonlinear")


@dataclass(frozen=True)
class EvaluationSettings:
    """How objectives and reliability are computed (seeds fixed: R_f is a function of x_d).

    ``method``: reliability by ``form`` (default; the paper's optimisation uses FORM's
    cost, Table 2), ``mcs`` (plain random), ``lhs`` (the paper's MCS) or ``is``;
    ``samples`` per design for the sampling methods (None: the library default);
    ``seed`` of the reliability samples, the same for every design (common random
    numbers keep R_f smooth in x_d for the optimiser); ``sigma_samples``/``sigma_seed``
    the n_s LHS points of sigma_omega1 (paper: n_s = 100).
    """

    method: str = "form"
    samples: int | None = None
    seed: int = 0
    sigma_samples: int = 100
    sigma_seed: int = 0
    uncertainty: str = "lumped"
    fidelity: str = "linear"

    def __post_init__(self) -> None:
        if self.method not in RELIABILITY_METHODS:
            raise ValueError(f"reliability method must be one of {', '.join(RELIABILITY_METHODS)}, got {self.method!r}")
        if self.samples is not None:
            if self.method == "form":
                raise ValueError("samples applies to the sampling methods (mcs, lhs, is), not to form")
            if isinstance(self.samples, bool) or not isinstance(self.samples, (int, np.integer)) or self.samples < 2:
                raise ValueError(f"samples must be an integer >= 2, got {self.samples!r}")
        for name in ("seed", "sigma_seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {v!r}")
        if isinstance(self.sigma_samples, bool) or not isinstance(self.sigma_samples, (int, np.integer)) or self.sigma_samples < 2:
            raise ValueError(f"sigma_samples must be an integer >= 2, got {self.sigma_samples!r}")
        if self.uncertainty not in UNCERTAINTY_MODES:
            raise ValueError(f"uncertainty must be one of {UNCERTAINTY_MODES}, got {self.uncertainty!r}")
        if self.fidelity not in FIDELITIES:
            raise ValueError(f"fidelity must be one of {FIDELITIES}, got {self.fidelity!r}")

    def to_dict(self) -> dict:
        return asdict(self)


def reliability(X: np.ndarray, params: ManipulatorParameters, settings: EvaluationSettings) -> dict[str, np.ndarray]:
    """R_f of K designs (K, 3) in one batched call of the reliability library.

    Returns ``reliability``, ``beta``, ``reliability_evaluations`` (model runs) and
    ``reliability_converged``, each (K,)."""
    from flexrbo_ros.reliability.limit_state import design_reliability

    K = len(X)
    if K == 0:
        return {k: np.empty(0) for k in ("reliability", "beta", "reliability_evaluations", "reliability_converged")}
    res = design_reliability(
        X, params, method=settings.method, samples=settings.samples, seed=settings.seed,
        fidelity=settings.fidelity, uncertainty=settings.uncertainty,
    )
    return {
        "reliability": np.array([float(r.reliability) for r in res]),
        "beta": np.array([float(r.beta) for r in res]),
        "reliability_evaluations": np.array([int(r.evaluations) for r in res], dtype=float),
        "reliability_converged": np.array([bool(r.converged) for r in res], dtype=float),
    }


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
    K = len(X)
    out: dict[str, np.ndarray] = {}
    t0 = time.perf_counter()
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
    t1 = time.perf_counter()
    if "reliability" in want:
        todo = np.ones(K, bool) if skip_reliability is None else ~np.asarray(skip_reliability, bool)
        rel = {k: np.full(K, np.nan) for k in ("reliability", "beta", "reliability_evaluations", "reliability_converged")}
        if todo.any():
            sub = reliability(X[todo], params, settings)
            for k, v in sub.items():
                rel[k][todo] = v
        rel["reliability_evaluations"][~todo] = 0.0
        out.update(rel)
    t2 = time.perf_counter()
    if timings is not None:
        timings["model_s"] = timings.get("model_s", 0.0) + (t1 - t0)
        timings["reliability_s"] = timings.get("reliability_s", 0.0) + (t2 - t1)
    return out


@dataclass
class InProcessEvaluator:
    """Default evaluator of a problem: ``evaluator(X) -> {quantity: (K,)}`` in this process.

    ``quantities`` default to what the problem needs (``spec.required``); pass
    :data:`~flexrbo_ros.optimisation.problems.REPORTED` for a full report.

    ``skip_infeasible_reliability`` (default True) leaves R_f out (NaN, then 0 in the
    value pymoo sees) for designs that violate h1 or h2 when R_f is only an objective
    (Type II). That changes nothing in the search: pymoo's NSGA-II never reads the
    objectives of an infeasible design (survival splits by feasibility and orders the
    infeasible ones by constraint violation; the binary tournament compares violations
    whenever one side is infeasible). It is not done when R_f enters a constraint,
    because then it is part of the violation.

    ``timings`` accumulates ``model_s`` / ``reliability_s`` and ``model_runs`` counts
    the limit-state evaluations (model runs of the reliability analysis).
    """

    spec: ProblemSpec
    params: ManipulatorParameters = field(default_factory=ManipulatorParameters)
    settings: EvaluationSettings = field(default_factory=EvaluationSettings)
    quantities: tuple[str, ...] | None = None
    skip_infeasible_reliability: bool = True
    timings: dict = field(default_factory=dict)
    model_runs: int = 0

    def __call__(self, X) -> dict[str, np.ndarray]:
        want = tuple(self.quantities) if self.quantities is not None else self.spec.required
        X = validate_designs(X, self.params)
        skip = None
        can_skip = (self.skip_infeasible_reliability and "reliability" in want and self.quantities is None
                    and self.spec.operational_constraints and not self.spec.reliability_constraint)
        if can_skip:
            first = evaluate_population(X, [q for q in want if q != "reliability"] + ["static_tip_deflection", "omega1"],
                                        self.params, self.settings, timings=self.timings)
            g = constraint_values(self.spec, first, self.params.limits)
            skip = (g["h1"] > 0) | (g["h2"] > 0)
            rest = evaluate_population(X, ["reliability"], self.params, self.settings,
                                       skip_reliability=skip, timings=self.timings)
            out = {**first, **rest}
            out["reliability"] = np.where(skip, 0.0, out["reliability"])  # never read by NSGA-II (see above)
        else:
            out = evaluate_population(X, want, self.params, self.settings, timings=self.timings)
        if "reliability_evaluations" in out:
            self.model_runs += int(np.nansum(out["reliability_evaluations"]))
        if skip is not None:
            out["reliability_skipped"] = skip.astype(float)
        return out


def full_evaluator(spec: ProblemSpec, params: ManipulatorParameters, settings: EvaluationSettings) -> InProcessEvaluator:
    """Evaluator of every reported quantity (for the final solutions of a run)."""
    return InProcessEvaluator(spec, params, settings, quantities=REPORTED, skip_infeasible_reliability=False)


def finite_or_none(v: float):
    v = float(v)
    return v if math.isfinite(v) else None
