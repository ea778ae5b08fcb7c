"""The paper's readings beside its printed numbers (project issue 16).

Where the text of "Reliability-Based Optimization of Flexible Manipulators" (DOI
10.1007/s42417-022-00737-z) allows two meanings, the model has a named option
(docs/decisions.md): ``manoeuvre.drive`` (D7: feed-forward torque or a hub that follows
the slew), ``uncertainty.correlation`` (Eq. 19: independent inputs or one xi),
``hub.frequencies`` (D4: free or clamped hub) and ``manoeuvre.window`` (D8: the whole
motion or the residual vibration). A :class:`Reading` is one combination of them.

:func:`run_study` computes for each reading, beside the paper's numbers:

- Table 2: R_f of its ten designs by Latin-hypercube MCS and by FORM, FORM's model runs;
- Fig. 4: omega_1 and omega_2 at Table 5's nominal design;
- Table 4 at the paper's own nine designs: power, mass, sigma_omega1 and R_f (FORM);
- Table 4 optimised (well-posed readings only): the type-I optima (GA at a stated scale).

and one distance per table (0: the paper's numbers), see :class:`ReadingResult`. A
reading is well-posed when FORM is within :data:`WELL_POSED_FORM_ERROR` of MCS on every
design of Table 2 (the paper's own check); it is consistent with the paper when the
nine designs Table 4 prints as optima satisfy h2 (``omega_1 >= omega^(l)``; h1 is active
at the R(l) = 0 optima within the rounding of the printed h, D1, so it cannot tell).
:func:`render_markdown` writes the tables (:func:`study_tables` gives them).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
from scipy.stats import norm

from flexrbo_ros.model import objectives as obj
from flexrbo_ros.model.dynamics import tip_vibration
from flexrbo_ros.model.parameters import (CORRELATIONS, DESIGN_LOWER, DESIGN_UPPER, DRIVES, HUB_FREQUENCIES, WINDOWS,
                                          ManipulatorParameters, resolve_params)
from flexrbo_ros.optimisation.driver import OptimiserSettings, optimise
from flexrbo_ros.optimisation.evaluation import InProcessEvaluator
from flexrbo_ros.optimisation.problems import REPORTED, problem_spec
from flexrbo_ros.report.paper_values import OMEGA, TABLE2, TABLE2_DESIGNS, TABLE4
from flexrbo_ros.model.uncertainty import UncertaintyModel, standard_normal_samples
from flexrbo_ros.reliability.limit_state import design_reliability

#: largest |R_f(FORM) - R_f(MCS)| over Table 2's designs of a well-posed reading
WELL_POSED_FORM_ERROR = 0.03
#: the paper's R_f by MCS, FORM and FORM's model runs of Table 2, (10,) each
PAPER_MCS = np.array([row[1] for row in TABLE2])
PAPER_FORM = np.array([row[2] for row in TABLE2])
PAPER_FORM_RUNS = np.array([row[4] for row in TABLE2])
#: pairs of Table 2's designs that differ in h alone (the same I_m1 and b)
H_PAIRS = ((0, 1), (1, 2), (3, 4), (4, 5), (6, 7), (8, 9))
#: Table 4's rows (problem, R(l)), its designs (9, 3) and objective values (9,)
TABLE4_ROWS = tuple(TABLE4)
TABLE4_DESIGNS = np.array([TABLE4[k][0] for k in TABLE4_ROWS])
TABLE4_VALUES = np.array([TABLE4[k][1] for k in TABLE4_ROWS])
#: Table 5's nominal design [I_m1, h, b] (the parameters' defaults), of Fig. 4
TABLE5_DESIGN = ManipulatorParameters().design.to_array()
#: LHS samples that replace a FORM answer that did not converge
FALLBACK_SAMPLES = 4000


@dataclass(frozen=True)
class Reading:
    """One combination of the options where the paper reads two ways."""

    drive: str  #: manoeuvre.drive
    correlation: str  #: uncertainty.correlation
    hub: str  #: hub.frequencies
    window: str  #: manoeuvre.window

    @classmethod
    def of(cls, params: ManipulatorParameters | None = None) -> "Reading":
        """The reading of ``params`` (default: the defaults)."""
        p = resolve_params(params)
        return cls(p.manoeuvre.drive, p.uncertainty.correlation, p.hub.frequencies, p.manoeuvre.window)

    @property
    def overrides(self) -> dict[str, str]:
        """The reading as ``--set`` overrides."""
        return {"manoeuvre.drive": self.drive, "uncertainty.correlation": self.correlation,
                "hub.frequencies": self.hub, "manoeuvre.window": self.window}

    def params(self, base: ManipulatorParameters | None = None) -> ManipulatorParameters:
        """``base`` (default: the defaults) with this reading's options."""
        return resolve_params(base).override(self.overrides)

    @property
    def reliability_key(self) -> tuple[str, str, str]:
        """The options delta depends on (the hub condition sets only the frequencies)."""
        return self.drive, self.correlation, self.window

    @property
    def label(self) -> str:
        return f"{self.drive}, {self.correlation}, {self.hub} hub, {self.window}"


