"""Requests in, validated queries out: what the nodes check before the library sees a value.

Every service request and action goal becomes a *query* (a frozen dataclass of plain
Python/numpy values) by :func:`reliability_query`, :func:`designs_query` or
:func:`optimise_job`, which raise :class:`RequestError` with a one-line reason for
anything the library must not see: non-finite or non-physical designs, unknown methods,
fidelities or uncertainty modes, absurd sample counts or work, negative seeds other than
``-1``. Empty strings, zeros and ``-1`` seeds mean "the default" (the interface documents
this): the node's own (:class:`~.declarations.ServiceDefaults`) for the services, the
in-process defaults of ``flexrbo optimise`` for a goal. Each field is checked by its
declaration in :mod:`.declarations`; this module adds the rules that tie fields together.
No rclpy.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from flexrbo_ros.model.parameters import ManipulatorParameters, ParameterError, validate_designs
from flexrbo_ros.optimisation.driver import OptimiserSettings
from flexrbo_ros.optimisation.evaluation import EvaluationSettings
from flexrbo_ros.optimisation.problems import ProblemSpec, problem_spec
from flexrbo_ros.optimisation.run import inside_root
from flexrbo_ros.options import OptionError
from flexrbo_ros.reliability.limit_state import DEFAULT_SAMPLES

from .declarations import DESIGNS_REQUEST, OPTIMISE_GOAL, QUANTITIES, RELIABILITY_REQUEST, ServiceDefaults

#: cost of one nonlinear model run in linear ones (bench/bench_model.py measures about 540x),
#: for the request limits
NONLINEAR_COST = 500
#: model runs a FORM analysis of one design is counted as, for the request limits (the
#: median is 22 and few need more than 50; bench/bench_reliability.py)
FORM_RUNS = 50


class RequestError(ValueError):
    """A refused request: the message goes back to the client as ``message``."""


@dataclass(frozen=True)
class ReliabilityQuery:
    """A validated reliability request for K designs (K = 1 for EvaluateReliability)."""

    designs: np.ndarray  #: (K, 3)
    method: str
    samples: int | None  #: None for form, else samples per design
    seed: int
    fidelity: str
    uncertainty: str

    @property
    def sample_runs(self) -> int:
        """Model runs of its samples (0 for FORM, which spends what it needs)."""
        return len(self.designs) * (self.samples or 0)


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


@dataclass(frozen=True)
class OptimiseJob:
    """A validated Optimise goal: what :func:`flexrbo_ros.optimisation.run.run` runs."""

    spec: ProblemSpec  #: with its R(l)
    settings: OptimiserSettings
    evaluation: EvaluationSettings
    output_dir: str
    resume: bool
    plots: bool
    #: resume without a number of generations: keep the checkpoint's total
    resume_generations: bool = False


def _refusing(fn):
    """The library's and the declarations' own errors become :class:`RequestError`."""

    def wrapped(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except RequestError:
            raise
        except (OptionError, ParameterError, ValueError) as exc:
            raise RequestError(str(exc)) from None

    wrapped.__name__, wrapped.__doc__, wrapped.__wrapped__ = fn.__name__, fn.__doc__, fn
    return wrapped


def check_designs(designs: Any, params: ManipulatorParameters, max_designs: int) -> np.ndarray:
    """(K, 3) designs as floats; :class:`RequestError` unless finite, physical and at most
    ``max_designs``."""
    if np.size(designs) == 0:
        raise RequestError("no designs in the request")
    try:
        x = validate_designs(designs, params)
    except ParameterError as exc:
        raise RequestError(str(exc)) from None
    if x.shape[0] > max_designs:
        raise RequestError(f"{x.shape[0]} designs in one request; at most {max_designs}")
    return x


def _samples(method: str, samples: int, defaults: ServiceDefaults) -> int | None:
    """Samples per design of a sampling request (None for FORM, which spends what it needs)."""
    if method == "form":
        return None
    samples = samples or defaults.samples or DEFAULT_SAMPLES[method]
    if samples < 2:
        raise RequestError(f"samples must be >= 2 for {method}, got {samples}")
    return samples


def _runs_per_design(method: str, samples: int | None) -> int:
    """Model runs one design of a request takes: its samples, plus FORM's typical spend
    for FORM and for the design point of importance sampling."""
    return (samples or 0) + (FORM_RUNS if method in ("form", "is") else 0)


def _check_samples(samples: int | None, K: int, defaults: ServiceDefaults) -> None:
    """The node's limits on samples per design and per request."""
    if samples is None:
        return
    if samples > defaults.max_samples:
        raise RequestError(f"samples = {samples} is more than this node allows ({defaults.max_samples} per design)")
    if samples * K > defaults.max_total_samples:
        raise RequestError(f"{K} designs x {samples} samples is more than this node allows "
                           f"({defaults.max_total_samples} in one request)")


