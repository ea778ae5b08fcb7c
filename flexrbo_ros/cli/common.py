"""Arguments and output helpers shared by the subcommands.

Model parameters come from the defaults (paper Tables 5-6 and the decisions D1-D10),
then a YAML file (``--params FILE``, nested groups as in
:meth:`ManipulatorParameters.to_dict`), then ``--set group.name=value`` overrides, in
that order (:func:`flexrbo_ros.model.parameters.parameters_from`). Keep imports light:
every subcommand module is imported by ``--help``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from typing import Any


class CLIError(ValueError):
    """A user-facing error: printed as one line, exit status 2."""


def seconds(text: str) -> float:
    """argparse type of a duration [s]: a finite number >= 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds >= 0, got {text!r}")
    return v


def check_form_samples(method: str, sampled: bool) -> None:
    """One error for ``--samples`` given (``sampled``) with ``--method form``."""
    if method == "form" and sampled:
        raise CLIError("--samples is for --method mcs, lhs or is; FORM does not sample")


def add_design_argument(parser: argparse.ArgumentParser, required: bool = True, **kwargs: Any) -> None:
    parser.add_argument("--design", nargs=3, type=float, metavar=("I_M1", "H", "B"), required=required,
                        help=kwargs.pop("help", "design x_d: hub inertia I_m1 [kg m^2], link thickness h [m], "
                                                "width b [m]"), **kwargs)


def add_model_arguments(parser: argparse.ArgumentParser) -> None:
    """``--params FILE.yaml`` and repeatable ``--set group.name=value``."""
    g = parser.add_argument_group("model parameters")
    g.add_argument("--params", metavar="FILE", help="YAML file of model parameters (groups: material, link, hub, "
                   "tip, manoeuvre, damping, limits, uncertainty)")
    g.add_argument("--set", dest="overrides", action="append", default=[], metavar="GROUP.NAME=VALUE",
                   help="override one model parameter, e.g. --set manoeuvre.angle=0.8 (repeatable)")


def model_parameters(args: argparse.Namespace):
    """The :class:`ManipulatorParameters` selected by ``--params`` and ``--set``."""
    from flexrbo_ros.model.parameters import parameters_from

    return parameters_from(getattr(args, "params", None), getattr(args, "overrides", None) or [])


def design_from_args(args: argparse.Namespace):
    """The (1, 3) design array of ``--design``, validated."""
    from flexrbo_ros.model.parameters import validate_designs

    return validate_designs([args.design])


def reliability_rows(rec: dict) -> list[tuple[str, str]]:
    """The rows of ``flexrbo reliability`` and ``flexrbo call reliability`` for a record
    with the keys of their ``--json`` output."""
    from flexrbo_ros.optimisation.driver import probability_text

    def num(v, fmt=".6g"):
        return "n/a" if v is None else format(v, fmt)

    def prob(v):
        return "n/a" if v is None else probability_text(v)

    rows = [("design [I_m1 kg m^2, h m, b m]", " ".join(f"{v:.6g}" for v in rec["design"])),
            ("reliability R_f", prob(rec["reliability"])),
            ("beta", num(rec["beta"], ".4f")),
            ("failure_probability", prob(rec["failure_probability"]))]
    if rec["ci95"] is not None:
        rows += [("std_error", num(rec["std_error"], ".3g")),
                 ("ci95 (failure probability)", f"[{num(rec['ci95'][0], '.4g')}, {num(rec['ci95'][1], '.4g')}]"),
                 ("coefficient_of_variation", "inf" if rec["coefficient_of_variation"] is None
                  else num(rec["coefficient_of_variation"], ".3g"))]
    rows += [("model_evaluations", str(rec["model_evaluations"])), ("converged", str(rec["converged"]))]
    if rec["design_point_physical"]:
        rows.append(("design_point (u)", " ".join(f"{v:.4g}" for v in rec["design_point"])))
        if len(rec["design_point_physical"]) <= 6:
            rows += [(f"  {k}", f"{v:.6g}") for k, v in rec["design_point_physical"].items()]
    rows += [("elapsed_s", f"{rec['elapsed_s']:.3f}"), ("message", rec["message"])]
    return rows


def print_json(obj: Any, stream=None) -> None:
    """Strict JSON (non-finite numbers as null) of results, on stdout."""
    from flexrbo_ros.jsonable import to_jsonable

    json.dump(to_jsonable(obj), stream or sys.stdout, indent=2, allow_nan=False)
    (stream or sys.stdout).write("\n")


def write_atomic(path: str, data: str | bytes) -> None:
    """Write a file so that readers see either the old or the whole new content
    (creating its folder); see :mod:`flexrbo_ros.atomic`."""
    from flexrbo_ros.atomic import atomic_write_bytes

    os.makedirs(os.path.dirname(os.path.abspath(path)) or ".", exist_ok=True)
    atomic_write_bytes(path, data.encode("utf-8") if isinstance(data, str) else data)


def print_table(rows: list[tuple[str, str]], stream=None) -> None:
    """Two aligned columns: name, value."""
    width = max((len(r[0]) for r in rows), default=0)
    for name, value in rows:
        print(f"{name:<{width}}  {value}", file=stream or sys.stdout)
