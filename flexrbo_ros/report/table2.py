"""Table 2 of the paper: the reliability R_f of its ten designs by Latin-hypercube MCS and by
FORM (improved HL-RF), the model runs each needed, the paper's values beside them; as rows,
report blocks and a figure (``flexrbo table2`` and the report's Table 2 section)."""

from __future__ import annotations

import time

import numpy as np

from flexrbo_ros.plotting import pyplot, save_png

from . import paper_values as paper
from .document import Context, Figure, Heading, Items, Table, Text

#: the columns of table2.csv, in this order
COLUMNS = (
    "I_m1", "h", "b", "R_mcs", "R_mcs_ci95_low", "R_mcs_ci95_high", "R_form", "beta_form",
    "abs_diff", "n_mcs", "n_form", "form_converged", "form_status", "paper_R_mcs",
    "paper_R_form", "paper_n_form",
)
FIGURE = "table2.png"


def compute(params, *, samples: int = paper.TABLE2_SAMPLES, seed: int = 0, fidelity: str = "linear",
            uncertainty: str = "lumped") -> dict:
    """The rows of the table (dicts with :data:`COLUMNS`) and the wall times of both methods."""
    from flexrbo_ros.reliability import design_reliability

    designs = paper.TABLE2_DESIGNS
    t = time.perf_counter()
    form = design_reliability(designs, params, method="form", fidelity=fidelity, uncertainty=uncertainty)
    t_form = time.perf_counter() - t
    t = time.perf_counter()
    mcs = design_reliability(designs, params, method="lhs", samples=samples, seed=seed, fidelity=fidelity,
                             uncertainty=uncertainty)
    t_mcs = time.perf_counter() - t
    rows = []
    for (x, p_mcs, p_form, _, p_nform), f, m in zip(paper.TABLE2, form, mcs):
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


def _design(r: dict) -> str:
    return f"[{r['I_m1']:.0e}, {r['h']:.4f}, {r['b']:.4f}]"


def blocks(table: dict, level: int = 2, figure=None) -> list:
    """The table as report blocks under a heading of ``level``, ``figure`` (a Figure
    block, if any) after its introduction."""
    s = table["summary"]
    n_paper = [row[4] for row in paper.TABLE2]
    rows = [(_design(r), f"{r['R_mcs']:.4f}", f"[{r['R_mcs_ci95_low']:.4f}, {r['R_mcs_ci95_high']:.4f}]",
             f"{r['R_form']:.4f}", f"{r['beta_form']:.3f}", r["n_mcs"], r["n_form"],
             "yes" if r["form_converged"] else f"no (status {r['form_status']})", f"{r['paper_R_mcs']:.4f}",
             f"{r['paper_R_form']:.4f}", r["paper_n_form"]) for r in table["rows"]]
    out = [Heading(f"Table 2: reliability R_f by MCS and by FORM ({s['fidelity']} model, {s['uncertainty']} "
                   "uncertainty)", level),
           Text(f"MCS: Latin hypercube, {s['samples']} samples per design, seed {s['seed']}; FORM: improved HL-RF. "
                "R_f = P(delta <= delta_u). Paper values for comparison.")]
    out += [figure] if figure is not None else []
    out += [Table(("x_d = [I_m1, h, b]", "R_f (MCS)", "95 % CI", "R_f (FORM)", "beta (FORM)", "n_f (MCS)", "n_f (FORM)",
                   "FORM converged", "paper R_f (MCS)", "paper R_f (FORM)", "paper n_f (FORM)"), rows),
            Text(f"max |R_FORM - R_MCS| = {s['max_abs_diff']:.4f}; median FORM model runs = {s['median_n_form']:g} "
                 f"(paper: {min(n_paper)}-{max(n_paper)}); FORM converged for {s['form_converged']} of "
                 f"{s['designs']} designs; wall time FORM {s['elapsed_form_s']:.2f} s, MCS {s['elapsed_mcs_s']:.2f} s "
                 "(all designs).")]
    notes = [f"{_design(r)}: {r['form_message']}" for r in table["rows"] if not r["form_converged"]]
    if notes:
        out += [Text("FORM not converged:"), Items(tuple(notes))]
    return out


def plot(table: dict, path, delta_u_m: float) -> None:
    """R_f of each design by MCS (with its 95 % interval) and FORM, and the paper's."""
    rows = table["rows"]
    k = np.arange(1, len(rows) + 1)
    col = {c: np.array([r[c] for r in rows], dtype=float) for c in ("R_mcs", "R_mcs_ci95_low", "R_mcs_ci95_high",
                                                                     "R_form", "paper_R_mcs", "paper_R_form")}
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 4.4))
    err = np.vstack([col["R_mcs"] - col["R_mcs_ci95_low"], col["R_mcs_ci95_high"] - col["R_mcs"]])
    ax.errorbar(k - 0.12, col["R_mcs"], yerr=err, fmt="o", color="C0", capsize=3,
                label=f"this model, MCS ({table['summary']['samples']} samples, 95 % interval)")
    ax.plot(k - 0.04, col["R_form"], "s", color="C1", label="this model, FORM")
    ax.plot(k + 0.08, col["paper_R_mcs"], "o", mfc="none", color="0.35", label="paper, MCS")
    ax.plot(k + 0.16, col["paper_R_form"], "s", mfc="none", color="0.6", label="paper, FORM")
    ax.set_xticks(k, [f"{i}\n{1e3 * r['h']:g} x {1e3 * r['b']:g}\n{r['I_m1']:.0e}" for i, r in zip(k, rows)], fontsize=7)
    ax.set_xlabel("design of Table 2: number, h x b [mm], I_m1 [kg m$^2$]")
    ax.set_ylabel(f"reliability $R_f = P(\\delta \\leq$ {1e3 * delta_u_m:g} mm$)$ [-]")
    ax.set_ylim(-0.03, 1.03)
    ax.set_title("Table 2: reliability of the ten designs, FORM against MCS, beside the paper's", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7.5, loc="upper right")
    save_png(fig, path)


def section(ctx: Context) -> list:
    """Table 2 at the report's scale, with its figure and where it differs from the paper."""
    tab = compute(ctx.params, samples=ctx.scale.mcs_samples, seed=0)
    plot(tab, ctx.out / FIGURE, ctx.params.limits.vibration)
    fig = Figure(FIGURE, "Table 2 as a figure: R_f of each design by MCS and FORM, and the paper's values.")
    r_mcs = [r["R_mcs"] for r in tab["rows"]]
    p_mcs = [row[1] for row in paper.TABLE2]
    ctx.differs("Table 2 reliabilities", f"{min(p_mcs):.4f}..{max(p_mcs):.4f} (MCS)",
                f"{min(r_mcs):.4f}..{max(r_mcs):.4f} (MCS)",
                "The manoeuvre and the vibration measure are not given in the paper (Fig. 4b lost); D7/D8 choose a "
                "smooth slew and the peak dynamic deflection, which is smooth in the design. The trends (R_f rising "
                "with h and b) and the FORM-MCS agreement are what carries over, not the individual values.")
    return blocks(tab, 2, fig)
