"""``flexrbo table2``: the paper's Table 2 (reliability by MCS and by FORM) from this model.

For the ten designs of Table 2, R_f by Latin hypercube MCS (15,000 samples, as in the
paper) and by FORM (improved HL-RF), with the number of model runs each needed, next to
the paper's values. Written as Markdown, CSV and a figure into ``--out`` (and the Markdown
printed); the content is :mod:`flexrbo_ros.report.table2`'s.
The paper's numbers come from its own model and manoeuvre (Fig. 4b, lost in the text), so
only the comparison FORM vs MCS is expected to carry over, not the values themselves.
"""

from __future__ import annotations

import argparse
import csv
import io
import os

from flexrbo_ros.optimisation.settings import EVALUATION_OPTIONS as E

from .common import CLIError, add_model_arguments, model_parameters, print_json, write_atomic
from .options import add_option

#: what ``--out`` holds
FILES = ("table2.md", "table2.csv", "table2.png")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", help="folder for table2.md, table2.csv and table2.png (default: print only)")
    add_option(p, E["samples"], default=15000, metavar="N",
               help="Latin-hypercube samples per design for the MCS column (the paper's 15000)")
    add_option(p, E["seed"])
    add_option(p, E["fidelity"])
    add_option(p, E["uncertainty"])
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the Markdown")
    add_model_arguments(p)


def markdown(table: dict) -> str:
    """The table as Markdown (the report's Table 2 blocks under a top-level heading)."""
    from flexrbo_ros.report import markdown as md
    from flexrbo_ros.report.table2 import blocks

    return md.render(blocks(table, level=1))


def csv_text(table: dict) -> str:
    from flexrbo_ros.report.table2 import COLUMNS

    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in table["rows"]:
        w.writerow([repr(r[c]) if isinstance(r[c], float) else r[c] for c in COLUMNS])
    return out.getvalue()


def run(args: argparse.Namespace) -> int:
    from flexrbo_ros.report.table2 import compute, plot

    if args.samples < 2:
        raise CLIError(f"--samples must be at least 2, got {args.samples}")
    if args.out is not None and os.path.exists(args.out) and not os.path.isdir(args.out):
        raise CLIError(f"--out {args.out} exists and is not a folder")
    params = model_parameters(args)
    table = compute(params, samples=args.samples, seed=args.seed, fidelity=args.fidelity,
                    uncertainty=args.uncertainty)
    md = markdown(table)
    files = None if args.out is None else [os.path.join(args.out, name) for name in FILES]
    if files is not None:
        write_atomic(files[0], md)
        write_atomic(files[1], csv_text(table))
        plot(table, files[2], params.limits.vibration)
    if args.json:
        print_json(dict(table, files=files))
    else:
        print(md, end="")
        if files is not None:
            print(f"\nwritten: {', '.join(files)}")
    return 0
