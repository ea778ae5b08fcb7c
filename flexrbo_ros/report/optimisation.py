"""Figs. 9-10 and Table 4 of the paper: the reliability-based optimisations of Table 3 (GA for
type I, NSGA-II for types II and III), each run by :func:`.runs.run_problem`."""

from __future__ import annotations

import numpy as np

from . import paper_values as paper
from .document import Context, Figure, Heading, Table, Text
from .runs import run_problem

#: the type II problems (their fronts: Fig. 9) and the type III ones (Fig. 10)
TYPE2 = ("II-d", "II-e", "II-f")
TYPE3 = ("III-g", "III-h")
#: why this model's Table 4 objective values differ from the paper's
WHY_TABLE4 = {
    "I-a": "Power is max tau*phi_dot of the assumed slew (D7; the paper's torque is lost): about ten times the "
           "paper's scale, the same trend (power rises with R(l)).",
    "I-b": "The mass formula reproduces Table 4 (b) at the paper's designs (D2); which design just meets R(l) "
           "depends on R_f(x_d), i.e. on the assumed manoeuvre and vibration measure (D7, D8).",
    "I-c": "sigma_omega1 follows how the uncertain inputs move together: with one common xi for E, rho and m_p "
           "(Eq. 19 read literally, uncertainty.correlation = common, the default) it comes near the paper's, with "
           "three independent inputs it is about three times larger (docs/model.md, the paper's readings); the rest "
           "follows the optima, which depend on R_f(x_d) (D7, D8).",
}


def analytic_min_mass(p) -> float:
    """The least mass with y_t <= y_u (D3): I_m1 at its lower bound, b at its upper one,
    h from the deflection bound (D2's mass) [kg]."""
    from scipy.optimize import brentq

    from flexrbo_ros.model.parameters import DESIGN_LOWER, DESIGN_UPPER
    from flexrbo_ros.model.section import second_moment

    E, L = p.material.youngs_modulus, p.link.length
    i_star = p.limits.tip_force * L**3 / (3 * E * p.limits.static_deflection)
    b = DESIGN_UPPER[2]
    h = brentq(lambda h: float(second_moment(h, b, p.link.section)) - i_star, 1e-6, 0.05, xtol=1e-15)
    h = max(h, DESIGN_LOWER[1])
    return p.material.density * L * b * h + 2 * DESIGN_LOWER[0] / p.hub.radius**2 + p.tip.mass


def _table4_row(n1, r, res, front):
    """One Table 4 row, and whether the optimum lies on or inside its type II front
    (a front point at least as good within 0.5 % and 0.01 in R_f), None without one."""
    if not res.solutions:
        return (n1, f"{r:g}", "no solution", "", "", "", ""), None
    q = res.problem.objectives[0]
    R2 = np.array([s["reliability"] for s in front.solutions if s["feasible"]])
    F2 = np.array([s[q] for s in front.solutions if s["feasible"]])
    s = res.solutions[0]
    inside = bool(np.any((R2 >= s["reliability"] - 0.01) & (F2 <= s[q] * 1.005)))
    at = F2[R2 >= r]
    gap = s[q] / at.min() - 1 if at.size else float("nan")
    d_p, v_p = paper.TABLE4[(n1, r)]
    return (n1, f"{r:g}", f"[{s['design'][0]:.4e} {s['design'][1]:.5f} {s['design'][2]:.5f}]",
            f"{q} = {s[q]:.5g}", f"{s['reliability']:.4f}" + ("" if s["feasible"] else " (infeasible)"),
            f"{'yes' if inside else 'NO'} ({100 * gap:+.2f} % vs front at R(l))",
            f"[{d_p[0]:.4e} {d_p[1]:.4f} {d_p[2]:.4f}], {v_p}"), inside


def fig9_table4(ctx: Context, type1: dict, type2: dict) -> list:
    from flexrbo_ros.optimisation.output import plot_front
    from flexrbo_ros.optimisation.problems import MATCHING_TYPE2

    out = [Heading("Fig. 9: type I optima over the type II fronts", 3)]
    for n1, n2 in MATCHING_TYPE2.items():
        name = f"fig9_{n2}.png"
        plot_front(type2[n2], ctx.out / name, type1=[type1[(n1, r)] for r in paper.TYPE1_BOUNDS])
        out.append(Figure(name, f"Fig. 9: the {n2} front (feasible designs) and the {n1} optima for each R(l)."))
    rows, onfront = [], []
    for (n1, r), res in type1.items():
        row, inside = _table4_row(n1, r, res, type2[MATCHING_TYPE2[n1]])
        rows.append(row)
        onfront += [] if inside is None else [inside]
    out += [Heading("Table 4: type I optima", 3),
            Table(("problem", "R(l)", "x_d = [I_m1 h b]", "objective", "R_f", "on/inside the type II front",
                   "paper x_d, objective"), rows, "Type I optima, this model beside the paper's Table 4"),
            Text(f"Type I optima on or inside their type II fronts: {sum(onfront)} of {len(onfront)}. The paper: \"the "
                 "solution of Type I optimization attains results close to the Pareto front\".")]
    return out


