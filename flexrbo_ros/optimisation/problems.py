"""The eight reliability-based optimisation problems of the paper's Table 3 (Eq. 28).

=======  ==================================  =======================================
Problem  Objectives (natural sense)          Constraints (feasible when <= 0)
=======  ==================================  =======================================
I-a      min actuator_power                  h1, h2, R(l) - R_f
I-b      min mass                            h1, h2, R(l) - R_f
I-c      min sigma_omega1                    h1, h2, R(l) - R_f
II-d     min actuator_power, max reliability h1, h2
II-e     min mass, max reliability           h1, h2
II-f     min sigma_omega1, max reliability   h1, h2
III-g    min actuator_power, min y_t         R(l) - R_f
III-h    min actuator_power, max omega1      R(l) - R_f
=======  ==================================  =======================================

``h1 = y_t - y^(u)`` (D3), ``h2 = omega^(l) - omega_1`` (D4), ``R_f`` the reliability of
the vibration limit state (D8). Type III carries only the reliability bound, as Table 3
and Eq. (28c) state (for III-g, ``y_t`` is an objective; h1 would cut its front).

pymoo minimises, so a maximised quantity enters ``F`` negated; results always report
every quantity under its natural sign and name. pymoo's variables are the design
normalised to the unit cube, ``x_d = lower + z (upper - lower)`` with Table 6's bounds:
SBX and polynomial mutation are bound-relative anyway, and the unit cube keeps the
absolute tolerances inside pymoo (SBX's ``eps``, duplicate elimination) meaningful for
``I_m1 ~ 1e-5``. The constraints pymoo sees are scaled to be dimensionless (``h1 / y^(u)``,
``h2 / omega^(l)``, ``R(l) - R_f``) so that the constraint violation that ranks infeasible
designs adds comparable terms; results report ``h1`` [m] and ``h2`` [rad/s] raw.

Your own problem: a :class:`ProblemSpec` with any objectives among :data:`QUANTITIES`
(``omega2`` and the other Table 1 values are reported, not optimised), ``h1``/``h2``
and/or the bound ``R_f >= R(l)`` as constraints (``limits.static_deflection`` and
``limits.min_frequency`` set ``h1`` and ``h2``), over Table 6's design box; pass it to
:func:`~flexrbo_ros.optimisation.driver.optimise`. An ``evaluator`` of your own may
compute any quantity differently (e.g. another limit state under ``"reliability"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Mapping

import numpy as np
from pymoo.core.problem import Problem

from flexrbo_ros.model.objectives import operational_constraints
from flexrbo_ros.model.parameters import DESIGN_LOWER, DESIGN_UPPER, Limits
from flexrbo_ros.model.quantities import QUANTITY_UNITS
from flexrbo_ros.options import shown

#: quantity -> (sense, unit, name in words for plots, with the paper's symbol); units as
#: :data:`~flexrbo_ros.model.quantities.QUANTITY_UNITS`, R_f is [-]
QUANTITIES: dict[str, tuple[str, str, str]] = {
    q: (sense, QUANTITY_UNITS.get(q, "-"), label)
    for q, sense, label in (("actuator_power", "min", "actuator power Pot"), ("mass", "min", "mass m"),
                            ("sigma_omega1", "min", r"standard deviation of $\omega_1$, $\sigma_{\omega_1}$"),
                            ("reliability", "max", r"reliability $R_f$"),
                            ("static_tip_deflection", "min", r"static tip deflection $y_t$"),
                            ("omega1", "max", r"first natural frequency $\omega_1$"))}
#: every quantity a result reports per solution (the columns of solutions.csv), in this order
REPORTED = ("mass", "actuator_power", "sigma_omega1", "reliability", "static_tip_deflection", "omega1")

Evaluator = Callable[[np.ndarray], Mapping[str, np.ndarray]]


class ProblemError(ValueError):
    """Unknown problem or an option that does not apply to it."""


@dataclass(frozen=True)
class ProblemSpec:
    """One Table 3 problem, with its reliability bound ``R(l)`` where it has one."""

    name: str  #: "I-a" ... "III-h"
    rbo_type: str  #: "I", "II" or "III"
    objectives: tuple[str, ...]  #: quantities, natural names (see QUANTITIES)
    operational_constraints: bool  #: h1 and h2
    reliability_constraint: bool  #: R_f >= R(l)
    description: str
    min_reliability: float = 0.0  #: R(l); 0 where the problem has no reliability bound

    def __post_init__(self) -> None:
        if self.rbo_type not in ("I", "II", "III"):
            raise ProblemError(f"rbo_type must be 'I', 'II' or 'III' (Table 3), got {self.rbo_type!r}")
        if isinstance(self.objectives, str) or not isinstance(self.objectives, (tuple, list)) or not self.objectives:
            raise ProblemError(f"objectives must be a non-empty tuple of quantity names, got {self.objectives!r}")
        unknown = [q for q in self.objectives if q not in QUANTITIES]
        if unknown:
            raise ProblemError(f"unknown objective{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}: "
                               f"the objectives are among {', '.join(QUANTITIES)}")
        if len(set(self.objectives)) != len(self.objectives):
            raise ProblemError(f"objectives repeat a quantity: {self.objectives!r}")
        object.__setattr__(self, "objectives", tuple(self.objectives))
        for name in ("operational_constraints", "reliability_constraint"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ProblemError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if not self.reliability_constraint and self.min_reliability != 0.0:
            raise ProblemError("min_reliability needs reliability_constraint=True")

    def with_min_reliability(self, value: float) -> "ProblemSpec":
        """This problem with ``R(l) = value`` (only types I and III have the bound)."""
        if isinstance(value, (str, bytes, bool, np.bool_)):
            raise ProblemError(f"minimum reliability must be a number in [0, 1], got {value!r}")
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ProblemError(f"minimum reliability must be a number in [0, 1], got {value!r}") from None
        if not (math.isfinite(value) and 0.0 <= value <= 1.0):
            raise ProblemError(f"minimum reliability must be in [0, 1], got {value!r}")
        if not self.reliability_constraint and value != 0.0:
            raise ProblemError(f"{self.name} maximises the reliability and has no bound R(l): give no minimum reliability")
        return replace(self, min_reliability=value)

    @property
    def n_obj(self) -> int:
        return len(self.objectives)

    @property
    def signs(self) -> np.ndarray:
        """+1 for minimised objectives, -1 for maximised ones (pymoo's F = sign * value)."""
        return np.array([1.0 if QUANTITIES[q][0] == "min" else -1.0 for q in self.objectives])

    @property
    def constraint_names(self) -> tuple[str, ...]:
        names: tuple[str, ...] = ("h1", "h2") if self.operational_constraints else ()
        return names + (("reliability",) if self.reliability_constraint else ())

    @property
    def needs_reliability(self) -> bool:
        """Whether the optimiser needs R_f at all: a bound R(l) = 0 can never be violated
        (R_f >= 0), so with it the expensive reliability analysis is skipped exactly."""
        return "reliability" in self.objectives or (self.reliability_constraint and self.min_reliability > 0)

    @property
    def required(self) -> tuple[str, ...]:
        """Quantities an evaluator must return for this problem, in a fixed order."""
        need = set(self.objectives)
        if self.operational_constraints:
            need |= {"static_tip_deflection", "omega1"}
        if self.needs_reliability:
            need.add("reliability")
        return tuple(q for q in REPORTED if q in need)

    @property
    def label(self) -> str:
        """Name with the bound, e.g. ``III-g R(l)=0.33``."""
        return f"{self.name} R(l)={self.min_reliability:g}" if self.reliability_constraint else self.name

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "type": self.rbo_type,
            "objectives": [{"name": q, "sense": QUANTITIES[q][0], "unit": QUANTITIES[q][1]} for q in self.objectives],
            "constraints": list(self.constraint_names),
            "min_reliability": self.min_reliability if self.reliability_constraint else None,
            "description": self.description,
        }


