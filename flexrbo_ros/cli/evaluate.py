"""``flexrbo evaluate``: the Table 1 objectives and constraints of one design, in-process."""

from __future__ import annotations

import argparse

from .common import CLIError, add_design_argument, add_model_arguments, design_from_args, model_parameters, print_json, print_table
from .options import add_option


def add_arguments(p: argparse.ArgumentParser) -> None:
    from flexrbo_ros.optimisation.settings import EVALUATION_OPTIONS as E

    add_design_argument(p)
    add_option(p, E["sigma_samples"])
    p.add_argument("--sigma-method", choices=("samples", "first-order"), default="samples",
                   help="sigma_omega1 from LHS samples or a first-order estimate")
    add_option(p, E["sigma_seed"], flag="--seed")
    add_option(p, E["uncertainty"])
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_model_arguments(p)


def run(args: argparse.Namespace) -> int:
    from flexrbo_ros.model.objectives import evaluate

    import math

    import numpy as np

    from flexrbo_ros.model.quantities import QUANTITY_UNITS

    params = model_parameters(args)
    x = design_from_args(args)
    with np.errstate(all="ignore"):  # a non-finite result is refused below, not warned about
        rec = evaluate(x, params, sigma_samples=args.sigma_samples, seed=args.sigma_seed, uncertainty=args.uncertainty,
                       sigma_method=args.sigma_method).record(0)
    bad = [k for k in QUANTITY_UNITS if not math.isfinite(rec[k])]
    if bad:  # parameters "> 0 and finite" each, but not a manipulator together (e.g. E = 1e-300 Pa)
        raise CLIError(f"{', '.join(bad)} came out non-finite: the model parameters (--set/--params) and the "
                       f"design are outside what this model describes")
    if args.json:
        print_json(rec)
        return 0
    rows = [("design [I_m1 kg m^2, h m, b m]", " ".join(f"{v:.6g}" for v in rec["design"]))]
    rows += [(f"{k} [{u}]", f"{rec[k]:.6g}") for k, u in QUANTITY_UNITS.items()]
    rows += [("h1 = y_t - y_u [m]", f"{rec['constraints']['h1']:.6g}"),
             ("h2 = omega_l - omega1 [rad/s]", f"{rec['constraints']['h2']:.6g}"),
             ("feasible", str(rec["feasible"])), ("within_bounds", str(rec["within_bounds"]))]
    print_table(rows)
    if not rec["within_bounds"]:
        print("note: the design lies outside the optimisation bounds of Table 6")
    return 0
