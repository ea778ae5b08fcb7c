"""Typed, validated parameters of the one-link flexible manipulator (paper Tables 5-6).

All values are SI: m, kg, s, rad, N, Pa (N/m^2), kg/m^3, kg m^2.

Table 5 prints ``h = 0.02, b = 0.003`` while the text (Sect. 4.1) uses ``h = 0.003`` by
``b = 0.02``; the link bends across its width ``b >> h`` (decision D1), so the nominal
section here is ``h = 0.003 m, b = 0.020 m``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

import numpy as np

from flexrbo_ros.options import check_choice as _check_choice

#: Names of the design variables x_d, in order (paper Sect. 3).
DESIGN_NAMES = ("hub_inertia", "thickness", "width")
#: Table 6 bounds of x_d = [I_m1 [kg m^2], h [m], b [m]].
DESIGN_LOWER = np.array([5e-6, 0.001, 0.025])
DESIGN_UPPER = np.array([5e-5, 0.003, 0.030])

SECTION_FORMULAS = ("polar", "inplane", "outofplane")
#: models of the tip's time response: linearised and solved exactly by modal
#: superposition, or Eq. 9 integrated
FIDELITIES = ("linear", "nonlinear")
#: uncertain inputs: lumped E, rho, m_p (D9) or KL random fields of E(x), rho(x) (D10)
UNCERTAINTY_MODES = ("lumped", "field")


class ParameterError(ValueError):
    """A non-finite or non-physical parameter value."""


#: :func:`flexrbo_ros.options.check_choice` raising ParameterError, the model's error
check_choice = functools.partial(_check_choice, error=ParameterError)


def _check_positive(owner: str, name: str, value: float, *, allow_zero: bool = False) -> None:
    if not isinstance(value, (int, float, np.floating, np.integer)) or isinstance(value, bool):
        raise ParameterError(f"{owner}.{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ParameterError(f"{owner}.{name} must be finite, got {value!r}")
    if value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ParameterError(f"{owner}.{name} must be {bound}, got {value!r}")


class _Validated:
    """Mixin: every float field must be positive and finite unless listed in ``_zero_ok``,
    and inside its ``_ranges`` entry (SI): wide bounds of what a one-link flexible
    manipulator can be, so that a mistyped value is refused rather than computed
    (E = 1e-300 Pa gave a static deflection of 6.5e307 m)."""

    _zero_ok: tuple[str, ...] = ()
    _ranges: dict[str, tuple[float, float]] = {}

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for f in fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            if f.type in ("float", float):
                _check_positive(owner, f.name, v, allow_zero=f.name in self._zero_ok)
                lo, hi = self._ranges.get(f.name, (-math.inf, math.inf))
                if not lo <= v <= hi:
                    raise ParameterError(f"{owner}.{f.name} = {v!r} is outside what this model describes: "
                                         f"[{lo:g}, {hi:g}]")


@dataclass(frozen=True)
class Material(_Validated):
    """Link material (Table 5)."""

    _ranges = {"youngs_modulus": (1e6, 1e13), "density": (10.0, 1e5)}

    youngs_modulus: float = 7.0e10  #: E [Pa]
    density: float = 2700.0  #: rho [kg/m^3]


#: hub conditions of the natural frequencies (D4)
HUB_FREQUENCIES = ("free", "clamped")


@dataclass(frozen=True)
class Hub(_Validated):
    """Cylindrical hub: its inertia is design variable I_m1; radius r_m1 fixes its mass (D2)."""

    _ranges = {"inertia": (0.0, 100.0), "radius": (1e-4, 10.0)}

    inertia: float = 0.1  #: I_m1 [kg m^2] (Table 5 nominal; Table 6 bounds it for the design)
    radius: float = 0.01  #: r_m1 [m]
    #: the hub of omega_1, omega_2, sigma_omega1 and h2 (D4): free (the hub coordinate of
    #: Eq. 9 included; default) | clamped (a cantilever); manoeuvre.drive sets the time response's
    frequencies: str = "free"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_choice("Hub.frequencies", self.frequencies, HUB_FREQUENCIES)


@dataclass(frozen=True)
class TipMass(_Validated):
    """Point payload at the tip."""

    _zero_ok = ("mass",)
    _ranges = {"mass": (0.0, 1e3)}
    mass: float = 0.1  #: m_p1 [kg]


@dataclass(frozen=True)
class Link(_Validated):
    """Rectangular flexible link discretised with ``n_elements`` Hermite elements (D5)."""

    _ranges = {"length": (0.01, 100.0), "thickness": (1e-6, 100.0), "width": (1e-6, 100.0)}
    length: float = 1.0  #: l_1 [m]
    thickness: float = 0.003  #: h [m]
    width: float = 0.020  #: b [m]
    n_elements: int = 4  #: n_1j [-]
    section: str = "polar"  #: second-moment formula (D1): polar | inplane | outofplane

    def __post_init__(self) -> None:
        super().__post_init__()
        if (not isinstance(self.n_elements, (int, np.integer)) or isinstance(self.n_elements, bool)
                or not 1 <= self.n_elements <= 200):
            raise ParameterError(f"Link.n_elements must be an integer in [1, 200], got {self.n_elements!r}")
        check_choice("Link.section", self.section, SECTION_FORMULAS)


#: where the vibration measure delta is taken (D8): the whole motion or after the slew
WINDOWS = ("motion", "residual")
#: how the hub is driven through the slew (D7): the paper's "the torque tau_1 is applied
#: (see Fig. 4b)" (Sect. 4.1) with Fig. 4b lost reads either way
DRIVES = ("feedforward", "prescribed")
#: slew profiles (D7): smooth, bang-bang, or a sampled torque history
PROFILES = ("cycloidal", "bang-bang", "sampled")
#: damping models: none, one modal ratio, or Rayleigh
DAMPING_KINDS = ("none", "modal", "rayleigh")


@dataclass(frozen=True)
class Manoeuvre(_Validated):
    """Rest-to-rest slew of the hub (D7).

    ``profile`` is ``cycloidal`` (sine acceleration; default), ``bang-bang`` or ``sampled``
    (then ``torque_samples`` gives tau [N m] at ``torque_times`` [s], linear in between,
    zero afterwards). ``window`` (D8) is ``motion`` (peak over ``[0, T + rest_time]``,
    the default) or ``residual`` (peak over ``[T, T + rest_time]`` only).

    ``drive`` reads Sect. 4.1's "the manipulator starts its motion at the rest ... and the
    torque tau_1 is applied (see Fig. 4b)" (Fig. 4b is lost): ``feedforward`` (default)
    applies the torque of the nominal rigid inertia times the slew's acceleration, and the
    hub moves as Eq. 9 makes it; ``prescribed`` is a servo-controlled joint: the hub angle
    follows the slew exactly from rest (held at ``angle`` afterwards) and tau_1 is
    whatever Eq. 9 needs for that motion, computed per sample, so the actual payload and
    link load the link in full. ``prescribed`` needs a slew profile (cycloidal or
    bang-bang): a sampled torque is applied with ``feedforward``.
    """

    _zero_ok = ("rest_time",)
    _ranges = {"angle": (0.0, 100.0), "duration": (1e-3, 1e4), "rest_time": (0.0, 1e4)}
    angle: float = 1.0  #: dphi [rad]
    duration: float = 1.0  #: T [s]
    rest_time: float = 0.5  #: t_r [s] observed after the slew
    profile: str = "cycloidal"
    window: str = "motion"
    drive: str = "feedforward"  #: feedforward (torque of the nominal rigid inertia) | prescribed (hub follows the slew)
    torque_times: tuple[float, ...] = ()
    torque_samples: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        check_choice("Manoeuvre.profile", self.profile, PROFILES)
        check_choice("Manoeuvre.window", self.window, WINDOWS)
        check_choice("Manoeuvre.drive", self.drive, DRIVES)
        if self.drive == "prescribed" and self.profile == "sampled":
            raise ParameterError("Manoeuvre.drive=prescribed needs a slew profile (cycloidal or bang-bang): a sampled "
                                 "torque prescribes no hub motion (apply it with manoeuvre.drive=feedforward)")
        if self.window == "residual" and not self.rest_time > 0:
            raise ParameterError("Manoeuvre.window=residual needs rest_time > 0 (the window is [T, T + rest_time])")
        for name in ("torque_times", "torque_samples"):  # numbers, whatever the profile
            v = getattr(self, name)
            if isinstance(v, (str, bytes)) or not all(
                    isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)
                    for x in np.atleast_1d(np.asarray(v, dtype=object)).ravel()):
                raise ParameterError(f"Manoeuvre.{name} must be a list of numbers, got {v!r}")
        if self.profile == "sampled":
            t = np.asarray(self.torque_times, float)
            tau = np.asarray(self.torque_samples, float)
            if t.ndim != 1 or t.size < 2 or t.shape != tau.shape:
                raise ParameterError("sampled torque needs torque_times and torque_samples of equal length >= 2")
            if not (np.all(np.isfinite(t)) and np.all(np.isfinite(tau))) or t[0] != 0 or np.any(np.diff(t) <= 0):
                raise ParameterError("torque_times must be finite, start at 0 and increase strictly")
            object.__setattr__(self, "duration", float(t[-1]))


@dataclass(frozen=True)
class Damping(_Validated):
    """Optional linear damping (D6): ``kind`` none | modal (ratio ``zeta`` on every mode) |
    rayleigh (``C = alpha M + beta K``)."""

    _zero_ok = ("zeta", "alpha", "beta")
    kind: str = "none"
    zeta: float = 0.0  #: modal damping ratio [-]
    alpha: float = 0.0  #: Rayleigh mass coefficient [1/s]
    beta: float = 0.0  #: Rayleigh stiffness coefficient [s]

    def __post_init__(self) -> None:
        super().__post_init__()
        check_choice("Damping.kind", self.kind, DAMPING_KINDS)
        if self.zeta >= 1:
            raise ParameterError("Damping.zeta must be < 1 (underdamped modes)")


@dataclass(frozen=True)
class Limits(_Validated):
    """Bounds of the constraints and of the reliability (Table 6)."""

    _ranges = {"vibration": (0.0, 10.0), "static_deflection": (0.0, 10.0), "min_frequency": (0.0, 1e6),
               "tip_force": (0.0, 1e6)}
    vibration: float = 0.001  #: delta^(u) [m]
    static_deflection: float = 0.002  #: y^(u) [m]
    min_frequency: float = 70.0  #: omega^(l) [rad/s]
    tip_force: float = 1.0  #: f_t [N] for the static tip deflection (D3)


#: how the uncertain inputs of Eq. 19 share their standard normal variables (D9)
CORRELATIONS = ("independent", "common")
#: the domain Omega_x of the KL fields (D10): one element (the paper's) or the whole link
FIELD_DOMAINS = ("element", "link")


@dataclass(frozen=True)
class Uncertainty(_Validated):
    """Dispersions of x_u = [E, rho, m_p1] (Eq. 19, D9) and the KL field settings (D10).

    ``correlation`` reads Eq. 19, ``m_p1(theta) = m_p1 + m_p1 delta_mp1 xi(theta)``,
    ``rho(theta) = rho + rho delta_rho xi(theta)``, ``E(theta) = E + E delta_E xi(theta)``
    with "xi(theta) ... the normal distributed random variable": ``common`` (default,
    docs/decisions.md D9) takes the equation literally, one variable xi for all three, so
    they move together; ``independent`` gives each input its own standard normal variable. With KL
    fields (D10) ``common`` gives E(x) and rho(x) the same KL coefficients and m_p1 the
    field's value at the tip, ``m_p1 (1 + delta_mp1 H(L))``.
    """

    cov_youngs_modulus: float = 0.05  #: delta_E [-]
    cov_density: float = 0.05  #: delta_rho [-]
    cov_tip_mass: float = 0.20  #: delta_mp [-]
    _ranges = {"cov_youngs_modulus": (0.0, 1.0), "cov_density": (0.0, 1.0), "cov_tip_mass": (0.0, 1.0),
               "correlation_length": (1e-6, 1e3)}
    _zero_ok = ("cov_youngs_modulus", "cov_density", "cov_tip_mass")  # 0: that input is deterministic
    correlation_length: float = 0.25  #: l_cor [m]
    n_kl: int = 4  #: KL terms per field
    field_domain: str = "element"  #: element (paper's Omega_x = one element) | link
    correlation: str = "common"  #: independent (one variable per input) | common (one xi for all, Eq. 19)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.n_kl, (int, np.integer)) or isinstance(self.n_kl, bool) or not 1 <= self.n_kl <= 50:
            raise ParameterError(f"Uncertainty.n_kl must be an integer in [1, 50], got {self.n_kl!r}")
        check_choice("Uncertainty.field_domain", self.field_domain, FIELD_DOMAINS)
        check_choice("Uncertainty.correlation", self.correlation, CORRELATIONS)
        if self.cov_youngs_modulus == self.cov_density == self.cov_tip_mass == 0.0:
            raise ParameterError("Uncertainty: at least one cov must be > 0 (with none, nothing is uncertain and the "
                                 "reliability is 0 or 1: compare the deterministic delta with limits.vibration)")


@dataclass(frozen=True)
class ManipulatorParameters:
    """Everything that defines the model apart from the design x_d.

    Groups and their fields (SI units; change one with ``params.override({"group.name":
    value})``, ``--set group.name=value`` in the CLI, or ``from_dict`` of a nested
    mapping) are listed below, with their defaults."""

    material: Material = field(default_factory=Material)
    link: Link = field(default_factory=Link)
    hub: Hub = field(default_factory=Hub)
    tip: TipMass = field(default_factory=TipMass)
    manoeuvre: Manoeuvre = field(default_factory=Manoeuvre)
    damping: Damping = field(default_factory=Damping)
    limits: Limits = field(default_factory=Limits)
    uncertainty: Uncertainty = field(default_factory=Uncertainty)

    def __post_init__(self) -> None:
        for f in fields(self):
            cls = f.default_factory  # type: ignore[misc]
            if not isinstance(getattr(self, f.name), cls):
                raise ParameterError(f"ManipulatorParameters.{f.name} must be a {cls.__name__}, got "
                                     f"{type(getattr(self, f.name)).__name__} (ManipulatorParameters.from_dict "
                                     f"takes nested mappings)")

    @property
    def design(self) -> "Design":
        return Design(self.hub.inertia, self.link.thickness, self.link.width)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "ManipulatorParameters":
        """Build from a nested mapping (e.g. a YAML file); unknown keys are errors."""
        groups = {f.name: f for f in fields(cls)}
        kwargs = {}
        for key, value in (data or {}).items():
            if key not in groups:
                raise ParameterError(f"unknown parameter group {key!r}; expected one of {sorted(groups)}")
            sub_cls = groups[key].default_factory  # type: ignore[misc]
            if not isinstance(value, Mapping):
                raise ParameterError(f"parameter group {key!r} must be a mapping")
            names = {f.name for f in fields(sub_cls) if not f.name.startswith("_")}
            bad = set(value) - names
            if bad:
                raise ParameterError(f"unknown parameter(s) {sorted(bad)} in {key!r}; expected {sorted(names)}")
            kwargs[key] = sub_cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in value.items()})
        return cls(**kwargs)

    def override(self, dotted: Mapping[str, Any]) -> "ManipulatorParameters":
        """Copy with ``{"group.name": value}`` overrides (the CLI's ``--set``)."""
        nested: dict[str, dict[str, Any]] = {}
        for key, value in dotted.items():
            group, _, name = key.partition(".")
            if not name:
                raise ParameterError(f"override {key!r} must look like group.name, e.g. material.density")
            nested.setdefault(group, {})[name] = value
        current = self.to_dict()
        for group, values in nested.items():
            if group not in current:
                raise ParameterError(f"unknown parameter group {group!r}; expected one of {sorted(current)}")
            current[group].update(values)
        return ManipulatorParameters.from_dict(current)


@dataclass(frozen=True)
class Design:
    """The design vector x_d = [I_m1 [kg m^2], h [m], b [m]] (paper Sect. 3)."""

    hub_inertia: float
    thickness: float
    width: float

    def __post_init__(self) -> None:
        for name in DESIGN_NAMES:
            _check_positive("Design", name, getattr(self, name))

    def to_array(self) -> np.ndarray:
        return np.array([self.hub_inertia, self.thickness, self.width])


#: [kg m^2] largest hub inertia taken as physical (Table 6's bounds: 5e-6 .. 5e-5)
MAX_HUB_INERTIA = 100.0
#: [m] thinnest / narrowest section taken as physical
MIN_SECTION = 1e-6


def resolve_params(params: Any) -> "ManipulatorParameters":
    """``params``, or the defaults for None; anything else is one ParameterError."""
    if params is None:
        return ManipulatorParameters()
    if not isinstance(params, ManipulatorParameters):
        raise ParameterError(f"params must be ManipulatorParameters (or None for the defaults), got "
                             f"{type(params).__name__}")
    return params


#: units of the design variables, in the order of DESIGN_NAMES
DESIGN_UNITS = ("kg m^2", "m", "m")


def _design_error(x: np.ndarray, k: int, i: int, problem: str) -> ParameterError:
    """One line about value ``i`` of design ``k``: its name, value and unit."""
    where = "" if len(x) == 1 else f" (design {k} of {len(x)})"
    return ParameterError(f"{DESIGN_NAMES[i]} {problem.format(v=float(x[k, i]), unit=DESIGN_UNITS[i])}{where}")


def validate_designs(designs: Any, params: "ManipulatorParameters | None" = None) -> np.ndarray:
    """Check a (K, 3) array of designs ``[hub_inertia kg m^2, thickness m, width m]``, else
    :class:`ParameterError` naming the first bad value: finite and positive, and with
    ``params`` also physical for that link: ``I_m1 <= MAX_HUB_INERTIA``, ``MIN_SECTION <=
    h, b <= link.length`` (a section as large as the link is no longer a slender beam;
    without the check, absurd sizes ask the peak search for grids of many GiB)."""
    try:
        x = np.atleast_2d(np.asarray(designs, dtype=float))
    except (TypeError, ValueError):
        raise ParameterError("designs must be numbers [hub_inertia, thickness, width]") from None
    if x.ndim != 2 or x.shape[1] != 3:
        raise ParameterError(f"designs must have shape (K, 3) = [I_m1, h, b] per row, got {x.shape}")
    for bad, problem in ((~np.isfinite(x), "must be finite, got {v!r}"), (x <= 0, "must be > 0, got {v!r}")):
        if bad.any():
            raise _design_error(x, *np.argwhere(bad)[0], problem)
    if params is not None:
        _check_physical(x, params.link.length)
    return x


def _check_physical(x: np.ndarray, length: float) -> None:
    """Refuse designs no slender link of ``length`` [m] can have; a section given in
    millimetres (a common slip) is named as such."""
    lo = np.array([0.0, MIN_SECTION, MIN_SECTION])
    hi = np.array([MAX_HUB_INERTIA, length, length])
    for bad, problem in ((x > hi, f"is not physical for this {length:g} m link (at most {{hi:g}} {{unit}})"),
                         (x < lo, f"is not physical (at least {MIN_SECTION:g} {{unit}})")):
        if bad.any():
            k, i = np.argwhere(bad)[0]
            err = _design_error(x, k, i, "= {v!r} {unit} " + problem.replace("{hi:g}", f"{hi[i]:g}"))
            if i > 0 and DESIGN_LOWER[i] <= x[k, i] / 1e3 <= DESIGN_UPPER[i]:
                err = ParameterError(f"{err}: designs are in metres ({x[k, i]:g} mm is {x[k, i] / 1e3:g} m)")
            raise err


def within_bounds(designs: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """(K,) bool: rows of ``designs`` inside Table 6's bounds (with a relative tolerance)."""
    x = np.atleast_2d(designs)
    return np.all((x >= DESIGN_LOWER * (1 - rtol)) & (x <= DESIGN_UPPER * (1 + rtol)), axis=1)


def _group_doc(cls, source: str) -> str:
    """``name = default  (comment)`` per field of a parameter group, the comments read
    from the class body in this module's ``source``."""
    import re

    body = re.search(rf"^class {cls.__name__}\b.*?(?=^\S)", source + "\n@", re.M | re.S)
    comments = dict(re.findall(r"^\s+(\w+): [^=\n]+= .*?#: (.*)$", body.group(0) if body else "", re.M))
    default = cls()
    return "\n".join(f"        {f.name} = {getattr(default, f.name)!r}" + (f"  ({comments[f.name]})" if f.name in comments else "")
                     for f in fields(cls) if not f.name.startswith("_"))


def _parameters_doc() -> str:
    try:
        with open(__file__, encoding="utf-8") as fh:
            source = fh.read()
    except OSError:  # no source (a frozen application): names and defaults only
        source = ""
    return "\n".join(f"    {f.name} ({f.default_factory.__name__}):\n{_group_doc(f.default_factory, source)}"  # type: ignore[misc]
                     for f in fields(ManipulatorParameters))


ManipulatorParameters.__doc__ += "\n\n" + _parameters_doc()


# ----------------------------------------------------------------------------- files
def load_yaml(stream: Any) -> Any:
    """``yaml.safe_load`` that also reads ``7e10`` and ``1e-3`` as numbers: PyYAML follows
    YAML 1.1, where a float needs a dot and a signed exponent (``7.0e+10``), and would
    hand SI values written the usual way to the model as strings."""
    import re

    import yaml

    class Loader(yaml.SafeLoader):
        pass

    Loader.add_implicit_resolver(
        "tag:yaml.org,2002:float", re.compile(r"^[-+]?(?:\d+\.?\d*|\.\d+)[eE][-+]?\d+$"), list("-+0123456789."))
    return yaml.load(stream, Loader=Loader)  # noqa: S506 - a SafeLoader subclass


def _read_parameter_file(path: str) -> dict:
    """The nested groups of a YAML parameter file; one line naming the file otherwise."""
    import yaml

    try:
        with open(path, encoding="utf-8") as f:
            data = load_yaml(f) or {}
    except IsADirectoryError:
        raise ParameterError(f"cannot read the model parameter file {path}: it is a folder") from None
    except OSError as exc:  # the reason in words, not the errno
        raise ParameterError(f"cannot read the model parameter file {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ParameterError(f"cannot read the model parameter file {path}: it is not text (UTF-8)") from None
    except yaml.YAMLError as exc:
        raise ParameterError(f"cannot parse {path}: {str(exc).splitlines()[0]}") from None
    if not isinstance(data, dict):
        raise ParameterError(f"{path} must hold a mapping of parameter groups")
    return data


def parameters_from(path: str | None = None, overrides: Any = ()) -> ManipulatorParameters:
    """The defaults, then a YAML file of nested groups (as :meth:`ManipulatorParameters.to_dict`),
    then ``group.name=value`` strings, in that order: what ``--params``/``--set`` of the
    commands and ``model_file``/``model_overrides`` of the nodes read."""
    import yaml

    params = ManipulatorParameters.from_dict(_read_parameter_file(path)) if path else ManipulatorParameters()
    dotted = {}
    for item in overrides or ():
        key, sep, value = str(item).partition("=")
        if not sep or not key.strip():
            raise ParameterError(f"an override must look like GROUP.NAME=VALUE, got {item!r}")
        try:
            dotted[key.strip()] = load_yaml(value.strip())
        except yaml.YAMLError:
            dotted[key.strip()] = value.strip()
    try:
        return params.override(dotted) if dotted else params
    except TypeError as exc:  # a value of the wrong type reaching a dataclass
        raise ParameterError(f"bad parameter value: {exc}") from None
