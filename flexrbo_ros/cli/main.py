"""Entry point of the ``flexrbo`` console script.

Each subcommand lives in its own module of :mod:`flexrbo_ros.cli` and exposes
``add_arguments(parser)`` and ``run(args) -> int``. Every module is imported to build
the parser, so modules import their heavy dependencies (scipy, pymoo, matplotlib, rclpy)
inside ``run``: ``flexrbo --help`` stays fast and in-process commands never import
rclpy.

Bad input exits with status 2 and one line on stderr (``flexrbo: error: ...``), never a
traceback.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import re
import sys

from flexrbo_ros import __version__
from flexrbo_ros.allocator import keep_freed_memory

#: subcommand -> (module, one-line help). Order is the order of ``--help``.
COMMANDS: dict[str, tuple[str, str]] = {
    "evaluate": ("flexrbo_ros.cli.evaluate", "objectives and constraints of one design (in-process)"),
    "simulate": ("flexrbo_ros.cli.simulate", "simulate the manoeuvre over parameter samples (in-process)"),
    "reliability": ("flexrbo_ros.cli.reliability", "reliability of one design by FORM/MCS/LHS/IS (in-process)"),
    "table2": ("flexrbo_ros.cli.table2", "the paper's Table 2 from this model (in-process)"),
    "optimise": ("flexrbo_ros.cli.optimise", "reliability-based optimisation, Table 3 problems (in-process)"),
    "paper": ("flexrbo_ros.cli.paper", "reproduce the paper's numerical results into a report"),
    "up": ("flexrbo_ros.cli.up", "start the ROS node suite; Ctrl-C stops it"),
    "call": ("flexrbo_ros.cli.call", "call a service or action of the running suite"),
    "echo": ("flexrbo_ros.cli.echo", "print messages of a topic of the running suite"),
    "demo": ("flexrbo_ros.cli.demo", "the end-to-end job: suite + paper-scale II-d over ROS"),
}


class CLIError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """argparse with the CLI's one-line errors (``flexrbo: error: ...``, status 2), and
    negative numbers in scientific notation (``-2e-5``) taken as values, not options."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")

    def error(self, message: str):
        label = self.prog.removeprefix("flexrbo").strip()
        print(f"flexrbo: error: {label + ': ' if label else ''}{message} (see '{self.prog} --help')", file=sys.stderr)
        raise SystemExit(2)


def _module_available(name: str) -> bool:
    return importlib.util.find_spec(name) is not None


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="flexrbo",
        description="Reliability-based design optimisation of a one-link flexible "
        "manipulator (stochastic FE model, FORM/MCS, NSGA-II) and its ROS 2 node suite. "
        "All values in SI units.",
    )
    parser.add_argument("--version", action="version", version=f"flexrbo {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        if not _module_available(module_name):
            continue
        p = sub.add_parser(name, help=help_text, description=help_text)
        module = importlib.import_module(module_name)
        module.add_arguments(p)
        p.set_defaults(_module=module)
    return parser


def main(argv: list[str] | None = None) -> int:
    keep_freed_memory()  # the model's temporaries stay mapped between calls (see flexrbo_ros.allocator)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) or a usage error (2, one line printed)
        return int(exc.code or 0)
    if getattr(args, "_module", None) is None:
        parser.print_help()
        return 0
    try:
        return int(args._module.run(args) or 0)
    except KeyboardInterrupt:
        print("flexrbo: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (flexrbo ... | head): stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except MemoryError as exc:
        print(f"flexrbo: error: not enough memory ({exc or 'allocation failed'}); ask for fewer samples, "
              "designs or a smaller model", file=sys.stderr)
        return 2
    except (CLIError, ValueError, OSError) as exc:
        print(f"flexrbo: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