def _check_time(method: str, samples: int | None, K: int, fidelity: str, defaults: ServiceDefaults,
                seconds_per_run: float | None) -> None:
    """Refuse a request whose predicted computation, from the node's measured cost of one
    linear model run, exceeds ``max_request_seconds`` (a service call cannot be cancelled)."""
    if not seconds_per_run:
        return
    runs = K * _runs_per_design(method, samples)
    runs *= NONLINEAR_COST if fidelity == "nonlinear" else 1
    predicted = runs * seconds_per_run
    if predicted > defaults.max_request_seconds:
        raise RequestError(f"this request would take about {predicted:.0f} s here ({runs} linear model runs at "
                           f"{1e6 * seconds_per_run:.0f} us each, measured at start-up); this node allows "
                           f"{defaults.max_request_seconds:g} s per request (max_request_seconds): split it or ask "
                           f"for fewer samples")


def _check_nonlinear_work(method: str, samples: int | None, K: int, defaults: ServiceDefaults) -> None:
    """A nonlinear run costs about NONLINEAR_COST linear ones: bound the work, not the count."""
    runs = _runs_per_design(method, samples)
    if K * runs * NONLINEAR_COST > defaults.max_total_samples:
        about = "about " if method in ("form", "is") else ""
        raise RequestError(
            f"{K} design(s) x {about}{runs} runs of the nonlinear model (each costs about {NONLINEAR_COST} linear "
            f"ones) is more than this node allows in one request (max_total_samples = {defaults.max_total_samples} "
            f"linear runs: {defaults.max_total_samples // NONLINEAR_COST} nonlinear ones)")


@_refusing
def reliability_query(designs: Any, method: Any = "", samples: Any = 0, seed: Any = -1,
                      fidelity: Any = "", uncertainty: Any = "", *,
                      defaults: ServiceDefaults | None = None,
                      params: ManipulatorParameters | None = None,
                      seconds_per_run: float | None = None, bounded: bool = True) -> ReliabilityQuery:
    """Validate the fields of an EvaluateReliability request (or the reliability part of
    an EvaluateDesigns request); ``designs`` is ``(3,)`` or ``(K, 3)``. ``bounded``: hold
    the work against the node's limits (an EvaluateDesigns request that computes no
    reliability does none of it)."""
    defaults = defaults or ServiceDefaults()
    x = check_designs(designs, params or ManipulatorParameters(), defaults.max_designs)
    given = dict(method=method, samples=samples, seed=seed, fidelity=fidelity, uncertainty=uncertainty)
    v = {o.name: o.resolve(given[o.name], getattr(defaults, o.name)) for o in RELIABILITY_REQUEST}
    n = _samples(v["method"], int(samples), defaults)
    if bounded:
        _check_samples(n, len(x), defaults)
        if v["fidelity"] == "nonlinear":
            _check_nonlinear_work(v["method"], n, len(x), defaults)
        _check_time(v["method"], n, len(x), v["fidelity"], defaults, seconds_per_run)
    return ReliabilityQuery(x, v["method"], n, int(v["seed"]), v["fidelity"], v["uncertainty"])


