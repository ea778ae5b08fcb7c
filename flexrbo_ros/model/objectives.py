"""The paper's objectives and constraints (Table 1), batched over designs.

- f1 ``actuator_power`` ``Pot = max_t tau(t) phi_dot(t)`` [W] on the nominal model (D7),
  with the feed-forward torque, or (``manoeuvre.drive = "prescribed"``) the torque of the
  prescribed motion from Eq. 9 (:func:`.dynamics.hub_torque`).
- f2 ``mass`` ``m = rho L b h + 2 I_m1 / r_m1^2 + m_p1`` [kg] (D2).
- f3 ``sigma_omega1`` standard deviation of omega_1 [rad/s] over the uncertain inputs:
  sample-based from ``n_s`` Latin-hypercube samples (the paper uses n_s = 100), or a
  first-order estimate ``|d omega_1 / d u|`` at the mean (``sigma_method="first-order"``).
- f5 ``static_tip_deflection`` ``y_t = f_t L^3 / (3 E I)`` [m] (D3).
- f6 ``omega1`` first non-zero natural frequency [rad/s] with a free hub (D4; the option
  ``hub.frequencies = "clamped"`` takes the cantilever's, for f3, f6 and h2); ``omega2``.
- h1 ``= y_t - y^(u)`` [m], h2 ``= omega^(l) - omega_1`` [rad/s]: feasible when <= 0.
- g1 ``residual_vibration`` ``delta`` [m] at the mean inputs (D8).

The same ``n_s`` samples (one seed) are used for every design: common random numbers,
so ``sigma_omega1`` is a smooth function of the design for the optimiser.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .dynamics import MeanSystem, build_system, hub_torque
from .modal import modes
from .parameters import ManipulatorParameters, ParameterError, check_choice, resolve_params, validate_designs, within_bounds
from .section import area, second_moment
from .uncertainty import UncertaintyModel, standard_normal_samples

SIGMA_METHODS = ("samples", "first-order")
POWER_POINTS = 401  #: time samples over the slew for the peak power


@dataclass(frozen=True)
class Objectives:
    """Table 1 quantities of K designs, (K,) arrays in SI units (see the module doc)."""

    designs: np.ndarray  #: (K, 3) [I_m1 kg m^2, h m, b m]
    mass: np.ndarray
    actuator_power: np.ndarray
    sigma_omega1: np.ndarray
    static_tip_deflection: np.ndarray
    omega1: np.ndarray
    omega2: np.ndarray
    residual_vibration: np.ndarray
    h1: np.ndarray
    h2: np.ndarray
    feasible: np.ndarray
    within_bounds: np.ndarray

    def record(self, k: int) -> dict:
        """Design k as a plain dict (JSON-ready), constraints under ``constraints``."""
        out = {"design": [float(v) for v in self.designs[k]]}
        for f in fields(self):
            if f.name in ("designs", "h1", "h2"):
                continue
            v = getattr(self, f.name)[k]
            out[f.name] = bool(v) if v.dtype == bool else float(v)
        out["constraints"] = {"h1": float(self.h1[k]), "h2": float(self.h2[k])}
        return out

    def records(self) -> list[dict]:
        return [self.record(k) for k in range(len(self.mass))]


def mass(designs, params: ManipulatorParameters | None = None) -> np.ndarray:
    """f2, D2: link + hub (solid cylinder of radius r_m1) + tip mass [kg], (K,)."""
    params = resolve_params(params)
    I_m, h, b = validate_designs(designs, params).T
    return (
        params.material.density * params.link.length * area(h, b)
        + 2.0 * I_m / params.hub.radius**2
        + params.tip.mass
    )


def static_tip_deflection(designs, params: ManipulatorParameters | None = None) -> np.ndarray:
    """f5, D3: cantilever tip deflection under f_t, ``f_t L^3 / (3 E I)`` [m], (K,)."""
    params = resolve_params(params)
    _, h, b = validate_designs(designs, params).T
    ei = params.material.youngs_modulus * second_moment(h, b, params.link.section)
    return params.limits.tip_force * params.link.length**3 / (3.0 * ei)


def natural_frequencies(designs, params: ManipulatorParameters | None = None, u=None, *, uncertainty="lumped",
                        hub=None, n=2):
    """The first ``n`` non-zero natural frequencies [rad/s], (N, n) (D4), with the hub
    ``hub`` ("free" or "clamped"; default ``params.hub.frequencies``).

    ``designs`` (K, 3) and ``u`` (N, dim) standard-normal inputs of ``uncertainty`` (None:
    the mean inputs) go row with row; one design (``(3,)`` or ``(1, 3)``) is broadcast
    against N rows of ``u``."""
    params = resolve_params(params)
    system = build_system(validate_designs(designs, params), params, u, uncertainty)
    md = modes(system.matrices, params.hub.frequencies if hub is None else hub)
    return md.omega_elastic[:, :n]


def actuator_power(designs, params: ManipulatorParameters | None = None, mean: MeanSystem | None = None) -> np.ndarray:
    """f1: ``max_t tau(t) phi_dot(t)`` [W] over the slew, nominal linear model, (K,); the
    torque is the applied one or, for a prescribed hub, the one its motion takes;
    ``mean``: the designs' mean-point system when it is built already."""
    mean = MeanSystem.of(designs, params, mean)
    t = np.linspace(0.0, mean.params.manoeuvre.duration, POWER_POINTS)
    return np.max(hub_torque(mean.system, mean.response, t) * mean.response.hub_rate(t), axis=1)