#: the defaults before issue 16 ("today" in the issue): the study's baseline
PREVIOUS = Reading("feedforward", "independent", "free", "motion")


def all_readings() -> tuple[Reading, ...]:
    """Every combination of the four options (16)."""
    return tuple(Reading(*c) for c in itertools.product(DRIVES, CORRELATIONS, HUB_FREQUENCIES, WINDOWS))


# ---- Table 2 ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Table2:
    """Table 2's designs in one reading: R_f by LHS-MCS and by FORM, FORM's runs."""

    mcs: np.ndarray
    form: np.ndarray
    form_runs: np.ndarray
    form_converged: np.ndarray
    samples: int
    seed: int
    delta_cov: float  #: coefficient of variation of delta at Table 2's first design
    implied: np.ndarray  #: (6,) the paper's spread of ln delta per H_PAIRS pair (see implied_spread)

    @property
    def form_error(self) -> float:
        """max |R_f(FORM) - R_f(MCS)| over the designs."""
        return float(np.max(np.abs(self.form - self.mcs)))

    @property
    def well_posed(self) -> bool:
        return self.form_error <= WELL_POSED_FORM_ERROR

    @property
    def distance(self) -> float:
        """Mean |R_f(MCS) - the paper's R_f(MCS)| over the ten designs."""
        return float(np.mean(np.abs(self.mcs - PAPER_MCS)))


def delta_cov(params: ManipulatorParameters, design, *, samples: int = 4000, seed: int = 0) -> float:
    """std / mean of delta at ``design`` over ``samples`` LHS points of the inputs: the
    spread that sets how steeply R_f changes with the design."""
    u = standard_normal_samples(samples, UncertaintyModel(params).dim, seed)
    delta = tip_vibration(np.broadcast_to(design, (samples, 3)), params, u)
    return float(delta.std(ddof=1) / delta.mean())


def implied_spread(params: ManipulatorParameters, reliability=PAPER_MCS) -> np.ndarray:
    """The standard deviation of ln delta that ``reliability`` (10,) at Table 2's designs
    implies for each pair of :data:`H_PAIRS`, with a lognormal delta whose median moves
    as this model's mean-input delta does: ``(ln d_b - ln d_a) / (Phi^-1(R_a) -
    Phi^-1(R_b))``, (6,); NaN where R is 0 or 1."""
    d = np.log(tip_vibration(TABLE2_DESIGNS, params))
    z = norm.ppf(np.clip(np.asarray(reliability, float), 0.0, 1.0))
    a, b = np.array(H_PAIRS).T
    with np.errstate(invalid="ignore"):
        out = (d[b] - d[a]) / (z[a] - z[b])
    return np.where(np.isfinite(z[a]) & np.isfinite(z[b]), out, np.nan)


def table2(params: ManipulatorParameters, *, samples: int = 15000, seed: int = 0) -> Table2:
    """Table 2 in ``params``: LHS with ``samples`` per design (the paper: 15,000) and FORM."""
    mcs = design_reliability(TABLE2_DESIGNS, params, method="lhs", samples=samples, seed=seed)
    form = design_reliability(TABLE2_DESIGNS, params, method="form")
    return Table2(np.array([r.reliability for r in mcs]), np.array([r.reliability for r in form]),
                  np.array([r.evaluations for r in form]), np.array([r.converged for r in form]), samples, seed,
                  delta_cov(params, TABLE2_DESIGNS[0], seed=seed), implied_spread(params))


