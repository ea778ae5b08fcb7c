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
from flexrbo_ros.middleware import install_stop_signals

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


#: the commands that wait on the ROS graph as clients
ROS_CLIENTS = ("call", "echo", "demo")


class Parser(argparse.ArgumentParser):
    """argparse with the CLI's one-line errors (``flexrbo: error: ...``, status 2), an
    unknown option named with the nearest known one, and negative numbers in scientific
    notation (``-2e-5``) taken as values, not options."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
        self._seen: list[str] = []

    def parse_known_args(self, args=None, namespace=None):
        self._seen = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def _unknown_option(self) -> tuple[str, str] | None:
        """The first option given that this parser does not know, and the nearest known one."""
        import difflib

        known = [s for s in self._option_string_actions if s.startswith("--")]
        for token in self._seen:
            name = token.split("=", 1)[0]
            if name.startswith("--") and name not in self._option_string_actions and not any(
                    k.startswith(name) for k in known):  # argparse takes unique prefixes
                near = difflib.get_close_matches(name, known, n=1)
                return name, (f" (did you mean {near[0]}?)" if near else "")
        return None

    def error(self, message: str):
        label = self.prog.removeprefix("flexrbo").strip()
        unknown = self._unknown_option()
        if unknown and message.startswith("the following arguments are required"):
            message = f"unknown option {unknown[0]}{unknown[1]}"  # the typo, not the option it misses
        elif unknown and message.startswith("unrecognized arguments"):
            message += unknown[1]
        print(f"flexrbo: error: {label + ': ' if label else ''}{message} (see '{self.prog} --help')", file=sys.stderr)
        raise SystemExit(2)


def _module_available(name: str) -> bool:
    return importlib.util.find_spec(name) is not None


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command, or with ``only`` of that one command (the others are
    listed by name): a command's options come from the library's declarations, which
    ``flexrbo --help`` need not import."""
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
        if only is None or name == only:
            module = importlib.import_module(module_name)
            module.add_arguments(p)
            p.set_defaults(_module=module)
    return parser


def _command(argv: list[str]) -> str | None:
    """The command named in ``argv`` (its first word that is not an option), if any."""
    first = next((a for a in argv if not a.startswith("-")), None)
    return first if first in COMMANDS else None


def main(argv: list[str] | None = None) -> int:
    keep_freed_memory()  # the model's temporaries stay mapped between calls (see flexrbo_ros.allocator)
    argv = list(sys.argv[1:] if argv is None else argv)
    command = _command(argv)
    parser = build_parser(only=command or "")
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) or a usage error (2, one line printed)
        return int(exc.code or 0)
    if getattr(args, "_module", None) is None:
        parser.print_help()
        return 0
    if command in ROS_CLIENTS:
        install_stop_signals()  # Ctrl-C stops a wait for an answer (see flexrbo_ros.middleware)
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
    except (ValueError, OSError) as exc:  # CLIError, the library's ParameterError, file errors
        print(f"flexrbo: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
