"""Requests in, message fields out: the reliability service's logic without ROS.

Every service request is turned into a validated *query* (a frozen dataclass of plain
Python/numpy values) by :func:`reliability_query` or :func:`designs_query`, which raise
:class:`RequestError` with a one-line reason for anything the library must not see:
non-finite or non-physical designs, unknown methods, fidelities or uncertainty modes,
absurd sample counts, negative seeds other than ``-1``. Empty strings and zeros mean
"the node's default" (the interface documents this), resolved here from
:class:`ServiceDefaults` (the node's ROS parameters).

Results come back as dicts keyed by the message field names (nested dicts for nested
messages), so that the node only copies them into messages and the same dicts can be
checked against the in-process library without rclpy. The reverse direction (message
fields -> the JSON of the in-process CLI commands) is here too, for ``flexrbo call``.

No rclpy import in this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from flexrbo_ros.model.dynamics import FIDELITIES
from flexrbo_ros.model.parameters import (DESIGN_NAMES, MAX_HUB_INERTIA, MIN_SECTION, ManipulatorParameters,
                                         within_bounds)
from flexrbo_ros.model.uncertainty import UNCERTAINTY_MODES

#: reliability methods the services accept (see :mod:`flexrbo_ros.reliability.limit_state`)
METHODS = ("form", "mcs", "lhs", "is")
#: sampling methods: they take ``samples``
SAMPLING_METHODS = ("mcs", "lhs", "is")
#: longest string field echoed back in a refusal message
_ECHO = 40


class RequestError(ValueError):
    """A refused request: the message goes back to the client as ``message``."""


@dataclass(frozen=True)
class ServiceDefaults:
    """What empty strings and zeros in a request stand for, and the request limits.

    The node declares one ROS parameter per field (same names)."""

    method: str = "form"
    samples: int = 0  #: 0 = the library's default for the method (15,000 MCS/LHS, 2,000 IS)
    seed: int = 0
    fidelity: str = "linear"
    uncertainty: str = "lumped"
    sigma_samples: int = 100  #: n_s for sigma_omega1 (the paper's 100)
    sigma_seed: int = 0  #: seed of the n_s samples of sigma_omega1
    max_samples: int = 200_000  #: per design; more is refused as absurd
    max_designs: int = 5_000  #: per EvaluateDesigns request
    max_total_samples: int = 5_000_000  #: designs x samples of one request (a nonlinear run counts NONLINEAR_COST)

    def validate(self) -> "ServiceDefaults":
        """Raise :class:`RequestError` (as a ParameterError-like ValueError) if invalid."""
        _choice("method", self.method, METHODS)
        _choice("fidelity", self.fidelity, FIDELITIES)
        _choice("uncertainty", self.uncertainty, UNCERTAINTY_MODES)
        for name in ("max_samples", "max_designs", "max_total_samples"):
            v = getattr(self, name)
            if not _is_int(v) or v < 1:
                raise RequestError(f"{name} must be an integer >= 1, got {v!r}")
        if not _is_int(self.samples) or not 0 <= self.samples <= self.max_samples:
            raise RequestError(f"samples must be 0 (library default) or 2..{self.max_samples}, got {self.samples!r}")
        if self.samples == 1:
            raise RequestError("samples must be 0 (library default) or >= 2")
        for name in ("seed", "sigma_seed"):
            v = getattr(self, name)
            if not _is_int(v) or v < 0:
                raise RequestError(f"{name} must be an integer >= 0, got {v!r}")
        if not _is_int(self.sigma_samples) or not 2 <= self.sigma_samples <= self.max_samples:
            raise RequestError(f"sigma_samples must be an integer in 2..{self.max_samples}, got {self.sigma_samples!r}")
        return self


@dataclass(frozen=True)
class ReliabilityQuery:
    """A validated reliability request for K designs (K = 1 for EvaluateReliability)."""

    designs: np.ndarray  #: (K, 3)
    method: str
    samples: int | None  #: None for form, else samples per design
    seed: int
    fidelity: str
    uncertainty: str


#: quantities of an EvaluateDesigns request (the Objectives message's Table 1 fields)
QUANTITIES = ("mass", "actuator_power", "sigma_omega1", "static_tip_deflection", "omega1", "omega2",
              "residual_vibration")


@dataclass(frozen=True)
class DesignsQuery:
    """A validated EvaluateDesigns request."""

    designs: np.ndarray  #: (K, 3)
    compute_reliability: bool
    reliability: ReliabilityQuery
    sigma_samples: int
    sigma_seed: int
    quantities: tuple[str, ...]  #: resolved: never empty
    skip_infeasible_reliability: bool

    @property
    def uncertainty(self) -> str:
        return self.reliability.uncertainty


# ----------------------------------------------------------------------------- helpers
def _is_int(v: Any) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def _show(value: Any) -> str:
    s = repr(value)
    return s if len(s) <= _ECHO else s[: _ECHO - 3] + "..."


def _choice(name: str, value: Any, choices: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise RequestError(f"unknown {name} {_show(value)}; expected one of {', '.join(choices)}")
    return value


def _resolve_str(name: str, value: Any, default: str, choices: Sequence[str]) -> str:
    if not isinstance(value, str):
        raise RequestError(f"{name} must be a string, got {_show(value)}")
    value = value.strip().lower() or default
    return _choice(name, value, choices)


def check_designs(designs: Any, params: ManipulatorParameters, max_designs: int) -> np.ndarray:
    """(K, 3) designs as floats; :class:`RequestError` unless finite and physical."""
    try:
        x = np.asarray(designs, dtype=float)
    except (TypeError, ValueError):
        raise RequestError("designs must be numbers [hub_inertia, thickness, width]") from None
    if x.size == 0:
        raise RequestError("no designs in the request")
    if x.ndim == 1 and x.size == 3:
        x = x[None, :]
    if x.ndim != 2 or x.shape[1] != 3:
        raise RequestError(f"a design has 3 values [hub_inertia, thickness, width], got shape {x.shape}")
    if x.shape[0] > max_designs:
        raise RequestError(f"{x.shape[0]} designs in one request; at most {max_designs}")
    length = params.link.length
    limits = np.array([MAX_HUB_INERTIA, length, length])
    lows = np.array([0.0, MIN_SECTION, MIN_SECTION])
    for k, row in enumerate(x):
        where = "" if x.shape[0] == 1 else f" (design {k})"
        for name, v, lo, hi in zip(DESIGN_NAMES, row, lows, limits):
            unit = "kg m^2" if name == "hub_inertia" else "m"
            if not math.isfinite(v):
                raise RequestError(f"{name} must be finite, got {float(v)!r}{where}")
            if v <= 0:
                raise RequestError(f"{name} must be > 0, got {float(v)!r}{where}")
            if v > hi:
                raise RequestError(f"{name} = {float(v)!r} {unit} is not physical for this link (at most {hi:g} {unit}){where}")
            if v < lo:
                raise RequestError(f"{name} = {float(v)!r} {unit} is not physical (at least {lo:g} {unit}){where}")
    return x


#: cost of one nonlinear model run in linear ones (bench/bench_model.py: 15.7 ms against
#: 0.029 ms per sample, 540x), for the request limits
NONLINEAR_COST = 500
#: model runs a FORM analysis of one design is counted as, for the request limits (the
#: median is 22 and few need more than 50; bench/bench_reliability.py)
FORM_RUNS = 50


def _samples(method: str, samples: Any, defaults: ServiceDefaults, K: int) -> int | None:
    if not _is_int(samples) or samples < 0:
        raise RequestError(f"samples must be an integer >= 0, got {_show(samples)}")
    samples = int(samples)
    if method == "form":
        return None  # FORM spends what it needs; a sample count does not apply
    if samples == 0:
        samples = defaults.samples
    if samples == 0:
        from flexrbo_ros.reliability.limit_state import DEFAULT_SAMPLES

        samples = DEFAULT_SAMPLES[method]
    if samples < 2:
        raise RequestError(f"samples must be >= 2 for {method}, got {samples}")
    if samples > defaults.max_samples:
        raise RequestError(f"samples = {samples} is more than this node allows ({defaults.max_samples} per design)")
    if samples * K > defaults.max_total_samples:
        raise RequestError(f"{K} designs x {samples} samples is more than this node allows "
                           f"({defaults.max_total_samples} in one request)")
    return samples


def _seed(seed: Any, defaults: ServiceDefaults, field: str = "seed") -> int:
    if not _is_int(seed):
        raise RequestError(f"{field} must be an integer, got {_show(seed)}")
    if seed == -1:
        return int(defaults.seed)
    if seed < 0:
        raise RequestError(f"{field} must be >= 0, or -1 for the node default, got {seed}")
    return int(seed)


# ----------------------------------------------------------------------------- queries
def reliability_query(designs: Any, method: Any = "", samples: Any = 0, seed: Any = -1,
                      fidelity: Any = "", uncertainty: Any = "", *,
                      defaults: ServiceDefaults | None = None,
                      params: ManipulatorParameters | None = None) -> ReliabilityQuery:
    """Validate the fields of an EvaluateReliability request (or the reliability part of
    an EvaluateDesigns request); ``designs`` is ``(3,)`` or ``(K, 3)``."""
    defaults = defaults or ServiceDefaults()
    params = params or ManipulatorParameters()
    x = check_designs(designs, params, defaults.max_designs)
    method = _resolve_str("method", method, defaults.method, METHODS)
    fidelity = _resolve_str("fidelity", fidelity, defaults.fidelity, FIDELITIES)
    uncertainty = _resolve_str("uncertainty", uncertainty, defaults.uncertainty, UNCERTAINTY_MODES)
    n = _samples(method, samples, defaults, len(x))
    if fidelity == "nonlinear":
        # the integrator costs about NONLINEAR_COST linear runs per sample: bound the work, not
        # the count (200,000 nonlinear samples were accepted and ran about 35 min, uncancellable)
        runs = (n or 0) + (FORM_RUNS if method in ("form", "is") else 0)
        if len(x) * runs * NONLINEAR_COST > defaults.max_total_samples:
            raise RequestError(
                f"{len(x)} design(s) x {'about ' if method in ('form', 'is') else ''}{runs} runs of the nonlinear model "
                f"(each costs about {NONLINEAR_COST} linear ones) is more than this node allows in one request "
                f"(max_total_samples = {defaults.max_total_samples} linear runs: "
                f"{defaults.max_total_samples // NONLINEAR_COST} nonlinear ones)")
    return ReliabilityQuery(x, method, n, _seed(seed, defaults), fidelity, uncertainty)


def designs_query(designs: Any, compute_reliability: Any = False, method: Any = "", samples: Any = 0,
                  seed: Any = -1, fidelity: Any = "", uncertainty: Any = "", sigma_samples: Any = 0,
                  sigma_seed: Any = -1, quantities: Sequence[str] = (), skip_infeasible_reliability: Any = False,
                  *, defaults: ServiceDefaults | None = None,
                  params: ManipulatorParameters | None = None) -> DesignsQuery:
    """Validate the fields of an EvaluateDesigns request."""
    defaults = defaults or ServiceDefaults()
    for name, flag in (("compute_reliability", compute_reliability),
                       ("skip_infeasible_reliability", skip_infeasible_reliability)):
        if not isinstance(flag, (bool, np.bool_)):
            raise RequestError(f"{name} must be a bool")
    if isinstance(quantities, str):
        raise RequestError("quantities must be a list of names")
    wanted = []
    for q in quantities:
        q = q.strip().lower() if isinstance(q, str) else q
        _choice("quantity", q, QUANTITIES)
        if q not in wanted:
            wanted.append(q)
    rq = reliability_query(designs, method, samples, seed, fidelity, uncertainty, defaults=defaults, params=params)
    if not _is_int(sigma_samples) or sigma_samples < 0:
        raise RequestError(f"sigma_samples must be an integer >= 0, got {_show(sigma_samples)}")
    n_s = int(sigma_samples) or int(defaults.sigma_samples)
    if not 2 <= n_s <= defaults.max_samples:
        raise RequestError(f"sigma_samples must be in 2..{defaults.max_samples}, got {n_s}")
    if n_s * len(rq.designs) > defaults.max_total_samples:
        raise RequestError(f"{len(rq.designs)} designs x {n_s} sigma samples is more than this node allows "
                           f"({defaults.max_total_samples} in one request)")
    return DesignsQuery(rq.designs, bool(compute_reliability), rq, n_s,
                        _seed(sigma_seed, ServiceDefaults(seed=defaults.sigma_seed), "sigma_seed"),
                        tuple(q for q in QUANTITIES if q in wanted) or QUANTITIES,
                        bool(skip_infeasible_reliability))


# ----------------------------------------------------------------------------- results -> fields
def _f(v: Any) -> float:
    return float("nan") if v is None else float(v)


def design_fields(x: Iterable[float]) -> dict[str, float]:
    """Design message fields of ``[I_m1, h, b]``."""
    return {name: float(v) for name, v in zip(DESIGN_NAMES, x)}


def design_of(fields: Mapping[str, float]) -> list[float]:
    return [float(fields[name]) for name in DESIGN_NAMES]


def reliability_fields(result: Any, method: str, elapsed_s: float) -> dict[str, Any]:
    """EvaluateReliability.Response fields of one library result (success answer)."""
    pf = float(result.failure_probability)
    dp = result.design_point
    phys = getattr(result, "design_point_physical", None)
    names = getattr(result, "physical_names", None)
    ci = getattr(result, "ci95", None)
    return {
        "success": True,
        "message": str(result.message),
        "reliability": float(result.reliability),
        "beta": float(result.beta),
        "failure_probability": pf,
        "model_evaluations": int(result.evaluations),
        "converged": bool(result.converged),
        "design_point_standard": [] if dp is None else [float(v) for v in np.ravel(dp)],
        "design_point_physical": [] if phys is None else [float(v) for v in np.ravel(phys)],
        "design_point_names": [] if (names is None or dp is None) else [str(n) for n in names],
        "std_error": float(getattr(result, "std_error", 0.0) or 0.0),
        "coefficient_of_variation": float(getattr(result, "coefficient_of_variation", float("nan"))),
        "ci95": [pf, pf] if ci is None else [float(ci[0]), float(ci[1])],
        "elapsed_s": float(elapsed_s),
        "method": method,
    }


def refusal_reliability_fields(message: str, method: str = "") -> dict[str, Any]:
    """EvaluateReliability.Response fields of a refused or failed request (``method`` is
    echoed only if it is a known one)."""
    nan = float("nan")
    method = method if method in METHODS else ""
    return {"success": False, "message": message, "reliability": nan, "beta": nan,
            "failure_probability": nan, "model_evaluations": 0, "converged": False,
            "design_point_standard": [], "design_point_physical": [], "design_point_names": [],
            "std_error": nan, "coefficient_of_variation": nan, "ci95": [nan, nan], "elapsed_s": 0.0,
            "method": method}


#: quantities of :class:`flexrbo_ros.model.objectives.Objectives` copied to the message
OBJECTIVE_FIELDS = ("mass", "actuator_power", "sigma_omega1", "static_tip_deflection", "omega1",
                    "omega2", "residual_vibration", "h1", "h2")


def objectives_fields(obj: Any, k: int, reliability: Any | None = None) -> dict[str, Any]:
    """Objectives message fields of design ``k`` of a library ``Objectives`` batch, with
    its reliability result if one was computed (else reliability and beta are NaN)."""
    values: dict[str, Any] = {name: getattr(obj, name)[k: k + 1] for name in QUANTITIES + ("h1", "h2")}
    if reliability is not None:
        values["reliability"] = [float(reliability.reliability)]
        values["beta"] = [float(reliability.beta)]
        values["reliability_evaluations"] = [int(reliability.evaluations)]
        values["reliability_converged"] = [float(bool(reliability.converged))]
    return values_fields(obj.designs[k: k + 1], values, None, 0, feasible=bool(obj.feasible[k]),
                         within=bool(obj.within_bounds[k]))


def values_fields(designs: np.ndarray, values: Mapping[str, Any], limits: Any, k: int, *,
                  feasible: bool | None = None, within: bool | None = None) -> dict[str, Any]:
    """Objectives message fields of design ``k`` from ``{quantity: (K,) values}`` (the
    evaluator format; ``reliability``, ``beta``, ``reliability_evaluations`` optional).
    Quantities absent are NaN; ``h1``/``h2`` come from ``values`` or are derived from
    ``static_tip_deflection``/``omega1`` with ``limits`` (a Limits), else NaN."""
    nan = float("nan")
    out: dict[str, Any] = {"design": design_fields(designs[k])}
    for name in QUANTITIES:
        out[name] = float(values[name][k]) if name in values else nan
    for h, q in (("h1", "static_tip_deflection"), ("h2", "omega1")):
        if h in values:
            out[h] = float(values[h][k])
        elif limits is not None and q in values:
            v = float(values[q][k])
            out[h] = v - limits.static_deflection if h == "h1" else limits.min_frequency - v
        else:
            out[h] = nan
    out["feasible"] = bool(out["h1"] <= 0 and out["h2"] <= 0) if feasible is None else bool(feasible)
    out["within_bounds"] = bool(within_bounds(np.asarray(designs[k], float)[None])[0]) if within is None else bool(within)
    for name in ("reliability", "beta"):
        out[name] = float(values[name][k]) if name in values else nan
    ev = values.get("reliability_evaluations")
    out["model_evaluations"] = int(ev[k]) if ev is not None and math.isfinite(float(ev[k])) else 0
    conv = values.get("reliability_converged")
    out["reliability_converged"] = bool(conv is not None and float(conv[k]) == 1.0)
    return out


def quantities_of(objectives: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    """Objectives fields of K designs -> ``{quantity: (K,) array}`` (the evaluator format
    of :mod:`flexrbo_ros.optimisation`), plus ``designs`` (K, 3)."""
    out: dict[str, np.ndarray] = {}
    names = OBJECTIVE_FIELDS + ("reliability", "beta", "model_evaluations")
    for name in names:
        out[name] = np.array([float(o[name]) for o in objectives], dtype=float)
    # NaN where the reliability was not computed (the message's bool is then false)
    out["reliability_converged"] = np.array([float(bool(o["reliability_converged"])) for o in objectives])
    out["reliability_converged"][np.isnan(out["reliability"])] = np.nan
    out["feasible"] = np.array([bool(o["feasible"]) for o in objectives])
    out["within_bounds"] = np.array([bool(o["within_bounds"]) for o in objectives])
    out["designs"] = np.array([design_of(o["design"]) for o in objectives], dtype=float).reshape(-1, 3)
    return out


def objectives_record(fields: Mapping[str, Any], with_reliability: bool = False) -> dict[str, Any]:
    """Objectives message fields -> the record of ``Objectives.records()`` (the JSON of
    ``flexrbo evaluate``), with ``reliability``/``beta``/``model_evaluations`` added when
    they were computed, or always with ``with_reliability`` (None where not finite, e.g.
    a design whose reliability was skipped)."""
    out: dict[str, Any] = {"design": design_of(fields["design"])}
    for name in ("mass", "actuator_power", "sigma_omega1", "static_tip_deflection", "omega1", "omega2",
                 "residual_vibration"):
        out[name] = float(fields[name])
    h1, h2 = float(fields["h1"]), float(fields["h2"])
    # the message's bool cannot say "not computed": None when a constraint was not
    out["feasible"] = bool(fields["feasible"]) if math.isfinite(h1) and math.isfinite(h2) else None
    out["within_bounds"] = bool(fields["within_bounds"])
    out["constraints"] = {"h1": h1, "h2": h2}
    rel = float(fields["reliability"])
    if math.isfinite(rel) or with_reliability:
        out["reliability"] = _jsonable_float(rel)
        out["beta"] = _jsonable_float(fields["beta"])
        out["model_evaluations"] = int(fields["model_evaluations"])
        out["reliability_converged"] = bool(fields["reliability_converged"]) if math.isfinite(rel) else None
    return out


def _jsonable_float(v: Any) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def reliability_record(fields: Mapping[str, Any], design: Sequence[float] | None = None) -> dict[str, Any]:
    """EvaluateReliability.Response fields -> the JSON of ``flexrbo reliability --json``.

    The keys and values are those of the in-process command, except the ones the
    service does not carry (``status``, ``importance_factors``, ``iterations``, ``samples``,
    ``variable_names``), which are left out."""
    names = list(fields["design_point_names"])
    phys = [float(v) for v in fields["design_point_physical"]]
    std = [float(v) for v in fields["design_point_standard"]]
    sampling = fields["method"] != "form"
    ci = [_jsonable_float(v) for v in fields["ci95"]]
    out = {"method": fields["method"]}
    if design is not None:
        out["design"] = [float(v) for v in design]
    out.update({
        "reliability": _jsonable_float(fields["reliability"]),
        "beta": _jsonable_float(fields["beta"]),
        "failure_probability": _jsonable_float(fields["failure_probability"]),
        "model_evaluations": int(fields["model_evaluations"]),
        "converged": bool(fields["converged"]),
        "message": fields["message"],
        "design_point": std or None,
        "design_point_physical": dict(zip(names, phys)) if std and phys else None,
        "std_error": _jsonable_float(fields["std_error"]) if sampling else None,
        "coefficient_of_variation": _jsonable_float(fields["coefficient_of_variation"]) if sampling else None,
        "ci95": ci if sampling else None,
        "reliability_ci95": ([None if v is None else 1.0 - v for v in ci[::-1]]) if sampling else None,
        "elapsed_s": float(fields["elapsed_s"]),
    })
    return out



# ----------------------------------------------------------------------------- optimise goals
@dataclass(frozen=True)
class OptimiseJob:
    """A validated Optimise goal: what :func:`flexrbo_ros.optimisation.optimise` runs."""

    spec: Any  #: ProblemSpec with its R(l)
    settings: Any  #: OptimiserSettings
    evaluation: Any  #: EvaluationSettings
    output_dir: str
    resume: bool
    plots: bool
    #: resume without a number of generations: keep the checkpoint's total
    resume_generations: bool = False


def default_output_dir(root: str, spec: Any) -> str:
    """``root/<problem>`` (``root/<problem>_R<R(l)>`` with a reliability bound)."""
    import os

    name = spec.name + (f"_R{spec.min_reliability:g}" if spec.reliability_constraint else "")
    return os.path.join(root, name)


def optimise_job(problem: Any, min_reliability: Any = 0.0, population: Any = 0, generations: Any = 0,
                 seed: Any = -1, method: Any = "", fidelity: Any = "", output_dir: Any = "", resume: Any = False,
                 samples: Any = 0, reliability_seed: Any = -1, uncertainty: Any = "", crossover_prob: Any = 0.0,
                 no_plots: Any = False, *, output_root: str = "results") -> OptimiseJob:
    """Validate the fields of an Optimise goal (0, -1 and empty mean the defaults of
    ``flexrbo optimise``); :class:`RequestError` with the reason otherwise."""
    from flexrbo_ros.optimisation.driver import OptimiserSettings
    from flexrbo_ros.optimisation.evaluation import EvaluationSettings
    from flexrbo_ros.optimisation.problems import problem_spec

    if not isinstance(problem, str) or not problem.strip():
        raise RequestError("the goal names no problem (one of I-a, I-b, I-c, II-d, II-e, II-f, III-g, III-h)")
    try:
        spec = problem_spec(problem.strip())
        r = float(min_reliability)
        if not math.isfinite(r):
            raise RequestError(f"min_reliability must be finite, got {r!r}")
        if r != 0.0 or spec.reliability_constraint:
            spec = spec.with_min_reliability(r)
        for name, v in (("population", population), ("generations", generations), ("samples", samples)):
            if not _is_int(v) or v < 0:
                raise RequestError(f"{name} must be an integer >= 0, got {_show(v)}")
        if population and population > 100_000 or generations and generations > 1_000_000:
            raise RequestError("population and generations must be at most 100000 and 1000000")
        cp = float(crossover_prob)
        if not math.isfinite(cp):
            raise RequestError(f"crossover_prob must be finite, got {cp!r}")
        defaults = OptimiserSettings()
        settings = OptimiserSettings(population=int(population) or defaults.population,
                                     generations=int(generations) or defaults.generations,
                                     seed=_seed(seed, ServiceDefaults(seed=defaults.seed)),
                                     crossover_prob=cp or defaults.crossover_prob)
        method = _resolve_str("method", method, "form", METHODS)
        evaluation = EvaluationSettings(
            method=method, samples=(int(samples) or None) if method != "form" else None,
            seed=_seed(reliability_seed, ServiceDefaults(seed=0), "reliability_seed"),
            uncertainty=_resolve_str("uncertainty", uncertainty, "lumped", UNCERTAINTY_MODES),
            fidelity=_resolve_str("fidelity", fidelity, "linear", FIDELITIES))
    except RequestError:
        raise
    except ValueError as exc:  # the library's own validation (ProblemError is a ValueError)
        raise RequestError(str(exc)) from None
    if method == "form" and _is_int(samples) and samples:
        raise RequestError("samples applies to the sampling methods (mcs, lhs, is), not to form")
    if not isinstance(output_dir, str):
        raise RequestError("output_dir must be a string")
    out = output_dir.strip() or default_output_dir(output_root, spec)
    return OptimiseJob(spec, settings, evaluation, out, bool(resume), not bool(no_plots),
                       resume_generations=bool(resume) and not generations)


def solution_fields(solution: Mapping[str, Any]) -> dict[str, Any]:
    """Objectives message fields of one solution of the optimisation result JSON."""
    nan = float("nan")
    x = [float(v) for v in solution["design"]]
    cons = solution.get("constraints", {})
    out: dict[str, Any] = {"design": design_fields(x)}
    for name in QUANTITIES:
        v = solution.get(name)
        out[name] = nan if v is None else float(v)
    for name in ("reliability", "beta"):
        v = solution.get(name)
        out[name] = nan if v is None else float(v)
    out["h1"] = float(cons["h1"]) if cons.get("h1") is not None else nan
    out["h2"] = float(cons["h2"]) if cons.get("h2") is not None else nan
    out["feasible"] = bool(solution.get("feasible", False))
    out["within_bounds"] = bool(within_bounds(np.asarray(x)[None])[0])
    out["model_evaluations"] = 0
    out["reliability_converged"] = bool(solution.get("reliability_converged") or False)
    return out