@dataclass(frozen=True)
class BoxCheck:
    """FORM against LHS-MCS over random designs inside Table 6's bounds: where the
    optimiser goes, not only at Table 2's designs."""

    form: np.ndarray
    mcs: np.ndarray
    converged: np.ndarray
    samples: int

    @property
    def spread(self) -> np.ndarray:
        """The designs whose R_f by MCS lies in (0.01, 0.99)."""
        return (self.mcs > 0.01) & (self.mcs < 0.99)

    @property
    def error(self) -> np.ndarray:
        return np.abs(self.form - self.mcs)


def box_check(params: ManipulatorParameters, *, designs: int = 200, samples: int = 4000, seed: int = 5) -> BoxCheck:
    """FORM and LHS (``samples``) at ``designs`` uniform random designs (seeded)."""
    X = DESIGN_LOWER + np.random.default_rng(seed).random((designs, 3)) * (DESIGN_UPPER - DESIGN_LOWER)
    form = design_reliability(X, params, method="form")
    mcs = design_reliability(X, params, method="lhs", samples=samples)
    return BoxCheck(np.array([r.reliability for r in form]), np.array([r.reliability for r in mcs]),
                    np.array([r.converged for r in form]), samples)


def render_box(checks: dict[Reading, BoxCheck]) -> StudyTable:
    """One row per reading: how often FORM stops early or errs by more than 0.03."""
    rows = []
    for reading, c in checks.items():
        conv = c.converged.astype(bool)
        rows.append([_short(reading, ("drive", "correlation", "window")), str(len(c.mcs)), str(int(c.spread.sum())),
                     str(int(np.sum(~conv & c.spread))), str(int(np.sum(c.error > WELL_POSED_FORM_ERROR))),
                     f"{c.error[conv].max():.3f}", f"{c.error.max():.3f}"])
    return _table(["drive/correlation/window", "designs", "0.01 < R_f(MCS) < 0.99", "FORM not converged there",
                   "abs(FORM - MCS) > 0.03", "max error, converged", "max error, all"], rows)


# ---- Fig. 4 -----------------------------------------------------------------------------
def fig4(params: ManipulatorParameters) -> np.ndarray:
    """omega_1, omega_2 [rad/s] at Table 5's nominal design (hub ``hub.frequencies``), (2,)."""
    return obj.natural_frequencies(TABLE5_DESIGN, params, n=2)[0]


def relative_error(values, paper) -> float:
    """Mean |value / paper - 1|."""
    return float(np.mean(np.abs(np.asarray(values) / np.asarray(paper) - 1)))


# ---- Table 4 ----------------------------------------------------------------------------
def checked_reliability(X: np.ndarray, params: ManipulatorParameters) -> tuple[np.ndarray, np.ndarray]:
    """R_f of designs X (K, 3) by FORM, by LHS (:data:`FALLBACK_SAMPLES`, seed 0) where
    FORM did not converge; and which rows fell back, (K,) each. A peak whose maximum
    moves from the accelerating to the braking phase kinks delta(u), and the improved
    HL-RF can stop off the limit state there (R_f 0.41 against MCS's 0.24 was seen)."""
    form = design_reliability(X, params, method="form")
    R = np.array([r.reliability for r in form])
    bad = ~np.array([r.converged for r in form], dtype=bool)
    return _lhs_fallback(R, X, params, bad), bad


def _lhs_fallback(R: np.ndarray, X: np.ndarray, params: ManipulatorParameters, bad: np.ndarray) -> np.ndarray:
    """``R`` with the rows ``bad`` replaced by LHS (:data:`FALLBACK_SAMPLES`, seed 0)."""
    if not bad.any():
        return R
    R = np.array(R, dtype=float)
    R[bad] = [r.reliability for r in design_reliability(X[bad], params, method="lhs", samples=FALLBACK_SAMPLES)]
    return R


@dataclass
class CheckedEvaluator:
    """An optimiser evaluator whose R_f are :func:`checked_reliability`'s: FORM's where it
    converged, else LHS's, so that an optimum never rests on a FORM that stopped early."""

    inner: InProcessEvaluator

    def __call__(self, X) -> dict[str, np.ndarray]:
        out = self.inner(X)
        if "reliability" in out:
            bad = np.asarray(out["reliability_converged"]) == 0  # NaN (skipped) is not bad
            out["reliability"] = _lhs_fallback(out["reliability"], np.asarray(X, float), self.inner.params, bad)
        return out


