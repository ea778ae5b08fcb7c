"""Batched dynamics of the manipulator: build the FE system for N samples and compute
the tip vibration measure delta (D8) with the linear (exact modal) or nonlinear (Eq. 9)
model. One call handles many designs and many uncertain-input samples at once: row n of
``designs`` goes with row n of ``u``.

The hub is driven as ``manoeuvre.drive`` says (D7): by the feed-forward torque of the
nominal rigid inertia (a free hub in Eq. 9), or along the prescribed slew (the hub row
of Eq. 9 gives the torque, the link moves as a cantilever on a hub of given motion).
"""

from __future__ import annotations

import functools
import inspect
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from . import manoeuvre as mv
from . import parallel
from .fem import Matrices, assemble
from .linear_response import LinearResponse
from .modal import Modes, modal_damping_ratios, modes
from .parameters import FIDELITIES, ManipulatorParameters, ParameterError, check_choice, resolve_params, validate_designs
from .uncertainty import Properties, UncertaintyModel

NONLINEAR_CHUNK = 256  #: samples integrated together (time histories held in memory)
#: the options of :func:`tip_vibration` that cut a call into blocks (the others go to the
#: peak search or the integrator)
BLOCK_OPTIONS = ("chunk", "threads")


@dataclass(frozen=True)
class System:
    """Matrices and properties of N samples, plus the torque scale of the manoeuvre."""

    matrices: Matrices
    properties: Properties
    params: ManipulatorParameters

    @property
    def prescribed(self) -> bool:
        """Whether the hub follows the slew exactly (``manoeuvre.drive = "prescribed"``)."""
        return self.params.manoeuvre.drive == "prescribed"

    @property
    def torque_scale(self) -> np.ndarray:
        """(N,) nominal rigid inertia [kg m^2] (cycloidal, bang-bang) or 1 (sampled torque):
        the scale of the feed-forward torque (a prescribed hub takes :func:`hub_torque`)."""
        if mv.uses_inertia_scale(self.params.manoeuvre):
            return self.properties.nominal_inertia
        return np.ones(self.matrices.n_samples)

    @property
    def response_hub(self) -> str:
        """The hub condition of the time response: ``free`` (torque-driven) or
        ``clamped`` (the link's modes on a hub of prescribed motion)."""
        return "clamped" if self.prescribed else "free"


def build_system(designs, params: ManipulatorParameters, u=None, uncertainty: str = "lumped") -> System:
    """FE system for designs (N, 3) and standard-normal inputs u (N, dim) (None: mean)."""
    model = UncertaintyModel(params, uncertainty)
    props = model.properties(designs, u)
    mat = assemble(props.rho_a, props.ei, props.hub_inertia, props.tip_mass, props.mesh)
    return System(mat, props, params)


def linear_response(system: System, md: Modes | None = None) -> LinearResponse:
    """The exact modal response of the linearised model to the manoeuvre; ``md`` the modes
    of ``system.response_hub`` (computed when None)."""
    md = md or modes(system.matrices, system.response_hub)
    zeta = modal_damping_ratios(md.omega, system.params.damping)
    segments = mv.segments(system.params.manoeuvre)
    tip = system.matrices.mesh.tip_index
    if not system.prescribed:
        return LinearResponse(md, zeta, segments, system.torque_scale, tip)
    # psi coordinates; the profile is the hub's acceleration [rad/s^2], loading via m_psiphi
    return LinearResponse(md, zeta, segments, np.ones(system.matrices.n_samples), tip - 1, system.matrices.M[:, 1:, 0])