def mass_check(ctx: Context, type1: dict) -> list:
    """I-b at R(l) = 0 against the analytic least mass."""
    m_star = analytic_min_mass(ctx.params)
    sols = type1[("I-b", 0.0)].solutions
    s_b = sols[0] if sols else None
    paper_mass = paper.TABLE4[("I-b", 0.0)][1]
    ctx.differs("Table 4 (b), minimum mass at R(l) = 0", f"{paper_mass} kg", f"{s_b['mass']:.4f} kg" if s_b else "n/a",
                f"The analytic minimum (I_m1 and b at their bounds, y_t = y_u) is {m_star:.4f} kg, which the paper's GA had "
                "not reached; at 45 x 100 this GA gets within 0.5 % (tests/optimisation).")
    for n1 in WHY_TABLE4:
        q = type1[(n1, 0.0)].problem.objectives[0]
        ours = ", ".join(f"{type1[(n1, r)].solutions[0][q]:.4g}" if type1[(n1, r)].solutions else "-"
                         for r in paper.TYPE1_BOUNDS)
        theirs = ", ".join(f"{paper.TABLE4[(n1, r)][1]}" for r in paper.TYPE1_BOUNDS)
        bounds = ", ".join(f"{r:g}" for r in paper.TYPE1_BOUNDS)
        ctx.differs(f"Table 4 ({n1[-1]}) {q} at R(l) = {bounds}", theirs, ours, WHY_TABLE4[n1])
    if s_b is None:
        return []
    return [Text(f"Check by hand (I-b, R(l) = 0): the least mass with y_t <= {ctx.params.limits.static_deflection:g} m "
                 f"is {m_star:.5f} kg (I_m1 at its lower bound, b = 30 mm, h from the deflection bound); the GA reached "
                 f"{s_b['mass']:.5f} kg ({100 * (s_b['mass'] / m_star - 1):+.3f} %), the paper's GA {paper_mass} kg.")]


def fig10(ctx: Context) -> list:
    from flexrbo_ros.optimisation.output import plot_fronts_by_bound

    out, rows, best_r = [Heading("Fig. 10: type III fronts for each R(l)", 3)], [], []
    for n3 in TYPE3:
        runs = [run_problem(ctx, n3, r) for r in paper.TYPE3_BOUNDS]
        name = f"fig10_{n3}.png"
        plot_fronts_by_bound(runs, ctx.out / name)
        out.append(Figure(name, f"Fig. 10: the {n3} front for each bound R(l), one panel each; the front for "
                          f"R(l) = {paper.TYPE3_BOUNDS[0]:g} in grey behind the others."))
        best_r += [s["reliability"] for s in runs[-1].solutions]
        for r, res in zip(paper.TYPE3_BOUNDS, runs):
            feas = [s for s in res.solutions if s["feasible"]]
            pw = [s["actuator_power"] for s in feas]
            rows.append((n3, f"{r:g}", len(feas), f"{min(pw):.4g}..{max(pw):.4g}" if pw else "-",
                         f"{res.hypervolume:.4f}", f"{min(s['reliability'] for s in feas):.4f}" if feas else "-"))
    top = max(best_r, default=float("nan"))
    shown = ", ".join(f"{r:g}" for r in paper.FIG10_BOUNDS)
    return out + [
        Table(("problem", "R(l)", "feasible solutions", "Pot range [W]", "hypervolume", "min R_f"), rows,
              "Type III fronts for each bound"),
        Text(f"R(l) = {paper.TYPE3_BOUNDS[-1]:g} (Table 4 lists it) admits no design here: FORM's R_f = Phi(beta) is "
             f"below 1 for every finite beta, and the most reliable design inside the bounds reaches R_f = {top:.8f}. "
             f"The paper's Fig. 10 shows fronts for {shown} only."),
        Text("Raising R(l) removes the cheap, flexible end of each front: the power range and the hypervolume shrink, "
             "as the paper reports (\"increasing the minimum reliability decreases the number of elements of the "
             "optimal solution set\"). NSGA-II keeps its whole population on the front, so the count of solutions does "
             "not fall the way MATLAB's gamultiobj with a Pareto fraction reports it; the front's extent does."),
        Text("Table 3 describes III-h as \"minimization of mass and maximization of first mode frequency\" while its "
             "formula reads min Pot, max omega_1; this project follows the formula.")]


def report_runs() -> list[tuple[str, float | None]]:
    """Every (problem, bound) this section runs: the type II fronts, the type I optima for
    each bound of Table 4, the type III fronts for each bound of Fig. 10."""
    return ([(n, None) for n in TYPE2] + [(n, r) for n in WHY_TABLE4 for r in paper.TYPE1_BOUNDS]
            + [(n, r) for n in TYPE3 for r in paper.TYPE3_BOUNDS])


def prefetch(ctx: Context) -> None:
    """Start computing :func:`report_runs` in worker processes, one per core (none on a
    single core), while the other sections compute."""
    from flexrbo_ros.model.parallel import default_threads

    from .runs import RunPool

    workers = default_threads()
    if workers > 1 and ctx.runs is None:
        ctx.runs = RunPool(ctx, workers)
        ctx.runs.submit(report_runs())


def section(ctx: Context) -> list:
    s = ctx.scale
    head = [Heading("Figs. 9-10 and Table 4: reliability-based optimisation (Table 3)"),
            Text(f"GA (type I) and NSGA-II (types II, III), population {s.population}, {s.generations} generations, "
                 f"binary tournament, SBX crossover with probability 0.8, polynomial mutation, seed {s.seed}; R_f by "
                 "FORM. Each run is in `runs/` with its result.json, solutions.csv, history.csv and plots "
                 "(docs/outputs.md).")]
    type2 = {n: run_problem(ctx, n, None) for n in TYPE2}
    type1 = {(n, r): run_problem(ctx, n, r) for n in WHY_TABLE4 for r in paper.TYPE1_BOUNDS}
    return head + fig9_table4(ctx, type1, type2) + mass_check(ctx, type1) + fig10(ctx)
