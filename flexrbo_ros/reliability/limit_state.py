"""The manipulator's limit state and the reliability of K designs at once (paper Sect. 3).

``G(x_d, u) = delta_u - delta(x_d, u)`` [m] (decision D8): ``delta`` is the peak tip
vibration of :func:`flexrbo_ros.model.dynamics.tip_vibration`, ``delta_u =
params.limits.vibration``; ``G >= 0`` is safe and ``R_f = P(G >= 0)``. ``u`` is the
standard-normal vector of the uncertainty model (D9 ``lumped``: ``[u_E, u_rho, u_mp]``;
D10 ``field``: the KL coefficients of ``E(x)`` and ``rho(x)`` and ``u_mp``).

:func:`design_reliability` evaluates K designs with one method. Their limit states are
one function ``g_batch(u, k_index)``: every call of the generic engine (all the
finite-difference and line-search points of all still-active FORM problems, or the
stacked samples of all K designs) is ONE call of the model, which vectorises over rows
and chunks internally. That is what makes a population of 45 designs cheap to assess.

Defaults for FORM on this limit state (:data:`FORM_DEFAULTS`) differ from the generic
ones because ``delta`` is a maximum over time found by a peak search: accurate to about
``1e-7`` relative rather than to round-off, and with kinks where the accelerating and
braking peaks swap. Central differences with a step of 0.1, a limit-state tolerance of
``5e-4 delta_u``, ``stationarity_tol = 3e-3``, ``step_tol = 1e-3``, ``beta_max = 7``,
speculative rounds and the projection step; docs/reliability.md gives each choice with
what was measured.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from flexrbo_ros.model.dynamics import BLOCK_OPTIONS, FIDELITIES, MeanSystem, check_model_options, tip_vibration
from flexrbo_ros.reliability.methods import DEFAULT_SAMPLES, METHODS, SAMPLING_METHODS
from flexrbo_ros.model.parameters import ManipulatorParameters, check_choice, validate_designs
from flexrbo_ros.model.uncertainty import UNCERTAINTY_MODES, UncertaintyModel
from flexrbo_ros.reliability.form import FORM_METHODS, FORM_OPTIONS, check_options, form_batch
from flexrbo_ros.reliability.form_lanes import stencil_points
from flexrbo_ros.reliability.result import FormResult, SamplingResult
from flexrbo_ros.reliability.sampling import DEFAULT_MAX_COV, importance_sampling_batch, monte_carlo_batch
from flexrbo_ros.reliability.status import SamplingStatus, sampling_message, sampling_phrase

__all__ = ["ManipulatorLimitState", "design_reliability", "beta_tolerance", "METHODS", "SAMPLING_METHODS",
           "FORM_DEFAULTS"]

#: FORM options used for the manipulator unless overridden (see the module docstring);
#: :attr:`ManipulatorLimitState.form_options` adds ``g_scale = delta_u``, the complete set
#: to pass to :func:`~flexrbo_ros.reliability.form` for ``ls.for_design(k)``.
FORM_DEFAULTS: dict[str, Any] = {
    "fd_scheme": "central", "fd_step": 0.1, "tol": 5e-4, "stationarity_tol": 3e-3,
    "step_tol": 1e-3, "beta_max": 7.0, "speculative": True, "projection": True,
}

Result = FormResult | SamplingResult


class ManipulatorLimitState:
    """``G(x_d, u) = delta_u - delta(x_d, u)`` [m] for K designs, in standard-normal space.

    Parameters
    ----------
    designs
        ``(K, 3)`` (or ``(3,)``) designs ``x_d = [I_m1, h, b]``; validated (finite, > 0).
    params
        Model parameters (default :class:`ManipulatorParameters()`).
    uncertainty
        ``"lumped"`` (D9, ``dim = 3``) or ``"field"`` (D10, KL fields).
    fidelity
        ``"linear"`` (exact modal response) or ``"nonlinear"`` (Eq. 9 integrated).
    model_options
        Passed to :func:`tip_vibration` (peak search or integrator settings).
    mean
        The designs' :class:`~flexrbo_ros.model.dynamics.MeanSystem` (built already for
        the Table 1 quantities): with the linear model and the lumped inputs, rows at
        ``u = 0`` take ``delta`` from it (the same bits) instead of building their system
        again; otherwise it is not used.

    Calling ``ls(u, k_index)`` with ``u`` ``(N, dim)`` and ``k_index`` ``(N,)`` returns
    the ``(N,)`` values of ``G`` for row n of ``u`` at design ``k_index[n]`` in ONE model
    call (``k_index`` may be omitted when K = 1). ``evaluations``, ``calls`` and
    ``model_seconds`` count the model runs (rows), the model calls and the wall time
    spent in the model through this object.
    """

    def __init__(self, designs, params: ManipulatorParameters | None = None, *,
                 uncertainty: str = "lumped", fidelity: str = "linear",
                 model_options: Mapping[str, Any] | None = None, mean: MeanSystem | None = None):
        check_choice("uncertainty", uncertainty, UNCERTAINTY_MODES, error=ValueError)
        check_choice("fidelity", fidelity, FIDELITIES, error=ValueError)
        self.params = params if params is not None else ManipulatorParameters()
        if not isinstance(self.params, ManipulatorParameters):
            raise TypeError("params must be a ManipulatorParameters")
        self.designs = validate_designs(designs, self.params)
        self.uncertainty = uncertainty
        self.fidelity = fidelity
        self.model_options = dict(model_options or {})
        check_model_options(fidelity, self.model_options)
        self.model = UncertaintyModel(self.params, uncertainty)
        shared = mean is not None and fidelity == "linear" and uncertainty == "lumped"  # see MeanSystem
        self.mean = MeanSystem.of(self.designs, self.params, mean) if shared else None
        self.limit = float(self.params.limits.vibration)
        self.evaluations = 0
        self.calls = 0
        self.model_seconds = 0.0

    @property
    def K(self) -> int:
        """Number of designs."""
        return int(self.designs.shape[0])

    @property
    def dim(self) -> int:
        """Number of standard-normal variables."""
        return int(self.model.dim)

    @property
    def names(self) -> list[str]:
        """Names of the standard-normal variables (the uncertain inputs)."""
        return list(self.model.names)

    def delta(self, u, k_index=None) -> np.ndarray:
        """The vibration measure ``delta`` [m] of the rows (one model call)."""
        u = np.asarray(u, dtype=float)
        if u.ndim != 2 or u.shape[1] != self.dim:
            raise ValueError(f"u must have shape (N, {self.dim}), got {u.shape}")
        if k_index is None:
            if self.K != 1:
                raise ValueError(f"k_index is required with K={self.K} designs")
            k_index = np.zeros(len(u), dtype=int)
        k_index = np.asarray(k_index)
        if k_index.dtype.kind not in "iu" and k_index.size:  # an empty list is float64 to numpy
            raise ValueError(f"k_index must hold integer design indices, got dtype {k_index.dtype}")
        k_index = k_index.astype(int, copy=False).reshape(-1)
        if k_index.shape != (len(u),):
            raise ValueError(f"k_index must have {len(u)} entries, got {k_index.size}")
        if len(u) == 0:
            return np.empty(0)
        if k_index.min() < 0 or k_index.max() >= self.K:
            raise ValueError(f"k_index out of range for K={self.K} designs")
        self.calls += 1
        self.evaluations += len(u)
        t = time.perf_counter()
        try:
            return self._model(u, k_index)
        finally:
            self.model_seconds += time.perf_counter() - t

    def _model(self, u: np.ndarray, k_index: np.ndarray) -> np.ndarray:
        """delta of the rows: those at ``u = 0`` from the shared mean system, if any."""
        at_mean = np.zeros(len(u), bool) if self.mean is None else ~u.any(axis=1)
        out = np.empty(len(u))
        if at_mean.any():
            search = {k: v for k, v in self.model_options.items() if k not in BLOCK_OPTIONS}
            out[at_mean] = self.mean.take(k_index[at_mean]).vibration(**search)
        rest = ~at_mean
        if rest.any():
            out[rest] = tip_vibration(self.designs[k_index[rest]], self.params, u[rest], uncertainty=self.uncertainty,
                                      fidelity=self.fidelity, **self.model_options)
        return out

    def __call__(self, u, k_index=None) -> np.ndarray:
        return self.limit - self.delta(u, k_index)

    @property
    def form_options(self) -> dict[str, Any]:
        """The FORM options :func:`design_reliability` uses: :data:`FORM_DEFAULTS` and
        ``g_scale = delta_u`` (``G(0)`` is close to zero near 50 % reliability), so that
        ``form(ls.for_design(k), ls.dim, **ls.form_options)`` gives its result."""
        return {**FORM_DEFAULTS, "g_scale": self.limit}

    def for_design(self, k: int):
        """``g(u)`` of design k alone (the single-problem signature of the engine)."""
        if not 0 <= int(k) < self.K:
            raise ValueError(f"design index {k} out of range for K={self.K}")
        return lambda u: self(u, np.full(len(np.atleast_2d(u)), int(k), dtype=int))

    def physical(self, u) -> tuple[list[str], np.ndarray]:
        """Physical values of standard-normal points (see :meth:`UncertaintyModel.physical`)."""
        return self.model.physical(np.atleast_2d(np.asarray(u, dtype=float)))


def _annotate(results: list[Result], ls: ManipulatorLimitState) -> list[Result]:
    for k, r in enumerate(results):
        r.design = ls.designs[k].copy()
        r.variable_names = ls.names
        if r.design_point is not None:
            names, values = ls.physical(r.design_point)
            r.physical_names, r.design_point_physical = list(names), values[0].copy()
    return results


def design_reliability(
    designs,
    params: ManipulatorParameters | None = None,
    *,
    method: str = "form",
    samples: int | None = None,
    seed=0,
    fidelity: str = "linear",
    uncertainty: str = "lumped",
    batch_size: int | None = None,
    max_cov: float = DEFAULT_MAX_COV,
    model_options: Mapping[str, Any] | None = None,
    limit_state: ManipulatorLimitState | None = None,
    mean: MeanSystem | None = None,
    **form_options,
) -> list[Result]:
    """Reliability ``R_f = P(G >= 0)`` of K designs (paper Eqs. 26-27, D8), batched.

    Parameters
    ----------
    designs
        ``(K, 3)`` designs ``[I_m1, h, b]`` (a single ``(3,)`` design gives a list of one).
    method
        ``"form"`` (improved HL-RF; all K problems advance together, one model call per
        round), ``"lhs"`` (the paper's MCS: Latin hypercube), ``"mcs"`` (plain random
        sampling) or ``"is"`` (FORM, then importance sampling around each design point,
        whose result keeps FORM's design point and importance factors when FORM converged;
        a design whose mean point fails estimates its safe probability instead).
    samples
        Samples per design of the sampling methods (default 15,000 for ``mcs``/``lhs``,
        2,000 for ``is``). Not allowed with ``form``.
    seed
        Seed of every random draw (default 0). One seed gives every design the same
        samples (common random numbers); a sequence gives one seed per design.
    fidelity, uncertainty, model_options
        Model settings (see :class:`ManipulatorLimitState`).
    batch_size
        Maximum model rows per call for the sampling methods (default ``2**18``).
    max_cov
        Sampling methods: the largest coefficient of variation of a converged estimate
        (default 0.1; see :func:`~flexrbo_ros.reliability.monte_carlo`).
    limit_state
        Use this limit-state object (e.g. to read its model-run counters) instead of
        building one from ``designs`` and the model settings.
    mean
        The designs' mean-point system, shared with the Table 1 quantities (see
        :class:`ManipulatorLimitState`); it changes no value.
    form_options
        Options of :func:`flexrbo_ros.reliability.form` (``max_evaluations``, ``tol``,
        ``fd_step``, ``method="hlrf"`` via ``form_method``, ``multistart``, ...);
        :data:`FORM_DEFAULTS` otherwise.

    Returns
    -------
    list of FormResult or SamplingResult, one per design, with ``design``,
    ``variable_names`` and the design point in physical units
    (``physical_names``, ``design_point_physical``). ``evaluations`` counts the model
    runs of that design (for ``is``: FORM's plus the samples; ``iterations`` is then
    FORM's).
    """
    check_choice("method", method, METHODS, error=ValueError)
    ls = limit_state if limit_state is not None else ManipulatorLimitState(
        designs, params, uncertainty=uncertainty, fidelity=fidelity, model_options=model_options, mean=mean)
    if method == "form" and samples is not None:
        raise ValueError("samples is only used by the sampling methods (mcs, lhs, is), not by form")
    if method != "form":
        samples = DEFAULT_SAMPLES[method] if samples is None else samples
        if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
            raise ValueError(f"samples must be an integer >= 2, got {samples!r}")
    if method in ("mcs", "lhs"):
        if form_options:
            names = sorted(form_options)
            known = [n for n in names if n in FORM_OPTIONS or n == "form_method"]
            raise ValueError(f"design_reliability: method {method!r} takes no option {', '.join(names)}"
                             + (f" ({', '.join(known)}: FORM, for methods form and is)" if known else ""))
        sampling = "lhs" if method == "lhs" else "random"
        res = monte_carlo_batch(ls, ls.K, ls.dim, int(samples), seed=seed, sampling=sampling,
                                batch_size=batch_size, max_cov=max_cov)
        return _annotate(res, ls)

    if "method" in form_options:  # cannot happen through the keyword, only through **{"method": ...}
        raise ValueError("the FORM variant is given as form_method ('ihlrf' or 'hlrf')")
    check_options({("method" if k == "form_method" else k): v for k, v in form_options.items()},
                  "design_reliability", renamed={"method": "form_method"})
    if form_options.get("form_method", "ihlrf") not in FORM_METHODS:
        raise ValueError(f"form_method must be 'ihlrf' or 'hlrf', not {form_options['form_method']!r}")
    opts = ls.form_options
    if "form_method" in form_options:
        form_options["method"] = form_options.pop("form_method")
    opts.update(form_options)
    opts.setdefault("seed", seed)
    fres = form_batch(ls, ls.K, ls.dim, **opts)
    if method == "form":
        return _annotate(fres, ls)

    centers = np.zeros((ls.K, ls.dim))
    targets = []
    for k, r in enumerate(fres):
        if r.design_point is not None and np.all(np.isfinite(r.design_point)):
            centers[k] = r.design_point
        targets.append("safe" if (np.isfinite(r.g0) and r.g0 < 0) else "failure")
    res = importance_sampling_batch(ls, ls.K, ls.dim, centers, int(samples), seed=seed,
                                    batch_size=batch_size, target=targets, max_cov=max_cov)
    for r, f in zip(res, fres):
        r.evaluations += f.evaluations
        r.iterations = f.iterations
        if f.converged:  # FORM's design point and importance factors, not the nearest sample
            r.design_point = f.design_point.copy()
            r.importance_factors = None if f.importance_factors is None else f.importance_factors.copy()
        if not f.converged:  # a centre that is not the design point: the variance is anyone's guess
            r.converged, r.status = False, SamplingStatus.NOT_INFORMATIVE
            r.message = sampling_message(r.status, estimate=r.message,
                                         reason=sampling_phrase("unconverged centre", form=f.message))
        r.message = sampling_phrase("form centre", evaluations=f.evaluations, beta=f.beta, message=r.message)
    return _annotate(res, ls)


def beta_tolerance(ls: ManipulatorLimitState, results: list[FormResult], step: float = 1e-3, *,
                   tol: float | None = None, stationarity_tol: float | None = None) -> np.ndarray:
    """FORM's own tolerance on ``beta`` of converged results for the designs of ``ls``,
    (K,) (NaN where not converged): its stopping tests (``|G(u*)| <= tol delta_u`` and
    ``1 - |alpha.u*| / |u*| <= stationarity_tol``; default those of ``ls.form_options``,
    the ones the results were computed with unless they were given others) leave ``|u*|``
    within ``|u*| stationarity_tol + tol delta_u / |grad G(u*)|`` of the distance of the
    linearised limit state from the origin (paper Eq. 27). The gradient is a central
    difference of relative step ``step`` (``2 dim`` model runs per design)."""
    opts = ls.form_options
    tol = opts["tol"] if tol is None else tol
    stationarity_tol = opts["stationarity_tol"] if stationarity_tol is None else stationarity_tol
    ok = np.array([r.converged and r.design_point is not None for r in results])
    out = np.full(len(results), np.nan)
    if not ok.any():
        return out
    k = np.flatnonzero(ok)
    U = np.array([results[i].design_point for i in k])
    h = step * np.maximum(1.0, np.abs(U))  # (n, dim)
    g = ls(stencil_points(U, h).reshape(-1, ls.dim), np.repeat(k, 2 * ls.dim)).reshape(len(k), 2, ls.dim)
    grad = (g[:, 0] - g[:, 1]) / (2 * h)
    out[k] = np.linalg.norm(U, axis=1) * stationarity_tol + tol * ls.limit / np.linalg.norm(grad, axis=1)
    return out
    k = np.flatnonzero(ok)
    U = np.array([results[i].design_point for i in k])
    h = step * np.maximum(1.0, np.abs(U))  # (n, dim)
    E = np.eye(ls.dim)
    pts = np.concatenate([U[:, None] + E * h[:, None], U[:, None] - E * h[:, None]], axis=1)
    g = ls(pts.reshape(-1, ls.dim), np.repeat(k, 2 * ls.dim)).reshape(len(k), 2, ls.dim)
    grad = (g[:, 0] - g[:, 1]) / (2 * h)
    out[k] = (np.linalg.norm(U, axis=1) * FORM_DEFAULTS["stationarity_tol"]
              + FORM_DEFAULTS["tol"] * ls.limit / np.linalg.norm(grad, axis=1))
    return out
