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
import tempfile
from typing import Any


class CLIError(ValueError):
    """A user-facing error: printed as one line, exit status 2."""


def add_design_argument(parser: argparse.ArgumentParser, required: bool = True) -> None:
    parser.add_argument(
        "--design",
        nargs=3,
        type=float,
        metavar=("I_M1", "H", "B"),
        required=required,
        help="design x_d: hub inertia I_m1 [kg m^2], link thickness h [m], width b [m]",
    )


def add_model_arguments(parser: argparse.ArgumentParser) -> None:
    """``--params FILE.yaml`` and repeatable ``--set group.name=value``."""
    g = parser.add_argument_group("model parameters")
    g.add_argument("--params", metavar="FILE", help="YAML file of model parameters (groups: material, link, hub, "
                   "tip, manoeuvre, damping, limits, uncertainty)")
    g.add_argument("--set", dest="overrides", action="append", default=[], metavar="GROUP.NAME=VALUE",
                   help="override one model parameter, e.g. --set manoeuvre.angle=0.8 (repeatable)")


def _parse_value(text: str) -> Any:
    import yaml

    try:
        return yaml.safe_load(text)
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
                data = yaml.safe_load(f) or {}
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
    import numpy as np

    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def print_json(obj: Any, stream=None) -> None:
    json.dump(jsonable(obj), stream or sys.stdout, indent=2, allow_nan=False)
    (stream or sys.stdout).write("\n")


def write_atomic(path: str, data: str | bytes) -> None:
    """Write a file so that readers see either the old or the whole new content."""
    folder = os.path.dirname(os.path.abspath(path)) or "."
    os.makedirs(folder, exist_ok=True)
    mode = "wb" if isinstance(data, bytes) else "w"
    fd, tmp = tempfile.mkstemp(dir=folder, prefix="." + os.path.basename(path) + ".")
    try:
        with os.fdopen(fd, mode) as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def print_table(rows: list[tuple[str, str]], stream=None) -> None:
    """Two aligned columns: name, value."""
    width = max((len(r[0]) for r in rows), default=0)
    for name, value in rows:
        print(f"{name:<{width}}  {value}", file=stream or sys.stdout)
