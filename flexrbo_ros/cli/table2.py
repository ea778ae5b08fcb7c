"""``flexrbo table2``: the paper's Table 2 (reliability by MCS and by FORM) from this model.

For the ten designs of Table 2, R_f by Latin hypercube MCS (15,000 samples, as in the
paper) and by FORM (improved HL-RF), with the number of model runs each needed, next to
the paper's values. Written as Markdown and CSV into ``--out`` (and the Markdown printed).
The paper's numbers come from its own model and manoeuvre (Fig. 4b, lost in the text), so
only the comparison FORM vs MCS is expected to carry over, not the values themselves.
"""

from __future__ import annotations

import argparse
import csv
import io
import os
import time

from flexrbo_ros.paper_tables import TABLE2

from flexrbo_ros.optimisation.settings import EVALUATION_OPTIONS as E

from .common import CLIError, add_model_arguments, model_parameters, print_json, write_atomic
from .options import add_option

#: Table 2 of the paper: x_d = [I_m1, h, b], R_f (MCS), R_f (FORM), n_f (MCS), n_f (FORM)
PAPER_TABLE2 = TABLE2

COLUMNS = (
    "I_m1", "h", "b", "R_mcs", "R_mcs_ci95_low", "R_mcs_ci95_high", "R_form", "beta_form",
    "abs_diff", "n_mcs", "n_form", "form_converged", "form_status", "paper_R_mcs",
    "paper_R_form", "paper_n_form",
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", help="folder for table2.md and table2.csv (default: print only)")
    add_option(p, E["samples"], default=15000, metavar="N")
    add_option(p, E["seed"])
    add_option(p, E["fidelity"])
    add_option(p, E["uncertainty"])
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the Markdown")
    add_model_arguments(p)


def compute(params, *, samples: int = 15000, seed: int = 0, fidelity: str = "linear",
            uncertainty: str = "lumped") -> dict:
    """The rows of the table (dicts with :data:`COLUMNS`) and the wall times of both methods."""
    import numpy as np

    from flexrbo_ros.reliability import design_reliability

    designs = np.array([row[0] for row in PAPER_TABLE2])
    t = time.perf_counter()
    form = design_reliability(designs, params, method="form", fidelity=fidelity, uncertainty=uncertainty)
    t_form = time.perf_counter() - t
    t = time.perf_counter()
    mcs = design_reliability(designs, params, method="lhs", samples=samples, seed=seed, fidelity=fidelity,
                             uncertainty=uncertainty)
    t_mcs = time.perf_counter() - t
    rows = []
    for (x, p_mcs, p_form, _, p_nform), f, m in zip(PAPER_TABLE2, form, mcs):
        rows.append({
            "I_m1": x[0], "h": x[1], "b": x[2],
            "R_mcs": m.reliability, "R_mcs_ci95_low": m.reliability_ci95[0], "R_mcs_ci95_high": m.reliability_ci95[1],
            "R_form": f.reliability, "beta_form": f.beta, "abs_diff": abs(f.reliability - m.reliability),
            "n_mcs": m.evaluations, "n_form": f.evaluations, "form_converged": bool(f.converged),
            "form_status": int(f.status), "paper_R_mcs": p_mcs, "paper_R_form": p_form, "paper_n_form": p_nform,
            "form_message": f.message,
        })
    n_form = [r["n_form"] for r in rows]
    return {
        "rows": rows,
        "summary": {
            "max_abs_diff": max(r["abs_diff"] for r in rows),
            "median_n_form": float(np.median(n_form)),
            "form_converged": sum(r["form_converged"] for r in rows),
            "designs": len(rows),
            "samples": samples, "seed": seed, "fidelity": fidelity, "uncertainty": uncertainty,
            "elapsed_form_s": t_form, "elapsed_mcs_s": t_mcs,
        },
    }


def markdown(table: dict) -> str:
    s = table["summary"]
    out = io.StringIO()
    out.write(f"# Table 2: reliability R_f by MCS and by FORM ({s['fidelity']} model, {s['uncertainty']} "
              f"uncertainty)\n\n")
    out.write(f"MCS: Latin hypercube, {s['samples']} samples per design, seed {s['seed']}; "
              "FORM: improved HL-RF. R_f = P(delta <= delta_u). Paper values for comparison.\n\n")
    out.write("| x_d = [I_m1, h, b] | R_f (MCS) | 95 % CI | R_f (FORM) | beta (FORM) | n_f (MCS) | n_f (FORM) "
              "| FORM converged | paper R_f (MCS) | paper R_f (FORM) | paper n_f (FORM) |\n")
    out.write("|---|---|---|---|---|---|---|---|---|---|---|\n")
    for r in table["rows"]:
        conv = "yes" if r["form_converged"] else f"no (status {r['form_status']})"
        out.write(f"| [{r['I_m1']:.0e}, {r['h']:.4f}, {r['b']:.4f}] | {r['R_mcs']:.4f} | "
                  f"[{r['R_mcs_ci95_low']:.4f}, {r['R_mcs_ci95_high']:.4f}] | {r['R_form']:.4f} | "
                  f"{r['beta_form']:.3f} | {r['n_mcs']} | {r['n_form']} | {conv} | {r['paper_R_mcs']:.4f} | "
                  f"{r['paper_R_form']:.4f} | {r['paper_n_form']} |\n")
    out.write(f"\nmax |R_FORM - R_MCS| = {s['max_abs_diff']:.4f}; median FORM model runs = "
              f"{s['median_n_form']:g} (paper: 55-127); FORM converged for {s['form_converged']} of "
              f"{s['designs']} designs; wall time FORM {s['elapsed_form_s']:.2f} s, MCS "
              f"{s['elapsed_mcs_s']:.2f} s (all designs).\n")
    notes = [(r, r["form_message"]) for r in table["rows"] if not r["form_converged"]]
    if notes:
        out.write("\nFORM not converged:\n\n")
        for r, msg in notes:
            out.write(f"- [{r['I_m1']:.0e}, {r['h']:.4f}, {r['b']:.4f}]: {msg}\n")
    return out.getvalue()


def csv_text(table: dict) -> str:
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in table["rows"]:
        w.writerow([repr(r[c]) if isinstance(r[c], float) else r[c] for c in COLUMNS])
    return out.getvalue()


def run(args: argparse.Namespace) -> int:
    if args.samples < 2:
        raise CLIError(f"--samples must be at least 2, got {args.samples}")
    if args.out is not None and os.path.exists(args.out) and not os.path.isdir(args.out):
        raise CLIError(f"--out {args.out} exists and is not a folder")
    params = model_parameters(args)
    table = compute(params, samples=args.samples, seed=args.seed, fidelity=args.fidelity,
                    uncertainty=args.uncertainty)
    md = markdown(table)
    if args.out is not None:
        write_atomic(os.path.join(args.out, "table2.md"), md)
        write_atomic(os.path.join(args.out, "table2.csv"), csv_text(table))
    if args.json:
        print_json(dict(table, files=None if args.out is None else
                        [os.path.join(args.out, "table2.md"), os.path.join(args.out, "table2.csv")]))
    else:
        print(md, end="")
        if args.out is not None:
            print(f"\nwritten: {os.path.join(args.out, 'table2.md')}, {os.path.join(args.out, 'table2.csv')}")
    return 0