@_refusing
def designs_query(designs: Any, compute_reliability: Any = False, method: Any = "", samples: Any = 0,
                  seed: Any = -1, fidelity: Any = "", uncertainty: Any = "", sigma_samples: Any = 0,
                  sigma_seed: Any = -1, quantities: Sequence[str] = (), skip_infeasible_reliability: Any = False,
                  *, defaults: ServiceDefaults | None = None,
                  params: ManipulatorParameters | None = None,
                  seconds_per_run: float | None = None) -> DesignsQuery:
    """Validate the fields of an EvaluateDesigns request."""
    defaults = defaults or ServiceDefaults()
    opts = DESIGNS_REQUEST
    compute = opts["compute_reliability"].check(compute_reliability)
    skip = opts["skip_infeasible_reliability"].check(skip_infeasible_reliability)
    wanted = opts["quantities"].check(quantities)
    rq = reliability_query(designs, method, samples, seed, fidelity, uncertainty, defaults=defaults, params=params,
                           seconds_per_run=seconds_per_run, bounded=compute)
    n_s = opts["sigma_samples"].resolve(sigma_samples, defaults.sigma_samples)
    if not 2 <= n_s <= defaults.max_samples:
        raise RequestError(f"sigma_samples must be in 2..{defaults.max_samples}, got {n_s}")
    if n_s * len(rq.designs) > defaults.max_total_samples:
        raise RequestError(f"{len(rq.designs)} designs x {n_s} sigma samples is more than this node allows "
                           f"({defaults.max_total_samples} in one request)")
    return DesignsQuery(rq.designs, compute, rq, int(n_s), int(opts["sigma_seed"].resolve(sigma_seed, defaults.sigma_seed)),
                        tuple(q for q in QUANTITIES if q in wanted) or QUANTITIES, skip)


def default_output_dir(root: str, spec: ProblemSpec) -> str:
    """``root/<problem>`` (``root/<problem>_R<R(l)>`` with a reliability bound)."""
    return os.path.join(root, spec.name + (f"_R{spec.min_reliability:g}" if spec.reliability_constraint else ""))


def _goal_fields(args: Sequence[Any], kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """The goal's fields by name (positional in the interface's order), the empty value
    for those not given."""
    names = OPTIMISE_GOAL.names
    if len(args) > len(names):
        raise TypeError(f"optimise_job takes at most {len(names)} goal fields")
    unknown = set(kwargs) - set(names)
    if unknown:
        raise TypeError(f"unknown goal field(s) {sorted(unknown)}")
    given = {o.name: o.unset if o.unset is not None else o.default for o in OPTIMISE_GOAL}
    given.update(zip(names, args))
    given.update(kwargs)
    return given


def optimise_job(*fields: Any, output_root: str = "results", **named: Any) -> OptimiseJob:
    """Validate the fields of an Optimise goal (positional in the interface's order, or by
    name; ``0``, ``-1`` and empty mean the defaults of ``flexrbo optimise``);
    :class:`RequestError` with the reason otherwise."""
    given = _goal_fields(fields, named)
    try:
        v = {o.name: o.resolve(given[o.name]) for o in OPTIMISE_GOAL}
        if not v["problem"].strip():
            raise RequestError("the goal names no problem (one of I-a, I-b, I-c, II-d, II-e, II-f, III-g, III-h)")
        spec = problem_spec(v["problem"].strip())
        if v["min_reliability"] != 0.0 or spec.reliability_constraint:
            spec = spec.with_min_reliability(v["min_reliability"])
        settings = OptimiserSettings(population=v["population"], generations=v["generations"], seed=v["seed"],
                                     crossover_prob=v["crossover_prob"])
        evaluation = EvaluationSettings(method=v["method"], samples=v["samples"] or None,
                                        seed=v["reliability_seed"], uncertainty=v["uncertainty"],
                                        fidelity=v["fidelity"])
    except RequestError:
        raise
    except (OptionError, ValueError) as exc:  # the declarations' and the library's own checks
        raise RequestError(str(exc)) from None
    try:  # the optimiser writes only under its results root
        out = str(inside_root(output_root, v["output_dir"].strip() or default_output_dir(output_root, spec)))
    except ValueError as exc:
        raise RequestError(str(exc)) from None
    return OptimiseJob(spec, settings, evaluation, out, v["resume"], not v["no_plots"],
                       resume_generations=v["resume"] and not given["generations"])