def objective_of(problem: str) -> str:
    """The quantity a type-I problem minimises (``actuator_power``, ``mass``, ...)."""
    return problem_spec(problem).objectives[0]


def rises(values: np.ndarray) -> np.ndarray:
    """Per type-I problem, ``f(R(l)) / f(R(l) = 0) - 1`` at the two other bounds: (3, 2)
    from the nine values in Table 4's row order."""
    v = np.asarray(values, float).reshape(3, 3)
    return v[:, 1:] / v[:, :1] - 1


def table4_distance(values: np.ndarray) -> float:
    """Mean relative error of the nine objective values against Table 4."""
    return relative_error(values, TABLE4_VALUES)


def table4_shape_distance(values: np.ndarray) -> float:
    """The same without the absolute power, which the lost manoeuvre of Fig. 4b sets (D7):
    mean relative error of the six mass and sigma_omega1 values and mean |difference| of
    the two rises of the power, averaged over the eight numbers."""
    v = np.asarray(values, float)
    scale_free = np.abs(v[3:] / TABLE4_VALUES[3:] - 1)
    power_rise = np.abs(rises(v)[0] - rises(TABLE4_VALUES)[0])
    return float(np.mean(np.concatenate([scale_free, power_rise])))


@dataclass(frozen=True)
class PaperDesigns:
    """Table 4's nine printed designs evaluated in one reading (no optimiser involved)."""

    power: np.ndarray  #: [W]
    mass: np.ndarray  #: [kg]
    sigma_omega1: np.ndarray  #: [rad/s]
    reliability: np.ndarray  #: R_f by FORM
    h2: np.ndarray  #: omega^(l) - omega_1 [rad/s] (feasible when <= 0)

    @property
    def values(self) -> np.ndarray:
        """Each row's own objective (power for I-a, mass for I-b, sigma for I-c), (9,)."""
        by_name = {"actuator_power": self.power, "mass": self.mass, "sigma_omega1": self.sigma_omega1}
        return np.array([by_name[objective_of(p)][k] for k, (p, _) in enumerate(TABLE4_ROWS)])

    @property
    def h2_violations(self) -> int:
        """How many of the paper's optima violate h2 in this reading."""
        return int(np.sum(self.h2 > 0))

    @property
    def reliability_distance(self) -> float:
        """Mean |R_f - R(l)| over the six designs with a bound R(l) > 0: an optimum of
        power or mass lies on its reliability bound when both rise with h and b."""
        bound = np.array([b for _, b in TABLE4_ROWS])
        return float(np.mean(np.abs(self.reliability - bound)[bound > 0]))


def paper_designs(params: ManipulatorParameters, reliability: np.ndarray | None = None) -> PaperDesigns:
    """Power, mass, sigma_omega1 (n_s = 100), R_f (FORM) and h2 at Table 4's designs;
    ``reliability``: their R_f when computed already (it depends on the reading's
    :attr:`Reading.reliability_key` only)."""
    o = obj.evaluate(TABLE4_DESIGNS, params)
    R = checked_reliability(TABLE4_DESIGNS, params)[0] if reliability is None else reliability
    return PaperDesigns(o.actuator_power, o.mass, o.sigma_omega1, R, o.h2)


@dataclass(frozen=True)
class Table4:
    """The nine type-I optima of one reading (GA, ``population`` x ``generations``)."""

    designs: np.ndarray  #: (9, 3)
    values: np.ndarray  #: (9,) each problem's objective
    reliability: np.ndarray  #: (9,) R_f of the optimum as the search saw it (checked_reliability)
    reliability_mcs: np.ndarray  #: (9,) R_f of the optimum by 15,000 LHS samples (a check)
    feasible: np.ndarray  #: (9,)
    population: int
    generations: int
    seed: int

    @property
    def distance(self) -> float:
        return table4_distance(self.values)

    @property
    def shape_distance(self) -> float:
        return table4_shape_distance(self.values)


