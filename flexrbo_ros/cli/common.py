"""Arguments and output helpers shared by the subcommands.

Model parameters come from the defaults (paper Tables 5-6 and the decisions D1-D10),
then a YAML file (``--params FILE``, nested groups as in
:meth:`ManipulatorParameters.to_dict`), then ``--set group.name=value`` overrides, in
that order. Keep imports light: every subcommand module is imported by ``--help``.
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


#: most samples per design an in-process sampling command takes (its inputs alone are
#: samples x dim doubles; 1e7 x 3 is 240 MB)
MAX_SAMPLES = 10_000_000
SEED_MAX = 2**63 - 1


def integer(lo: int, hi: int):
    """argparse type of an integer in ``[lo, hi]`` (the error names the option)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            try:  # 1e5 and 15000.0 are integers too
                f = float(text)
            except ValueError:
                f = math.nan
            if not (math.isfinite(f) and f.is_integer()):
                raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
            v = int(f)
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be an integer from {lo} to 2^63 - 1, got {v}" if hi >= SEED_MAX
                                             else f"must be between {lo} and {hi:,}, got {v}")
        return v

    parse.__name__ = "integer"  # argparse names the type in its messages
    return parse


def seconds(text: str) -> float:
    """argparse type of a duration [s]: a finite number >= 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds >= 0, got {text!r}")
    return v


def add_design_argument(parser: argparse.ArgumentParser, required: bool = True) -> None:
    parser.add_argument(
        "--design",
        nargs=3,
        type=float,
        metavar=("I_M1", "H", "B"),
        required=required,
        help="design x_d: hub inertia I_m1 [kg m^2], link thickness h [m], width b [m]",
    )


FIDELITY_HELP = ("linear: the linearised model solved exactly by modal superposition; "
                 "nonlinear: Eq. 9 integrated (implicit midpoint)")
UNCERTAINTY_HELP = "uncertain inputs: lumped E, rho, m_p (D9) or KL random fields of E(x), rho(x) (D10)"


def add_fidelity_argument(parser: argparse.ArgumentParser, default: str = "linear", server_default: bool = False) -> None:
    """``--fidelity linear|nonlinear``; with ``server_default`` an empty default means
    "the server's own"."""
    choices = ["linear", "nonlinear"]  # an empty default (the server's) need not be a choice
    parser.add_argument("--fidelity", choices=choices, default="" if server_default else default,
                        help=FIDELITY_HELP + (" (default: the server's)" if server_default else f" (default {default})"))


def add_uncertainty_argument(parser: argparse.ArgumentParser, server_default: bool = False) -> None:
    """``--uncertainty lumped|field`` (see :func:`add_fidelity_argument`)."""
    choices = ["lumped", "field"]
    parser.add_argument("--uncertainty", choices=choices, default="" if server_default else "lumped",
                        help=UNCERTAINTY_HELP + (" (default: the server's)" if server_default else " (default lumped)"))


def reliability_rows(rec: dict) -> list[tuple[str, str]]:
    """The rows of ``flexrbo reliability`` and ``flexrbo call reliability`` for a record
    with the keys of their ``--json`` output."""

    def num(v, fmt=".6g"):
        return "n/a" if v is None else format(v, fmt)

    rows = [("design [I_m1 kg m^2, h m, b m]", " ".join(f"{v:.6g}" for v in rec["design"])),
            ("reliability R_f", num(rec["reliability"], ".4f")),
            ("beta", num(rec["beta"], ".4f")),
            ("failure_probability", num(rec["failure_probability"], ".4g"))]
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


def add_model_arguments(parser: argparse.ArgumentParser) -> None:
    """``--params FILE.yaml`` and repeatable ``--set group.name=value``."""
    g = parser.add_argument_group("model parameters")
    g.add_argument("--params", metavar="FILE", help="YAML file of model parameters (groups: material, link, hub, "
                   "tip, manoeuvre, damping, limits, uncertainty)")
    g.add_argument("--set", dest="overrides", action="append", default=[], metavar="GROUP.NAME=VALUE",
                   help="override one model parameter, e.g. --set manoeuvre.angle=0.8 (repeatable)")


def load_yaml(stream) -> Any:
    """``yaml.safe_load`` that also reads ``7e10`` and ``1e-3`` as numbers: PyYAML follows
    YAML 1.1, where a float needs a dot and a signed exponent (``7.0e+10``), and would
    hand SI values written the usual way to the model as strings."""
    import re

    import yaml

    class Loader(yaml.SafeLoader):
        pass

    Loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?(?:\d+\.?\d*|\.\d+)[eE][-+]?\d+$"),
        list("-+0123456789."))
    return yaml.load(stream, Loader=Loader)  # noqa: S506 - a SafeLoader subclass


def _parse_value(text: str) -> Any:
    import yaml

    try:
        return load_yaml(text)
    except yaml.YAMLError:
        return text


def model_parameters(args: argparse.Namespace):
    """The :class:`ManipulatorParameters` selected by ``--params`` and ``--set``."""
    from flexrbo_ros.model.parameters import ManipulatorParameters

    params = ManipulatorParameters()
    path = getattr(args, "params", None)
    if path:
        import yaml

        try:
            with open(path, encoding="utf-8") as f:
                data = load_yaml(f) or {}
        except yaml.YAMLError as exc:
            raise CLIError(f"cannot parse {path}: {str(exc).splitlines()[0]}") from None
        if not isinstance(data, dict):
            raise CLIError(f"{path} must hold a mapping of parameter groups")
        params = ManipulatorParameters.from_dict(data)
    overrides = {}
    for item in getattr(args, "overrides", None) or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise CLIError(f"--set expects GROUP.NAME=VALUE, got {item!r}")
        overrides[key.strip()] = _parse_value(value.strip())
    try:
        return params.override(overrides) if overrides else params
    except TypeError as exc:  # a value of the wrong type reaching a dataclass
        raise CLIError(f"bad parameter value: {exc}") from None


def design_from_args(args: argparse.Namespace):
    """The (1, 3) design array of ``--design``, validated."""
    import numpy as np

    from flexrbo_ros.model.parameters import Design

    return Design.from_array(args.design).to_array()[None, :] if args.design is not None else np.empty((0, 3))


def jsonable(value: Any) -> Any:
    """numpy scalars/arrays to plain Python; non-finite floats to None (strict JSON)."""
    from flexrbo_ros.jsonable import to_jsonable

    return to_jsonable(value)


def print_json(obj: Any, stream=None) -> None:
    json.dump(jsonable(obj), stream or sys.stdout, indent=2, allow_nan=False)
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
