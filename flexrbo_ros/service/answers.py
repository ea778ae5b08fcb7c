"""Answers: library results as message fields, and message fields as the JSON records of
the in-process commands.

Results become dicts keyed by the message field names (nested dicts for nested
messages), so that a node only copies them into messages and the same dicts can be
checked against the in-process library without rclpy. The reverse direction (message
fields -> the JSON of ``flexrbo reliability``/``evaluate``) serves ``flexrbo call`` and
the client library. No rclpy.
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from flexrbo_ros.jsonable import to_jsonable
from flexrbo_ros.model.objectives import operational_constraints
from flexrbo_ros.model.parameters import DESIGN_NAMES, within_bounds
from flexrbo_ros.reliability.limit_state import METHODS

from .declarations import QUANTITIES

NAN = float("nan")
#: quantities of :class:`flexrbo_ros.model.objectives.Objectives` copied to the message
OBJECTIVE_FIELDS = QUANTITIES + ("h1", "h2")


def design_fields(x: Iterable[float]) -> dict[str, float]:
    """Design message fields of ``[I_m1, h, b]``."""
    return {name: float(v) for name, v in zip(DESIGN_NAMES, x)}


def design_of(fields: Mapping[str, float]) -> list[float]:
    return [float(fields[name]) for name in DESIGN_NAMES]


def _nan_if_none(v: Any) -> float:
    return NAN if v is None else float(v)


# ----------------------------------------------------------------------------- reliability
def reliability_fields(result: Any, method: str, elapsed_s: float) -> dict[str, Any]:
    """EvaluateReliability.Response fields of one library result (success answer)."""
    pf = float(result.failure_probability)
    dp = result.design_point
    phys = getattr(result, "design_point_physical", None)
    names = getattr(result, "physical_names", None)
    ci = getattr(result, "ci95", None)
    return {
        "success": True,
        "message": str(result.message),
        "reliability": float(result.reliability),
        "beta": float(result.beta),
        "failure_probability": pf,
        "model_evaluations": int(result.evaluations),
        "converged": bool(result.converged),
        "design_point_standard": [] if dp is None else [float(v) for v in np.ravel(dp)],
        "design_point_physical": [] if phys is None else [float(v) for v in np.ravel(phys)],
        "design_point_names": [] if (names is None or dp is None) else [str(n) for n in names],
        "std_error": float(getattr(result, "std_error", 0.0) or 0.0),
        "coefficient_of_variation": float(getattr(result, "coefficient_of_variation", NAN)),
        "ci95": [pf, pf] if ci is None else [float(ci[0]), float(ci[1])],
        "elapsed_s": float(elapsed_s),
        "method": method,
    }


def refusal_reliability_fields(message: str, method: str = "") -> dict[str, Any]:
    """EvaluateReliability.Response fields of a refused or failed request (``method`` is
    echoed only if it is a known one)."""
    return {"success": False, "message": message, "reliability": NAN, "beta": NAN,
            "failure_probability": NAN, "model_evaluations": 0, "converged": False,
            "design_point_standard": [], "design_point_physical": [], "design_point_names": [],
            "std_error": NAN, "coefficient_of_variation": NAN, "ci95": [NAN, NAN], "elapsed_s": 0.0,
            "method": method if method in METHODS else ""}


def reliability_record(fields: Mapping[str, Any], design: Sequence[float] | None = None) -> dict[str, Any]:
    """EvaluateReliability.Response fields -> the JSON of ``flexrbo reliability --json``.

    The keys and values are those of the in-process command, except the ones the
    service does not carry (``status``, ``importance_factors``, ``iterations``, ``samples``,
    ``variable_names``), which are left out."""
    names = list(fields["design_point_names"])
    phys = [float(v) for v in fields["design_point_physical"]]
    std = [float(v) for v in fields["design_point_standard"]]
    sampling = fields["method"] != "form"
    ci = to_jsonable([float(v) for v in fields["ci95"]])
    out: dict[str, Any] = {"method": fields["method"]}
    if design is not None:
        out["design"] = [float(v) for v in design]
    out.update(to_jsonable({
        "reliability": fields["reliability"],
        "beta": fields["beta"],
        "failure_probability": fields["failure_probability"],
        "model_evaluations": int(fields["model_evaluations"]),
        "converged": bool(fields["converged"]),
        "message": fields["message"],
        "design_point": std or None,
        "design_point_physical": dict(zip(names, phys)) if std and phys else None,
        "std_error": fields["std_error"] if sampling else None,
        "coefficient_of_variation": fields["coefficient_of_variation"] if sampling else None,
        "ci95": ci if sampling else None,
        "reliability_ci95": ([None if v is None else 1.0 - v for v in ci[::-1]]) if sampling else None,
        "elapsed_s": float(fields["elapsed_s"]),
    }))
    return out


# ----------------------------------------------------------------------------- objectives
def objectives_fields(obj: Any, k: int, reliability: Any | None = None) -> dict[str, Any]:
    """Objectives message fields of design ``k`` of a library ``Objectives`` batch, with
    its reliability result if one was computed (else reliability and beta are NaN)."""
    values: dict[str, Any] = {name: getattr(obj, name)[k: k + 1] for name in OBJECTIVE_FIELDS}
    if reliability is not None:
        values["reliability"] = [float(reliability.reliability)]
        values["beta"] = [float(reliability.beta)]
        values["reliability_evaluations"] = [int(reliability.evaluations)]
        values["reliability_converged"] = [float(bool(reliability.converged))]
    return values_fields(obj.designs[k: k + 1], values, None, 0, feasible=bool(obj.feasible[k]),
                         within=bool(obj.within_bounds[k]))


def _constraint_fields(values: Mapping[str, Any], limits: Any, k: int) -> tuple[float, float]:
    """h1, h2 of design ``k``: given, or from y_t and omega_1 with ``limits``, else NaN."""
    if "h1" in values and "h2" in values:
        return float(values["h1"][k]), float(values["h2"][k])
    h = [NAN, NAN]
    if limits is not None:
        y_t = values["static_tip_deflection"][k] if "static_tip_deflection" in values else NAN
        w1 = values["omega1"][k] if "omega1" in values else NAN
        h = [float(v) for v in operational_constraints(y_t, w1, limits)]
    return h[0], h[1]


def values_fields(designs: np.ndarray, values: Mapping[str, Any], limits: Any, k: int, *,
                  feasible: bool | None = None, within: bool | None = None) -> dict[str, Any]:
    """Objectives message fields of design ``k`` from ``{quantity: (K,) values}`` (the
    evaluator format; ``reliability``, ``beta``, ``reliability_evaluations`` optional).
    Quantities absent are NaN; ``h1``/``h2`` come from ``values`` or are derived from
    ``static_tip_deflection``/``omega1`` with ``limits`` (a Limits), else NaN."""
    out: dict[str, Any] = {"design": design_fields(designs[k])}
    for name in QUANTITIES:
        out[name] = float(values[name][k]) if name in values else NAN
    out["h1"], out["h2"] = _constraint_fields(values, limits, k)
    out["feasible"] = bool(out["h1"] <= 0 and out["h2"] <= 0) if feasible is None else bool(feasible)
    out["within_bounds"] = bool(within_bounds(np.asarray(designs[k], float)[None])[0]) if within is None else bool(within)
    for name in ("reliability", "beta"):
        out[name] = float(values[name][k]) if name in values else NAN
    ev = values.get("reliability_evaluations")
    out["model_evaluations"] = int(ev[k]) if ev is not None and math.isfinite(float(ev[k])) else 0
    conv = values.get("reliability_converged")
    out["reliability_converged"] = bool(conv is not None and float(conv[k]) == 1.0)
    return out


def quantities_of(objectives: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    """Objectives fields of K designs -> ``{quantity: (K,) array}`` (the evaluator format
    of :mod:`flexrbo_ros.optimisation`), plus ``designs`` (K, 3)."""
    out: dict[str, np.ndarray] = {}
    for name in OBJECTIVE_FIELDS + ("reliability", "beta", "model_evaluations"):
        out[name] = np.array([float(o[name]) for o in objectives], dtype=float)
    # NaN where the reliability was not computed (the message's bool is then false)
    out["reliability_converged"] = np.array([float(bool(o["reliability_converged"])) for o in objectives])
    out["reliability_converged"][np.isnan(out["reliability"])] = np.nan
    out["feasible"] = np.array([bool(o["feasible"]) for o in objectives])
    out["within_bounds"] = np.array([bool(o["within_bounds"]) for o in objectives])
    out["designs"] = np.array([design_of(o["design"]) for o in objectives], dtype=float).reshape(-1, 3)
    return out


def objectives_record(fields: Mapping[str, Any], with_reliability: bool = False) -> dict[str, Any]:
    """Objectives message fields -> the record of ``Objectives.records()`` (the JSON of
    ``flexrbo evaluate``), with ``reliability``/``beta``/``model_evaluations`` added when
    they were computed, or always with ``with_reliability`` (None where not finite, e.g.
    a design whose reliability was skipped)."""
    out: dict[str, Any] = {"design": design_of(fields["design"])}
    for name in QUANTITIES:
        out[name] = float(fields[name])
    h1, h2 = float(fields["h1"]), float(fields["h2"])
    # the message's bool cannot say "not computed": None when a constraint was not
    out["feasible"] = bool(fields["feasible"]) if math.isfinite(h1) and math.isfinite(h2) else None
    out["within_bounds"] = bool(fields["within_bounds"])
    out["constraints"] = {"h1": h1, "h2": h2}
    rel = float(fields["reliability"])
    if math.isfinite(rel) or with_reliability:
        out["reliability"] = to_jsonable(rel)
        out["beta"] = to_jsonable(float(fields["beta"]))
        out["model_evaluations"] = int(fields["model_evaluations"])
        out["reliability_converged"] = bool(fields["reliability_converged"]) if math.isfinite(rel) else None
    return out


def solution_fields(solution: Mapping[str, Any]) -> dict[str, Any]:
    """Objectives message fields of one solution of the optimisation result JSON."""
    x = [float(v) for v in solution["design"]]
    cons = solution.get("constraints", {})
    out: dict[str, Any] = {"design": design_fields(x)}
    for name in QUANTITIES + ("reliability", "beta"):
        out[name] = _nan_if_none(solution.get(name))
    out["h1"] = _nan_if_none(cons.get("h1"))
    out["h2"] = _nan_if_none(cons.get("h2"))
    out["feasible"] = bool(solution.get("feasible", False))
    out["within_bounds"] = bool(within_bounds(np.asarray(x)[None])[0])
    out["model_evaluations"] = 0
    out["reliability_converged"] = bool(solution.get("reliability_converged") or False)
    return out
