"""The reliability services' calls into the library, one function per service.

These are the ONLY places a reliability node computes anything, and they call exactly
what the in-process commands call (:func:`flexrbo_ros.reliability.limit_state.design_reliability`,
:func:`flexrbo_ros.model.objectives.evaluate`,
:func:`flexrbo_ros.optimisation.evaluation.evaluate_population`) with the values of a
validated query (:mod:`.queries`). That is why a service answer equals the in-process
answer for the same request. No rclpy.
"""

from __future__ import annotations

import time
from typing import Any

from flexrbo_ros.model import objectives as objectives_lib
from flexrbo_ros.model.dynamics import MeanSystem
from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.optimisation.evaluation import (OPERATIONAL_INPUTS, EvaluationSettings, evaluate_population,
                                                 violates_operational_constraints)
from flexrbo_ros.reliability.limit_state import design_reliability

from .answers import OBJECTIVE_FIELDS, reliability_fields, values_fields
from .queries import DesignsQuery, ReliabilityQuery

#: quantities that :func:`evaluate_population` computes one by one; a request for others
#: (omega2, residual_vibration) computes the whole of :func:`objectives_lib.evaluate`
SELECTIVE = ("mass", "actuator_power", "sigma_omega1", "static_tip_deflection", "omega1")


def seconds_per_run(params: ManipulatorParameters, rows: int = 2000) -> float:
    """[s] this process's cost of one linear model run of the limit state, measured on
    ``rows`` samples of the nominal design (what the request time limit predicts with)."""
    from flexrbo_ros.model.dynamics import tip_vibration
    from flexrbo_ros.model.uncertainty import UncertaintyModel, standard_normal_samples

    u = standard_normal_samples(rows, UncertaintyModel(params, "lumped").dim, seed=0)
    t = time.perf_counter()
    tip_vibration(params.design.to_array()[None], params, u)
    return (time.perf_counter() - t) / rows


def evaluate_reliability(query: ReliabilityQuery, params: ManipulatorParameters) -> dict[str, Any]:
    """EvaluateReliability.Response fields for a validated single-design query."""
    t = time.perf_counter()
    result = design_reliability(query.designs, params, method=query.method, samples=query.samples, seed=query.seed,
                                fidelity=query.fidelity, uncertainty=query.uncertainty)[0]
    return reliability_fields(result, query.method, time.perf_counter() - t)


def evaluation_settings(query: DesignsQuery) -> EvaluationSettings:
    """The optimisation library's EvaluationSettings of a query (same seeds, same n_s)."""
    r = query.reliability
    return EvaluationSettings(method=r.method, samples=r.samples, seed=r.seed, sigma_samples=query.sigma_samples,
                              sigma_seed=query.sigma_seed, uncertainty=r.uncertainty, fidelity=r.fidelity)


def evaluate_designs(query: DesignsQuery, params: ManipulatorParameters) -> list[dict[str, Any]]:
    """Objectives message fields, one per design, for a validated EvaluateDesigns query.

    A request for all quantities is :func:`flexrbo_ros.model.objectives.evaluate` (what
    ``flexrbo evaluate`` prints); a request for some of them is :func:`evaluate_population`
    (what the in-process optimiser's evaluator calls), and the reliability is always the
    latter's, with ``skip_infeasible_reliability`` skipping exactly the designs the
    in-process evaluator skips. Both share the designs' mean-point system and this
    process's cache of answers, as in process. Seeds are common to all designs, so
    splitting a population among servers changes no value.
    """
    X = query.designs
    settings = evaluation_settings(query)
    need = set(query.quantities)
    skip = query.compute_reliability and query.skip_infeasible_reliability
    if skip:
        need |= set(OPERATIONAL_INPUTS)
    mean = MeanSystem(X, params)
    feasible = within = None
    if need <= set(SELECTIVE):
        want = [q for q in SELECTIVE if q in need] + (["reliability"] if query.compute_reliability else [])
        values: dict[str, Any] = dict(evaluate_population(X, want, params, settings, skip_infeasible_reliability=skip,
                                                          mean=mean))
    else:
        obj = objectives_lib.evaluate(X, params, sigma_samples=query.sigma_samples, seed=query.sigma_seed,
                                      uncertainty=query.uncertainty, mean=mean)
        values = {name: getattr(obj, name) for name in OBJECTIVE_FIELDS}
        feasible, within = obj.feasible, obj.within_bounds
        if query.compute_reliability:
            values.update(evaluate_population(X, ["reliability"], params, settings, mean=mean, skip_reliability=(
                violates_operational_constraints(values, params.limits) if skip else None)))
    return [values_fields(X, values, params.limits, k,
                          feasible=None if feasible is None else bool(feasible[k]),
                          within=None if within is None else bool(within[k]))
            for k in range(len(X))]
