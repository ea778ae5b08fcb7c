"""The paper's readings (issue 16): where the paper reads two ways, every combination of the
options beside its printed numbers, with one distance per table, by
:mod:`flexrbo_ros.study.readings`. Opt-in (``flexrbo paper --readings``): it optimises
Table 4 once per well-posed reading, minutes at the quick scale, a quarter of an hour or
more at the paper's."""

from __future__ import annotations

from .document import Context, Heading, Table, Text

#: the study's GA per reading, at most (the paper's 45 x 100 for all 16 readings would take hours)
STUDY_GA = {"population": 20, "generations": 20}


def in_effect(params) -> str:
    """The sentence that names the reading of ``params`` and why the defaults are what they are."""
    from flexrbo_ros.study.readings import Reading

    r = Reading.of(params)
    return (f"Readings of the paper in effect: manoeuvre.drive = {r.drive}, uncertainty.correlation = "
            f"{r.correlation}, hub.frequencies = {r.hub}, manoeuvre.window = {r.window}. The defaults are the "
            "reading nearest the paper's printed numbers (Table 2, Table 4, Fig. 4) among those whose FORM stays "
            "within 0.03 of MCS on Table 2 and across the design box, by the study in docs/model.md (\"The paper's "
            "readings\"); `flexrbo paper --readings` recomputes its tables.")


def section(ctx: Context) -> list:
    from flexrbo_ros.study.readings import Reading, run_study, study_tables

    s = ctx.scale
    population, generations = min(s.population, STUDY_GA["population"]), min(s.generations, STUDY_GA["generations"])
    study = run_study(base=ctx.params, samples=s.mcs_samples, population=population, generations=generations,
                      progress=lambda line: ctx.note(f"readings: {line}"))
    out = [Heading("The paper's readings"),
           Text("Where the paper reads two ways the model has a named option: manoeuvre.drive (feedforward: the "
                "torque of the nominal rigid inertia; prescribed: the hub follows the slew), "
                "uncertainty.correlation (independent inputs, or Eq. 19 read literally: one common xi for E, rho "
                "and m_p), hub.frequencies (free or clamped) and manoeuvre.window (motion or residual). Each "
                f"combination: Table 2 by MCS ({s.mcs_samples} Latin-hypercube samples per design) and FORM, Fig. 4's "
                f"frequencies, Table 4 at the paper's designs and optimised by GA ({population} x {generations}) where "
                "FORM is within 0.03 of MCS on every design of Table 2 (well-posed). Distances: 0 = the paper's "
                "numbers.")]
    out += [Table(table.header, table.rows, title) for title, table in study_tables(study)]
    try:
        nearest = study.nearest()
    except ValueError as exc:
        return out + [Text(f"{exc}.")]
    here = Reading.of(ctx.params)
    mine = next((r for r in study.results if r.reading == here), None)
    out.append(Text(f"Nearest well-posed reading consistent with Table 4's optima: {nearest.reading.label} (overall "
                    f"distance {nearest.distances['overall']:.3f}); this report's reading: {here.label}"
                    + (f" ({mine.distances['overall']:.3f})" if mine is not None else "")
                    + ". Well-posed here means on Table 2's designs; the defaults also ask it across the design box "
                    "(bench/study_readings.py --box, docs/model.md)."))
    return out