_P = "actuator_power"
TABLE3: dict[str, ProblemSpec] = {
    s.name: s
    for s in (
        ProblemSpec("I-a", "I", (_P,), True, True, "minimise actuator power s.t. R_f >= R(l), h1, h2"),
        ProblemSpec("I-b", "I", ("mass",), True, True, "minimise mass s.t. R_f >= R(l), h1, h2"),
        ProblemSpec("I-c", "I", ("sigma_omega1",), True, True, "minimise the std of omega_1 s.t. R_f >= R(l), h1, h2"),
        ProblemSpec("II-d", "II", (_P, "reliability"), True, False, "minimise actuator power, maximise R_f s.t. h1, h2"),
        ProblemSpec("II-e", "II", ("mass", "reliability"), True, False, "minimise mass, maximise R_f s.t. h1, h2"),
        ProblemSpec("II-f", "II", ("sigma_omega1", "reliability"), True, False, "minimise the std of omega_1, maximise R_f s.t. h1, h2"),
        ProblemSpec("III-g", "III", (_P, "static_tip_deflection"), False, True, "minimise actuator power and tip deflection s.t. R_f >= R(l)"),
        ProblemSpec("III-h", "III", (_P, "omega1"), False, True, "minimise actuator power, maximise omega_1 s.t. R_f >= R(l)"),
    )
}
#: Type II front that matches each Type I problem (Fig. 9 draws them together)
MATCHING_TYPE2 = {"I-a": "II-d", "I-b": "II-e", "I-c": "II-f"}


def problem_spec(name: str, min_reliability: float | None = None) -> ProblemSpec:
    """The Table 3 problem ``name`` ("II-d"; also "d", "IId", case-insensitive)."""
    key = str(name).strip().replace("_", "-").replace(" ", "")
    by_letter = {s.name.split("-")[1]: s for s in TABLE3.values()}
    spec = None
    for s in TABLE3.values():
        if key.lower() in (s.name.lower(), s.name.replace("-", "").lower()):
            spec = s
    if spec is None and key.lower() in by_letter:
        spec = by_letter[key.lower()]
    if spec is None:
        raise ProblemError(f"unknown problem {shown(name)}; expected one of {', '.join(TABLE3)}")
    return spec if min_reliability is None else spec.with_min_reliability(min_reliability)