def table4(params: ManipulatorParameters, *, population: int = 20, generations: int = 20, seed: int = 1) -> Table4:
    """Solve I-a, I-b, I-c at Table 4's bounds R(l) = 0, 0.33, 0.66 with ``params`` (the
    reliabilities by :class:`CheckedEvaluator`)."""
    settings = OptimiserSettings(population=population, generations=generations, seed=seed)
    designs, values, rel, feasible = [], [], [], []
    for problem, bound in TABLE4_ROWS:
        spec = problem_spec(problem, bound)
        res = optimise(spec, params=params, settings=settings,
                       evaluator=CheckedEvaluator(InProcessEvaluator(spec, params)),
                       final_evaluator=CheckedEvaluator(InProcessEvaluator(spec, params, quantities=REPORTED,
                                                                           skip_infeasible_reliability=False)))
        sol = res.solutions[0]
        designs.append(sol["design"])
        values.append(sol[objective_of(problem)])
        rel.append(sol["reliability"])
        feasible.append(sol["feasible"])
    designs = np.array(designs)
    mcs = np.array([r.reliability for r in design_reliability(designs, params, method="lhs", samples=15000)])
    return Table4(designs, np.array(values), np.array(rel), mcs, np.array(feasible), population, generations, seed)


# ---- the study --------------------------------------------------------------------------
@dataclass(frozen=True)
class ReadingResult:
    """Everything the study computed for one reading; ``table4`` is None when the reading
    is not well-posed or was not optimised."""

    reading: Reading
    table2: Table2
    omega: np.ndarray
    at_paper: PaperDesigns
    table4: Table4 | None = None

    @property
    def consistent(self) -> bool:
        """Well-posed, and the paper's Table 4 optima satisfy h2 in this reading."""
        return self.table2.well_posed and self.at_paper.h2_violations == 0

    @property
    def fig4_distance(self) -> float:
        """Mean |omega_i / paper - 1|, i = 1, 2."""
        return relative_error(self.omega, OMEGA)

    @property
    def distances(self) -> dict[str, float]:
        """One distance per table (NaN where not computed) and ``overall``: the sum of
        Table 2's, Fig. 4's and Table 4's without the absolute power (optimised where
        there is a Table 4, else at the paper's designs)."""
        t4 = self.table4
        shape = t4.shape_distance if t4 is not None else table4_shape_distance(self.at_paper.values)
        return {
            "table2": self.table2.distance,
            "fig4": self.fig4_distance,
            "table4": t4.distance if t4 is not None else np.nan,
            "table4_shape": shape,
            "paper_designs": table4_distance(self.at_paper.values),
            "paper_designs_reliability": self.at_paper.reliability_distance,
            "overall": self.table2.distance + self.fig4_distance + shape,
        }


@dataclass(frozen=True)
class Study:
    results: tuple[ReadingResult, ...]
    samples: int
    seed: int
    base: dict = field(default_factory=dict)

    def ranked(self, *, consistent: bool = True) -> list[ReadingResult]:
        """The well-posed readings (and consistent, by default), nearest first."""
        ok = [r for r in self.results if (r.consistent if consistent else r.table2.well_posed)]
        return sorted(ok, key=lambda r: r.distances["overall"])

    def nearest(self) -> ReadingResult:
        """The consistent reading of the smallest overall distance."""
        ok = self.ranked()
        if not ok:
            raise ValueError("no reading of the study is well-posed and consistent with Table 4's optima")
        return ok[0]

    def result(self, reading: Reading) -> ReadingResult:
        return next(r for r in self.results if r.reading == reading)


def run_study(readings: Sequence[Reading] | None = None, *, base: ManipulatorParameters | None = None,
              samples: int = 15000, seed: int = 0, population: int = 20, generations: int = 20, opt_seed: int = 1,
              optimise_readings: Callable[[Reading, Table2], bool] | None = None,
              progress: Callable[[str], None] | None = None) -> Study:
    """The study over ``readings`` (default :func:`all_readings`). Table 2 is computed
    once per :attr:`Reading.reliability_key`; Table 4 is optimised for the readings
    ``optimise_readings(reading, table2)`` accepts (default: every well-posed one)."""
    readings = tuple(readings or all_readings())
    accept = optimise_readings or (lambda reading, t2: t2.well_posed)
    say = progress or (lambda message: None)
    tables2: dict[tuple[str, str, str], Table2] = {}
    reliability4: dict[tuple[str, str, str], np.ndarray] = {}  # R_f at Table 4's designs
    out = []
    for reading in readings:
        params = reading.params(base)
        key = reading.reliability_key
        if key not in tables2:
            say(f"Table 2: {reading.label}")
            tables2[key] = table2(params, samples=samples, seed=seed)
            reliability4[key] = checked_reliability(TABLE4_DESIGNS, params)[0]
        t2 = tables2[key]
        t4 = None
        if accept(reading, t2):
            say(f"Table 4 ({population} x {generations}): {reading.label}")
            t4 = table4(params, population=population, generations=generations, seed=opt_seed)
        out.append(ReadingResult(reading, t2, fig4(params), paper_designs(params, reliability4[key]), t4))
    return Study(tuple(out), samples, seed, resolve_params(base).to_dict())