def hub_torque(system: System, response: LinearResponse, t) -> np.ndarray:
    """The actuator torque tau_1 [N m] of the linear model at shared times t (nt,) [s]:
    (S, nt). Feed-forward (D7): the applied profile. Prescribed: the hub row of Eq. 9
    linearised, ``tau = m_phiphi phi_ref'' + m_phipsi psi''`` (no damping acts on the hub)."""
    man = system.params.manoeuvre
    if not system.prescribed:
        return mv.torque(man, t, system.torque_scale)
    t = np.asarray(t, dtype=float).reshape(-1)
    accel = mv.reference_motion(man, t)[2]
    tau = system.matrices.M[:, 0, 0, None] * accel[None, :]
    tt = np.broadcast_to(t, tau.shape)
    for c, r, cols, s in response._by_segment(tt):
        etadd = response._modal(c, r, s)[2]
        tau[r, cols] += np.einsum("qm,qm->q", response.reaction[r], etadd)
    return tau


def window_peak(response, params: ManipulatorParameters, **options) -> np.ndarray:
    """delta = max |u_tip(t)| [m] over the D8 window of ``params.manoeuvre``, (N,), of a
    linear or nonlinear response (``options``: its peak search's)."""
    t0, t1 = mv.window(params.manoeuvre)
    return response.peak_abs_tip(t0, t1, **options)[0]


def _take(obj, rows: np.ndarray, n: int):
    """A frozen dataclass of per-sample arrays (leading axis ``n``) restricted to ``rows``."""
    return replace(obj, **{k: v[rows] for k, v in vars(obj).items() if isinstance(v, np.ndarray) and v.shape[:1] == (n,)})


class MeanSystem:
    """The mean-point system of K designs (u = 0: the nominal inputs), built once and shared:
    its matrices (:func:`build_system`), free-hub modes, linear response, and the natural
    frequencies of either hub. Table 1's nominal quantities (omega_1, Pot, delta at the
    mean) and the limit state's ``g(0)`` read it instead of building it again; each is the
    same bits as when computed on its own, because every row of the model is independent
    of the other rows of its call. Parts are built on first use.

    With the lumped inputs (D9), ``u = 0`` gives these exact properties, so ``delta`` of
    :meth:`vibration` equals :func:`tip_vibration` at ``u = 0`` bit for bit; with the
    KL fields (D10) the properties at ``u = 0`` are computed another way (not the same
    bits), so the limit state shares the mean point only with the lumped inputs."""

    def __init__(self, designs, params: ManipulatorParameters):
        self.params = resolve_params(params)
        self.designs = validate_designs(designs, self.params)

    @classmethod
    def of(cls, designs, params: ManipulatorParameters | None, mean: "MeanSystem | None" = None) -> "MeanSystem":
        """``mean`` when it is the mean system of exactly these designs and parameters
        (ValueError otherwise), else a new one."""
        if mean is None:
            return cls(designs, params)
        if resolve_params(params) != mean.params or not np.array_equal(validate_designs(designs, mean.params), mean.designs):
            raise ValueError("the mean system given is not that of these designs and parameters")
        return mean

    @property
    def K(self) -> int:
        return int(self.designs.shape[0])

    @cached_property
    def system(self) -> System:
        return build_system(self.designs, self.params)

    @cached_property
    def response_modes(self) -> Modes:
        """The modes the time response runs on (``system.response_hub``)."""
        return modes(self.system.matrices, self.system.response_hub)

    @cached_property
    def response(self) -> LinearResponse:
        return linear_response(self.system, self.response_modes)

    def frequencies(self, hub: str | None = None) -> np.ndarray:
        """The non-zero natural frequencies [rad/s], (K, modes), with the hub ``hub``
        ("free" or "clamped"; default ``params.hub.frequencies``) (D4)."""
        hub = self.params.hub.frequencies if hub is None else hub
        md = self.response_modes
        return (md if hub == md.hub else modes(self.system.matrices, hub)).omega_elastic

    def vibration(self, **options) -> np.ndarray:
        """delta [m] at the mean inputs (D8), (K,): the peak search (``options``)."""
        return window_peak(self.response, self.params, **options)

    def take(self, rows) -> "MeanSystem":
        """The mean system of the designs ``rows`` (indices), from the parts built so far."""
        rows = np.asarray(rows, dtype=int)
        if rows.shape == (self.K,) and np.array_equal(rows, np.arange(self.K)):
            return self
        out = MeanSystem.__new__(MeanSystem)
        out.params, out.designs = self.params, self.designs[rows]
        if "system" in vars(self):
            sysm = self.system
            out.system = System(_take(sysm.matrices, rows, self.K), _take(sysm.properties, rows, self.K), self.params)
        if "response_modes" in vars(self):
            out.response_modes = _take(self.response_modes, rows, self.K)
        return out


