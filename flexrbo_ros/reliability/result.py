"""Result objects of the reliability methods (paper Sect. 3, Eqs. 26-27).

Both results are dataclasses in the spirit of :class:`scipy.optimize.OptimizeResult`:
status fields (``converged``/``success``, ``status``, ``message``), a readable ``repr``
and :meth:`to_dict` returning JSON-ready plain Python types.

Conventions shared by every method (standard-normal space ``u``):

- the limit state ``g(u) >= 0`` is safe, ``g(u) < 0`` is failure;
- ``failure_probability = Phi(-beta)`` (Eq. 26), ``reliability = Phi(beta) = 1 - P_f``;
- ``beta`` is *signed*: FORM gives ``beta = sign(g(0)) * |u*|`` with
  ``u* = argmin |u| s.t. g(u) = 0`` (Eq. 27), so a design whose mean point already fails
  has ``beta < 0`` and ``reliability < 0.5``; sampling gives the generalised index
  ``beta = Phi^-1(1 - P_f)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from flexrbo_ros.jsonable import to_jsonable
from flexrbo_ros.reliability.status import FormStatus, SamplingStatus

__all__ = ["FormResult", "SamplingResult", "to_jsonable"]


def _short(value: Any) -> str:
    if isinstance(value, np.ndarray):
        return np.array2string(value, precision=6, separator=", ", threshold=12)
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, tuple):
        return "(" + ", ".join(_short(v) for v in value) + ")"
    if isinstance(value, list):
        return f"[{len(value)} entries]"
    return repr(value)


@dataclass(repr=False)
class _ResultMixin:
    """The fields every method reports (see the subclasses' docstrings), repr and to_dict."""

    beta: float
    reliability: float
    failure_probability: float
    design_point: np.ndarray | None
    importance_factors: np.ndarray | None
    evaluations: int
    iterations: int
    converged: bool
    message: str
    method: str

    @property
    def success(self) -> bool:
        """Alias of ``converged`` (scipy.optimize naming)."""
        return bool(self.converged)  # type: ignore[attr-defined]

    def __repr__(self) -> str:
        names = [f.name for f in fields(self)]  # type: ignore[arg-type]
        width = max(len(n) for n in names)
        lines = [f"{type(self).__name__}("]
        for n in names:
            lines.append(f"  {n.rjust(width)}: {_short(getattr(self, n))}")
        lines.append(")")
        return "\n".join(lines)

    def to_dict(self, history: bool = True) -> dict[str, Any]:
        """All fields as plain Python types (lists, floats, ints, str, None).

        ``history`` is a list of ``{"u": [...], "g": value}``; pass ``history=False`` to
        leave it out (it is then an empty list).
        """
        out: dict[str, Any] = {}
        for f in fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            if f.name == "history":
                v = [{"u": u, "g": gv} for (u, gv) in v] if history else []
            out[f.name] = to_jsonable(v)
        out["success"] = bool(self.converged)  # type: ignore[attr-defined]
        return out


@dataclass(repr=False)
class FormResult(_ResultMixin):
    """Outcome of :func:`flexrbo_ros.reliability.form`.

    Attributes
    ----------
    beta
        Signed reliability index ``sign(g(0)) * |u*|`` (Eq. 27); ``0`` when ``g(0) == 0``;
        ``nan`` if ``g(0)`` was never obtained (budget too small, non-finite mean point).
        If ``converged`` is False it is the value at the last iterate, for information
        (so ``0``, i.e. ``R = 0.5``, when the budget ran out before the first step).
    reliability, failure_probability
        ``Phi(beta)`` and ``Phi(-beta)`` (Eq. 26).
    design_point
        ``u*`` in standard-normal space (last iterate if not converged; ``None`` if no
        iterate was evaluated). ``u* ~ beta * importance_factors``, to within the
        angle that ``stationarity_tol`` allows (``1 - cos <= 3e-3``, about 4.4 degrees,
        for the manipulator).
    importance_factors
        ``alpha = -grad g(u*) / |grad g(u*)|``: signed direction cosines with
        ``sum(alpha**2) == 1``; ``alpha_i**2`` is the share of variable ``i`` in the
        variance of the linearised limit state, and ``alpha_i > 0`` means that increasing
        ``u_i`` drives towards failure.
    evaluations
        Number of limit-state points evaluated (rows of every call: gradient stencils,
        line-search trials, the mean point, all multistart starts).
    calls
        Number of calls of ``g`` (batched evaluations) this problem took part in.
    iterations
        Number of FORM iterations = gradient evaluations (summed over multistart starts).
    converged, status, message
        ``status`` is a :class:`~flexrbo_ros.reliability.status.FormStatus` (an int):
        0 converged, 1 max_iterations reached, 2 evaluation budget exhausted, 3 non-finite
        limit-state value, 4 line search failed, 5 zero gradient, 6 stalled on the limit
        state without stationarity (kink or noise in g; see ``message``), 7 design point
        beyond ``beta_max``.
    method
        ``"hlrf"`` or ``"ihlrf"``.
    g0, limit_state_value
        ``g(0)`` (sets the sign of beta and the tolerance scale) and ``g(u*)``.
    starts, starts_converged
        Number of starting points run (1 + multistart) and how many of them converged.
    history
        ``(u, g(u))`` at every iterate of the returned start, in order.
    design, variable_names, physical_names, design_point_physical
        Set by :func:`flexrbo_ros.reliability.design_reliability` (else ``None``): the
        manipulator design ``x_d = [I_m1, h, b]``, the names of the standard-normal
        variables, and the design point in physical units with its names.
    """

    status: FormStatus = FormStatus.CONVERGED
    calls: int = 0
    g0: float = float("nan")
    limit_state_value: float = float("nan")
    starts: int = 1
    starts_converged: int = 0
    history: list[tuple[np.ndarray, float]] = field(default_factory=list)
    design: np.ndarray | None = None
    variable_names: list[str] | None = None
    physical_names: list[str] | None = None
    design_point_physical: np.ndarray | None = None


@dataclass(repr=False)
class SamplingResult(_ResultMixin):
    """Outcome of :func:`monte_carlo` and :func:`importance_sampling`.

    Attributes
    ----------
    beta
        Generalised reliability index ``Phi^-1(reliability)`` (``+inf`` with no failure).
    reliability, failure_probability
        Estimates ``1 - P_f`` and ``P_f``.
    std_error
        Standard error of the ``P_f`` estimate (see the method for the formula).
    ci95, reliability_ci95
        95 % intervals ``(low, high)`` for ``P_f`` and for the reliability
        (``reliability_ci95 = (1 - ci95[1], 1 - ci95[0])``, except for importance sampling
        of the safe domain, where the reliability and its interval are the direct estimate
        and ``P_f = 1 - reliability``).
    ci_method
        How ``ci95`` was computed: ``"wilson"`` (score interval) or ``"normal"``.
    coefficient_of_variation, max_cov
        ``std_error`` relative to the estimated probability (Monte Carlo: the rarer of
        ``P_f`` and ``R``; importance sampling: the one it estimates); ``inf`` when no
        sample fell in the rarer domain. ``max_cov`` is the largest a converged estimate
        may have (default 0.1).
    design_point
        The sample nearest the origin on the far side of the limit state (the failed
        sample with the smallest ``|u|``; the safe one if the sample nearest the origin
        fails), or ``None`` if there is none: an estimate of FORM's ``u*`` whose norm is
        an upper bound on ``|beta|``.
    importance_factors
        ``None``: sampling does not estimate them (use FORM). From
        :func:`~flexrbo_ros.reliability.design_reliability` with ``method="is"`` and a
        converged FORM centre, FORM's design point and importance factors replace the
        nearest sample and ``None``.
    samples, failures, evaluations
        Number of samples, of failed samples, of limit-state points (= samples).
    iterations
        Number of calls of ``g`` (batches).
    converged, status, message
        ``status`` is a :class:`~flexrbo_ros.reliability.status.SamplingStatus` (an int).
        ``converged`` is False (``status`` 3) if ``g`` returned non-finite values; those
        samples are counted as failures (conservative) and the count is in ``message``.
        Importance sampling is also not converged (``status`` 4) when no sample fell in
        the domain it estimates (its ``ci95`` is then NaN: no information), or, from
        :func:`~flexrbo_ros.reliability.design_reliability`, when the FORM run that
        placed its centre did not converge. Any estimate whose
        ``coefficient_of_variation`` exceeds ``max_cov`` is not converged (``status``
        5): too few samples for the probability, e.g. no failure in 15,000 samples; so is
        importance sampling with fewer than 30 samples in the estimated domain.
    method
        ``"mcs"`` (plain random), ``"lhs"`` or ``"is"``.
    seed
        The seed passed in (``None`` if it was not an int).
    design, variable_names, physical_names, design_point_physical
        Set by :func:`flexrbo_ros.reliability.design_reliability` (else ``None``): the
        manipulator design ``x_d = [I_m1, h, b]``, the names of the standard-normal
        variables, and the design point in physical units with its names.
    """

    std_error: float
    ci95: tuple[float, float]
    reliability_ci95: tuple[float, float]
    samples: int
    failures: int = 0
    ci_method: str = "wilson"
    coefficient_of_variation: float = float("nan")
    max_cov: float = 0.1
    status: SamplingStatus = SamplingStatus.CONVERGED
    seed: int | None = None
    history: list[tuple[np.ndarray, float]] = field(default_factory=list)
    design: np.ndarray | None = None
    variable_names: list[str] | None = None
    physical_names: list[str] | None = None
    design_point_physical: np.ndarray | None = None