# ---- tables -------------------------------------------------------------------------------
@dataclass(frozen=True)
class StudyTable:
    """One table of the study: its header and rows of text (markdown here, a report table
    in :mod:`flexrbo_ros.report.readings`)."""

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]

    def markdown(self) -> str:
        lines = ["| " + " | ".join(self.header) + " |", "|" + "---|" * len(self.header)]
        lines += ["| " + " | ".join(row) + " |" for row in self.rows]
        return "\n".join(lines)


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> StudyTable:
    return StudyTable(tuple(header), tuple(tuple(row) for row in rows))


def _short(reading: Reading, key: Sequence[str] = ("drive", "correlation", "hub", "window")) -> str:
    return "/".join(getattr(reading, k) for k in key)


def _design(x) -> str:
    return f"[{x[0]:.3g}, {x[1]:.4g}, {x[2]:.4g}]"


def _value(problem: str, v: float) -> str:
    return f"{v:.4g}" if objective_of(problem) != "sigma_omega1" else f"{v:.3g}"


def render_summary(study: Study) -> StudyTable:
    """One row per reading: well-posedness and the distances."""
    rows = []
    for r in study.results:
        d = r.distances
        t4 = "" if r.table4 is None else f"{d['table4']:.2f} / {d['table4_shape']:.3f}"
        rows.append([_short(r.reading), f"{r.table2.form_error:.3f}", str(int(np.sum(~r.table2.form_converged))),
                     "yes" if r.table2.well_posed else "no", str(r.at_paper.h2_violations),
                     f"{d['table2']:.3f}", f"{d['fig4']:.3f}", t4,
                     f"{d['paper_designs']:.2f} / {d['paper_designs_reliability']:.3f}", f"{d['overall']:.3f}"])
    return _table(["drive/correlation/hub/window", "max abs(FORM - MCS)", "FORM not conv.", "well-posed",
                   "paper's optima with h2 > 0",
                   "Table 2 mean abs(dR_f)", "Fig. 4 mean rel. err.", "Table 4 optimised: all 9 / no power scale",
                   "paper's designs: Table 4 / mean abs(R_f - R(l))", "overall"], rows)


def render_table2(study: Study) -> StudyTable:
    """Table 2 beside the paper's: one column per reliability key (the hub does not enter)."""
    seen: dict[tuple, ReadingResult] = {}
    for r in study.results:
        seen.setdefault(r.reading.reliability_key, r)
    cols = list(seen.values())
    rows = []
    for k, x in enumerate(TABLE2_DESIGNS):
        rows.append([_design(x), f"{PAPER_MCS[k]:.4f}", f"{PAPER_FORM[k]:.4f} ({PAPER_FORM_RUNS[k]})"]
                    + [f"{r.table2.mcs[k]:.3f} / {r.table2.form[k]:.3f} ({r.table2.form_runs[k]})" for r in cols])
    rows.append(["mean abs(dR_f(MCS))", "", ""] + [f"{r.table2.distance:.3f}" for r in cols])
    rows.append(["CoV of delta at the first x_d", "", ""] + [f"{r.table2.delta_cov:.3f}" for r in cols])
    rows.append(["the paper's R_f: implied std of ln delta, pairs in h", "", ""]
                + ["/".join(f"{v:.2f}" for v in r.table2.implied) for r in cols])
    header = ["x_d", "paper MCS", "paper FORM (runs)"] + [_short(r.reading, ("drive", "correlation", "window"))
                                                         for r in cols]
    return _table(header, rows)