def _check_fidelity(fidelity: str) -> None:
    check_choice("fidelity", fidelity, FIDELITIES)


def _keyword_options(fn, skip: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(n for n, p in inspect.signature(fn).parameters.items()
                 if p.kind is p.KEYWORD_ONLY and n not in skip)


@functools.lru_cache(maxsize=None)
def model_options(fidelity: str) -> tuple[str, ...]:
    """Names of the ``options`` of :func:`tip_vibration` for a fidelity: the peak search's
    (:meth:`LinearResponse.peak_abs_tip`) or the integrator's (``integrate``)."""
    _check_fidelity(fidelity)
    if fidelity == "linear":
        return _keyword_options(LinearResponse.peak_abs_tip, ())
    from .nonlinear_response import integrate

    return _keyword_options(integrate, ("keep_states",))


def check_model_options(fidelity: str, options) -> None:
    """One ParameterError naming the options ``tip_vibration`` does not take (its own
    ``chunk`` and ``threads``, and those of :func:`model_options`)."""
    known = (*BLOCK_OPTIONS, *model_options(fidelity))
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ParameterError(f"unknown {fidelity} model option{'s' if len(unknown) > 1 else ''} {', '.join(unknown)} "
                             f"(options: {', '.join(known)})")


def tip_vibration(
    designs,
    params: ManipulatorParameters | None = None,
    u=None,
    *,
    uncertainty: str = "lumped",
    fidelity: str = "linear",
    chunk: int = 4096,
    threads: int | None = None,
    **options,
) -> np.ndarray:
    """delta = max |u_tip(t)| [m] over the D8 window, for N rows of (design, u): (N,).

    ``fidelity="linear"`` solves the linearised model exactly by modal superposition;
    ``"nonlinear"`` integrates Eq. 9 (see :mod:`.nonlinear_response`); ``options`` go to
    the peak search or the integrator. Rows are evaluated in blocks of at most ``chunk``
    (256 for the nonlinear model, whose histories are kept), in ``threads`` threads when
    there are several (default :func:`.parallel.default_threads`). A row's value does not
    depend on the other rows of its block (each sample of the nonlinear integrator sweeps
    to its own tolerance), so a large call is cut into one block per thread and the
    threads never change a value.
    """
    check_model_options(fidelity, options)
    params = resolve_params(params)
    threads = parallel.default_threads() if threads is None else threads
    designs = validate_designs(designs, params)
    N = designs.shape[0] if u is None else max(designs.shape[0], np.shape(u)[0])
    designs = np.broadcast_to(designs, (N, 3))
    u = None if u is None else np.asarray(u)
    out = np.empty(N)
    if fidelity == "nonlinear":
        from .nonlinear_response import integrate

        def run(sl: slice) -> None:
            sysm = build_system(designs[sl], params, None if u is None else u[sl], uncertainty)
            out[sl] = window_peak(integrate(sysm, **options), params)

        parallel.run_blocks(run, parallel.blocks(N, threads, min(chunk, NONLINEAR_CHUNK)), threads)
        return out

    def run(sl: slice) -> None:  # noqa: F811 - the linear model's block
        out[sl] = window_peak(linear_response(build_system(designs[sl], params, None if u is None else u[sl], uncertainty)),
                              params, **options)

    parallel.run_blocks(run, parallel.blocks(N, threads, chunk), threads)
    return out