def _omega1_at(x: np.ndarray, params: ManipulatorParameters, u: np.ndarray, uncertainty: str) -> np.ndarray:
    """omega_1 [rad/s] of each of the K designs ``x`` at each row of ``u``, (K, len(u))."""
    w = natural_frequencies(np.repeat(x, len(u), axis=0), params, np.tile(u, (len(x), 1)), uncertainty=uncertainty, n=1)
    return w.reshape(len(x), len(u))


def sigma_omega1(designs, params: ManipulatorParameters | None = None, *, n_samples: int = 100, seed: int = 0,
                 uncertainty: str = "lumped", method: str = "samples") -> np.ndarray:
    """f3: standard deviation of omega_1 [rad/s] over x_u, (K,).

    ``samples``: sample standard deviation (ddof=1) over ``n_samples`` LHS points, the
    same points for every design. ``first-order``: ``|grad_u omega_1|`` at u = 0 by
    central differences (exact for a linear response, cheap)."""
    params = resolve_params(params)
    check_choice("sigma method", method, SIGMA_METHODS)
    x = validate_designs(designs, params)
    dim = UncertaintyModel(params, uncertainty).dim
    if method == "samples":
        if not isinstance(n_samples, (int, np.integer)) or n_samples < 2:
            raise ParameterError(f"n_s must be an integer >= 2, got {n_samples!r}")
        u = standard_normal_samples(int(n_samples), dim, seed)
        return _omega1_at(x, params, u, uncertainty).std(axis=1, ddof=1)
    step = 1e-3
    u = np.concatenate([step * np.eye(dim), -step * np.eye(dim)])
    w = _omega1_at(x, params, u, uncertainty).reshape(len(x), 2, dim)
    grad = (w[:, 0] - w[:, 1]) / (2 * step)
    return np.linalg.norm(grad, axis=1)


def operational_constraints(static_tip_deflection, omega1, limits) -> tuple[np.ndarray, np.ndarray]:
    """The operational constraints of Table 3 (``<= 0`` feasible): ``h1 = y_t - y^(u)``
    [m] (D3) and ``h2 = omega^(l) - omega_1`` [rad/s] (D4), with the bounds of
    ``limits`` (:class:`~flexrbo_ros.model.parameters.Limits`)."""
    y_t = np.asarray(static_tip_deflection, dtype=float)
    return y_t - limits.static_deflection, limits.min_frequency - np.asarray(omega1, dtype=float)


def evaluate(designs, params: ManipulatorParameters | None = None, *, sigma_samples: int = 100, seed: int = 0,
             uncertainty: str = "lumped", sigma_method: str = "samples", mean: MeanSystem | None = None) -> Objectives:
    """Every Table 1 quantity (but the reliability) of K designs in one batch.

    Parameters
    ----------
    designs
        ``(K, 3)`` (or ``(3,)``) designs ``[I_m1 kg m^2, h m, b m]``, validated.
    params
        Model parameters (default :class:`ManipulatorParameters()`).
    sigma_samples, seed
        The ``n_s`` Latin hypercube points of ``sigma_omega1`` (paper: 100) and their
        seed, the same points for every design (common random numbers).
    uncertainty
        ``"lumped"`` (D9) or ``"field"`` (D10): the inputs ``sigma_omega1`` varies.
    sigma_method
        ``"samples"`` (the paper's sample standard deviation) or ``"first-order"``
        (``|grad_u omega_1|`` at the mean, cheap).
    mean
        The designs' :class:`~flexrbo_ros.model.dynamics.MeanSystem`, to share with the
        reliability analysis (default: built here).

    Returns
    -------
    Objectives
        (K,) arrays in SI units: ``mass`` [kg], ``actuator_power`` [W] (peak of
        ``tau phi'``), ``sigma_omega1`` [rad/s], ``static_tip_deflection`` [m] (under
        ``limits.tip_force``), ``omega1``, ``omega2`` [rad/s] (hub ``params.hub.frequencies``),
        ``residual_vibration`` [m] (``delta`` at the mean inputs over the D8 window),
        the constraints ``h1 = y_t - limits.static_deflection`` [m] and ``h2 =
        limits.min_frequency - omega1`` [rad/s] (``<= 0`` feasible), ``feasible`` and
        ``within_bounds`` (Table 6).
    """
    params = resolve_params(params)
    x = validate_designs(designs, params)
    mean = MeanSystem.of(x, params, mean)
    w = mean.frequencies()
    y_t = static_tip_deflection(x, params)
    h1, h2 = operational_constraints(y_t, w[:, 0], params.limits)
    return Objectives(
        designs=x,
        mass=mass(x, params),
        actuator_power=actuator_power(x, params, mean),
        sigma_omega1=sigma_omega1(x, params, n_samples=sigma_samples, seed=seed, uncertainty=uncertainty, method=sigma_method),
        static_tip_deflection=y_t,
        omega1=w[:, 0].copy(),
        omega2=w[:, 1].copy(),
        residual_vibration=mean.vibration(),
        h1=h1,
        h2=h2,
        feasible=(h1 <= 0) & (h2 <= 0),
        within_bounds=within_bounds(x),
    )
