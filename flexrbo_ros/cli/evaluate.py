"""``flexrbo evaluate``: the Table 1 objectives and constraints of one design, in-process."""

from __future__ import annotations

import argparse

from .common import CLIError, add_design_argument, add_model_arguments, add_uncertainty_argument, design_from_args, model_parameters, print_json, print_table
from .common import SEED_MAX, integer

UNITS = {
    "mass": "kg",
    "actuator_power": "W",
    "static_tip_deflection": "m",
    "omega1": "rad/s",
    "omega2": "rad/s",
    "sigma_omega1": "rad/s",
    "residual_vibration": "m",
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_design_argument(p)
    p.add_argument("--sigma-samples", type=integer(2, 1_000_000), default=100, metavar="N",
                   help="n_s, samples for sigma_omega1 (default 100, as in the paper)")
    p.add_argument("--sigma-method", choices=("samples", "first-order"), default="samples",
                   help="sigma_omega1 from LHS samples or a first-order estimate")
    p.add_argument("--seed", type=integer(0, SEED_MAX), default=0, help="seed of the sigma_omega1 samples")
    add_uncertainty_argument(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_model_arguments(p)


def run(args: argparse.Namespace) -> int:
    from flexrbo_ros.model.objectives import evaluate

    import math

    import numpy as np

    params = model_parameters(args)
    x = design_from_args(args)
    with np.errstate(all="ignore"):  # a non-finite result is refused below, not warned about
        rec = evaluate(x, params, sigma_samples=args.sigma_samples, seed=args.seed, uncertainty=args.uncertainty,
                       sigma_method=args.sigma_method).record(0)
    bad = [k for k in UNITS if not math.isfinite(rec[k])]
    if bad:  # parameters "> 0 and finite" each, but not a manipulator together (e.g. E = 1e-300 Pa)
        raise CLIError(f"{', '.join(bad)} came out non-finite: the model parameters (--set/--params) and the "
                       f"design are outside what this model describes")
    if args.json:
        print_json(rec)
        return 0
    rows = [("design [I_m1 kg m^2, h m, b m]", " ".join(f"{v:.6g}" for v in rec["design"]))]
    rows += [(f"{k} [{u}]", f"{rec[k]:.6g}") for k, u in UNITS.items()]
    rows += [("h1 = y_t - y_u [m]", f"{rec['constraints']['h1']:.6g}"),
             ("h2 = omega_l - omega1 [rad/s]", f"{rec['constraints']['h2']:.6g}"),
             ("feasible", str(rec["feasible"])), ("within_bounds", str(rec["within_bounds"]))]
    print_table(rows)
    if not rec["within_bounds"]:
        print("note: the design lies outside the optimisation bounds of Table 6")
    return 0
