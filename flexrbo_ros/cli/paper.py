"""``flexrbo paper --out DIR``: the paper's numerical results from this project's model.

Writes ``DIR/report.md`` and ``DIR/report.html`` (one self-contained file to share: figures
embedded, opens offline) with the figures (``DIR/fig*.png``, ``DIR/table2.png``) and the
optimisation runs (``DIR/runs/<problem>[/R<bound>]/``: result.json, solutions.csv,
history.csv, plots and a checkpoint, so an interrupted report resumes where it stopped; a
run of another scale, with other parameters or computed by other library code
(``code.sha256`` beside it) starts afresh). The content is :mod:`flexrbo_ros.report`'s;
docs/outputs.md lists every file. ``--quick`` runs everything at a reduced scale (minutes
instead of a quarter of an hour); ``--sections`` picks some; ``--readings`` adds the
study of the paper's readings (:mod:`flexrbo_ros.report.readings`).
"""

from __future__ import annotations

import argparse
import sys

from flexrbo_ros.cli.common import CLIError, add_model_arguments, model_parameters
from flexrbo_ros.cli.options import add_option, integer
from flexrbo_ros.optimisation.settings import MAX_SAMPLES
from flexrbo_ros.optimisation.settings import OPTIMISER_OPTIONS as O
from flexrbo_ros.report.build import DEFAULT_SECTIONS, SECTIONS
from flexrbo_ros.report.document import PAPER_SCALE, QUICK_SCALE


def add_arguments(parser: argparse.ArgumentParser) -> None:
    full, quick = PAPER_SCALE, QUICK_SCALE
    parser.add_argument("--out", required=True, metavar="DIR", help="folder of report.md, report.html, their figures and runs")
    parser.add_argument("--quick", action="store_true",
                        help=f"reduced scale: population {quick['population']}, {quick['generations']} generations, "
                        f"{quick['mcs_samples']} MCS samples, coarser grids")
    add_option(parser, O["population"], default=None,
               help=f"optimiser population (default {full['population']}; quick {quick['population']})")
    add_option(parser, O["generations"], default=None,
               help=f"optimiser generations (default {full['generations']}; quick {quick['generations']})")
    parser.add_argument("--mcs-samples", type=integer(2, MAX_SAMPLES), default=None,
                        help=f"Latin-hypercube samples per design for Table 2 (default {full['mcs_samples']} as the "
                        f"paper; quick {quick['mcs_samples']})")
    add_option(parser, O["seed"], help="optimiser seed")
    parser.add_argument("--sections", default=",".join(DEFAULT_SECTIONS),
                        help=f"comma-separated subset of {','.join(SECTIONS)} (default {','.join(DEFAULT_SECTIONS)})")
    parser.add_argument("--readings", action="store_true",
                        help="add the readings study: every combination of the options where the paper reads two ways "
                        "beside its printed numbers (Table 4 optimised per reading: minutes quick, 15+ min full)")
    add_model_arguments(parser)


def _note(line: str) -> None:
    print("flexrbo paper: " + line, file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    from flexrbo_ros.report.build import ReportError, write_report
    from flexrbo_ros.report.document import Scale

    scale = Scale.of(args.quick, population=args.population, generations=args.generations,
                     mcs_samples=args.mcs_samples, seed=args.seed)
    try:
        sections = args.sections.split(",") + (["readings"] if args.readings else [])
        paths = write_report(args.out, model_parameters(args), scale, list(dict.fromkeys(sections)), note=_note)
    except ReportError as exc:
        raise CLIError(str(exc)) from None
    print(paths["md"])
    print(paths["html"])
    return 0