def to_design(Z: np.ndarray) -> np.ndarray:
    """Unit-cube variables (K, 3) -> designs [I_m1, h, b] (K, 3) inside Table 6's bounds."""
    Z = np.clip(np.asarray(Z, dtype=float), 0.0, 1.0)
    return DESIGN_LOWER + Z * (DESIGN_UPPER - DESIGN_LOWER)


def to_unit(X: np.ndarray) -> np.ndarray:
    """Designs (K, 3) -> unit-cube variables (inverse of :func:`to_design`)."""
    return (np.asarray(X, dtype=float) - DESIGN_LOWER) / (DESIGN_UPPER - DESIGN_LOWER)


def check_quantities(values: Mapping[str, np.ndarray], names, K: int, X: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """``values[name]`` as finite (K,) float arrays for every name, else a one-line error."""
    out = {}
    for name in names:
        if name not in values:
            raise ValueError(f"the evaluator returned no {name!r} (it returned {sorted(values)})")
        v = np.asarray(values[name], dtype=float).reshape(-1)
        if v.shape != (K,):
            raise ValueError(f"the evaluator returned {v.size} values of {name!r} for {K} designs")
        bad = ~np.isfinite(v)
        if bad.any():
            where = "" if X is None else f" at design {np.asarray(X)[np.argmax(bad)].tolist()}"
            raise ValueError(f"the evaluator returned a non-finite {name!r}{where}")
        out[name] = v
    return out


def constraint_values(spec: ProblemSpec, q: Mapping[str, np.ndarray], limits: Limits) -> dict[str, np.ndarray]:
    """Raw constraint values (feasible when <= 0): h1 [m], h2 [rad/s], reliability [-]."""
    out = {}
    if spec.operational_constraints:
        out["h1"], out["h2"] = operational_constraints(q["static_tip_deflection"], q["omega1"], limits)
    if spec.reliability_constraint:
        if "reliability" in q:
            out["reliability"] = spec.min_reliability - q["reliability"]
        elif spec.min_reliability > 0:
            raise ValueError(f"{spec.label} needs the reliability")
        else:  # R(l) = 0 is never violated; R_f is then not computed during the search
            out["reliability"] = np.zeros(len(next(iter(q.values()))))
    return out


class RBDOProblem(Problem):
    """A Table 3 problem for pymoo, vectorised over the population (elementwise=False).

    ``evaluator(X)`` receives the physical designs (K, 3) and returns a mapping with at
    least ``spec.required`` as (K,) arrays (natural signs); it is the only place that
    computes anything, so an in-process evaluator and one that calls remote services are
    interchangeable. Extra keys are ignored.
    """

    def __init__(self, spec: ProblemSpec, evaluator: Evaluator, limits: Limits | None = None):
        self.spec = spec
        self.evaluator = evaluator
        self.limits = limits or Limits()
        super().__init__(
            n_var=3,
            n_obj=spec.n_obj,
            n_ieq_constr=len(spec.constraint_names),
            xl=np.zeros(3),
            xu=np.ones(3),
            vtype=float,
            elementwise=False,
        )
        self._scale = {"h1": self.limits.static_deflection, "h2": self.limits.min_frequency, "reliability": 1.0}

    def _evaluate(self, Z, out, *args, **kwargs):
        X = to_design(Z)
        K = len(X)
        raw = self.evaluator(X)
        q = check_quantities(raw, self.spec.required, K, X)
        out["F"] = np.column_stack([q[name] for name in self.spec.objectives]) * self.spec.signs
        if self.n_ieq_constr:
            g = constraint_values(self.spec, q, self.limits)
            out["G"] = np.column_stack([g[name] / self._scale[name] for name in self.spec.constraint_names])
        # keep what was computed on the individuals: q_<name> (NaN where R_f was skipped),
        # and the model runs of the reliability analyses
        skipped = _column(raw, "reliability_skipped", K) > 0
        for name in REPORTED:
            if name in raw and np.shape(raw[name]) == (K,):
                v = np.asarray(raw[name], dtype=float)
                out["q_" + name] = np.where(skipped, np.nan, v) if name == "reliability" else v
        if "reliability_converged" in raw and np.shape(raw["reliability_converged"]) == (K,):
            out["q_reliability_converged"] = np.where(skipped, np.nan, np.asarray(raw["reliability_converged"], float))
        out["reliability_skipped"] = skipped.astype(float)
        out["model_runs"] = np.nan_to_num(_column(raw, "reliability_evaluations", K))


def _column(raw: Mapping[str, np.ndarray], name: str, K: int) -> np.ndarray:
    v = np.asarray(raw.get(name, np.zeros(K)), dtype=float).reshape(-1)
    return v if v.shape == (K,) else np.zeros(K)
