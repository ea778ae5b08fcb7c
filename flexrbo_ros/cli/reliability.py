"""``flexrbo reliability``: R_f = P(delta <= delta_u) of one design (paper Sect. 3), in-process.

Methods: ``form`` (improved HL-RF), ``lhs`` (the paper's MCS: Latin hypercube), ``mcs``
(plain random sampling), ``is`` (FORM, then importance sampling around its design point).
Every random draw is seeded (``--seed``, default 0).
"""

from __future__ import annotations

import argparse
import time

from .common import (CLIError, add_design_argument, add_model_arguments, check_form_samples, design_from_args,
                     model_parameters, print_json, print_table, reliability_rows)
from .options import add_options, integer


def add_arguments(p: argparse.ArgumentParser) -> None:
    from flexrbo_ros.optimisation.evaluation import EVALUATION_OPTIONS as E

    add_design_argument(p)
    add_options(p, E.only("method", "samples", "seed", "fidelity", "uncertainty"))
    p.add_argument("--max-evaluations", type=integer(1, None), metavar="N",
                   help="FORM budget of model runs (default: none); FORM stops and says so when reached")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_model_arguments(p)


def _check(args: argparse.Namespace) -> None:
    check_form_samples(args.method, args.samples is not None)
    if args.max_evaluations is not None and args.method not in ("form", "is"):
        raise CLIError("--max-evaluations is a FORM budget (--method form or is)")


def record(result, method: str, elapsed_s: float) -> dict:
    """The fields of the issue (plus a few more) as plain Python."""
    from flexrbo_ros.jsonable import to_jsonable

    sampling = method != "form"
    rec = {
        "method": method,
        "design": result.design,
        "reliability": result.reliability,
        "beta": result.beta,
        "failure_probability": result.failure_probability,
        "model_evaluations": result.evaluations,
        "converged": result.converged,
        "status": result.status,
        "message": result.message,
        "design_point": result.design_point,
        "design_point_physical": (dict(zip(result.physical_names, result.design_point_physical))
                                  if result.design_point_physical is not None else None),
        "variable_names": result.variable_names,
        "importance_factors": result.importance_factors,
        "std_error": result.std_error if sampling else None,
        "coefficient_of_variation": result.coefficient_of_variation if sampling else None,
        "ci95": result.ci95 if sampling else None,
        "reliability_ci95": result.reliability_ci95 if sampling else None,
        "samples": result.samples if sampling else None,
        "iterations": result.iterations,
        "elapsed_s": elapsed_s,
    }
    return to_jsonable(rec)


def run(args: argparse.Namespace) -> int:
    _check(args)
    params = model_parameters(args)
    x = design_from_args(args)
    from flexrbo_ros.reliability import design_reliability

    options = {} if args.max_evaluations is None else {"max_evaluations": args.max_evaluations}
    t = time.perf_counter()
    result = design_reliability(x, params, method=args.method, samples=args.samples, seed=args.seed,
                                fidelity=args.fidelity, uncertainty=args.uncertainty, **options)[0]
    rec = record(result, args.method, time.perf_counter() - t)
    if args.json:
        print_json(rec)
        return 0

    rows = reliability_rows(rec)
    rows.insert(1, ("method", rec["method"] + ("" if args.method == "form" else f" ({rec['samples']} samples, seed {args.seed})")))
    print_table(rows)
    from flexrbo_ros.model.parameters import within_bounds

    if not within_bounds(x)[0]:
        print("note: the design lies outside the optimisation bounds of Table 6")
    if args.method in ("form", "is") and params.manoeuvre.window == "residual":
        print("note: with manoeuvre.window=residual the limit state is rough in omega_1 and FORM can converge to "
              "a wrong design point, R far off; check it with --method lhs")
    return 0