def render_fig4(study: Study) -> StudyTable:
    seen: dict[str, ReadingResult] = {}
    for r in study.results:
        seen.setdefault(r.reading.hub, r)
    rows = [["paper", f"{OMEGA[0]:.2f}", f"{OMEGA[1]:.2f}", f"{OMEGA[1] / OMEGA[0]:.2f}", ""]]
    rows += [[f"{hub} hub", f"{r.omega[0]:.2f}", f"{r.omega[1]:.2f}", f"{r.omega[1] / r.omega[0]:.2f}",
              f"{r.fig4_distance:.3f}"] for hub, r in seen.items()]
    return _table(["Table 5's design", "omega_1 [rad/s]", "omega_2 [rad/s]", "ratio", "mean rel. err."], rows)


def render_paper_designs(study: Study, results: Sequence[ReadingResult] | None = None) -> StudyTable:
    """Table 4's printed designs in each reading: the row's objective and R_f (FORM)."""
    cols = list(results or study.results)
    rows = []
    for k, (problem, bound) in enumerate(TABLE4_ROWS):
        rows.append([f"{problem} R(l)={bound:g}", _design(TABLE4_DESIGNS[k]), _value(problem, TABLE4_VALUES[k])]
                    + [f"{_value(problem, r.at_paper.values[k])} / {r.at_paper.reliability[k]:.3f}" for r in cols])
    return _table(["problem", "paper's x_d", "paper"] + [_short(r.reading) for r in cols], rows)


def render_table4(study: Study, results: Sequence[ReadingResult] | None = None, *, designs: bool = False) -> StudyTable:
    """The optimised Table 4: each problem's objective (and with ``designs`` the optimum)."""
    cols = [r for r in (results or study.results) if r.table4 is not None]
    rows = []
    for k, (problem, bound) in enumerate(TABLE4_ROWS):
        row = [f"{problem} R(l)={bound:g}", _value(problem, TABLE4_VALUES[k])]
        for r in cols:
            cell = _value(problem, r.table4.values[k])
            if designs:
                cell += (f" {_design(r.table4.designs[k])} R={r.table4.reliability[k]:.3f}"
                         f" (MCS {r.table4.reliability_mcs[k]:.3f})")
            row.append(cell + ("" if r.table4.feasible[k] else " (infeasible)"))
        rows.append(row)
    rows.append(["mean rel. err. (all 9)", ""] + [f"{r.table4.distance:.2f}" for r in cols])
    rows.append(["the same, power by its rises", ""] + [f"{r.table4.shape_distance:.3f}" for r in cols])
    header = ["problem", "paper"] + [f"{_short(r.reading)} ({r.table4.population} x {r.table4.generations})"
                                     for r in cols]
    return _table(header, rows)


#: the parts of :func:`render_markdown`, in order
SECTIONS = ("summary", "table2", "fig4", "paper_designs", "table4")


def study_tables(study: Study, *, sections: Sequence[str] = SECTIONS) -> list[tuple[str, StudyTable]]:
    """The study's tables (``sections``), each with its title."""
    parts = {
        "summary": ("Summary (distances: 0 = the paper's numbers)", lambda: render_summary(study)),
        "table2": ("Table 2: R_f by MCS / by FORM (FORM's model runs)", lambda: render_table2(study)),
        "fig4": ("Fig. 4: natural frequencies at Table 5's design", lambda: render_fig4(study)),
        "paper_designs": ("Table 4 at the paper's designs: the row's objective / R_f (FORM; LHS where it did not "
                          "converge)",
                          lambda: render_paper_designs(study, [r for r in study.results if r.table2.well_posed])),
        "table4": ("Table 4 optimised (GA population x generations)", lambda: render_table4(study)),
    }
    return [(parts[name][0], parts[name][1]()) for name in sections]


def render_markdown(study: Study, *, detail: Sequence[Reading] = (), sections: Sequence[str] = SECTIONS) -> str:
    """The study's tables (``sections``) as markdown; ``detail``: readings whose
    optimised designs are shown too."""
    out = [f"Table 2's MCS: {study.samples} Latin-hypercube samples per design (seed {study.seed})."]
    for title, table in study_tables(study, sections=sections):
        out += ["", title, "", table.markdown()]
    if detail:
        out += ["", "Table 4 optimised, with the optima [I_m1, h, b], R_f as the search saw it and by MCS", "",
                render_table4(study, [study.result(r) for r in detail], designs=True).markdown()]
    return "\n".join(out) + "\n"
