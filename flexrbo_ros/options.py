"""Options declared once: the name, type, default, range, unit and help of every option.

An :class:`Option` is the single declaration of one setting of the suite: a field of a
library settings object (:class:`~flexrbo_ros.optimisation.settings.OptimiserSettings`,
:class:`~flexrbo_ros.optimisation.settings.EvaluationSettings`), a field of a ROS request
or goal, a node parameter or a command-line flag. Every front end renders it from here:
the argparse flags (:mod:`flexrbo_ros.cli.options`), the ROS parameter descriptors
(:mod:`flexrbo_ros.nodes.rosutil`), ``config/flexrbo.yaml`` (:func:`yaml_lines`) and the
validation with its one-line messages (:meth:`Option.check`). Pure Python: no numpy
required to declare, no ROS.

The name is the message field, the ROS parameter and the JSON key; the flag is the name
with dashes (``reliability_seed`` -> ``--reliability-seed``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

__all__ = ["Option", "OptionSet", "OptionError", "option", "as_field", "options_of", "check_fields", "SEED_MAX"]

#: largest seed (an int64 field of the interfaces)
SEED_MAX = 2**63 - 1
#: longest value echoed back in an error message
_ECHO = 40


class OptionError(ValueError):
    """A value an option refuses; the message is one line naming the option."""


def shown(value: Any) -> str:
    """``repr(value)``, cut to a few dozen characters: how an error message echoes a value."""
    s = repr(value)
    return s if len(s) <= _ECHO else s[: _ECHO - 3] + "..."


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) or type(v).__name__.startswith(("int", "uint"))


def has_control_characters(text: str) -> bool:
    """True if ``text`` holds a control character (a NUL cuts a ROS string short)."""
    return any(ord(c) < 0x20 or ord(c) == 0x7F for c in text)


@dataclass(frozen=True)
class Option:
    """One setting: see the module docstring.

    ``type`` is bool, int, float, str or list (of strings). ``lo``/``hi`` bound numbers
    (inclusive); ``choices`` bound strings (compared lower-cased). ``unset`` is the value
    of a message field left empty (``0``, ``""``, ``-1``) that stands for the default.
    ``read_only`` applies to node parameters: set at start-up, refused by
    ``ros2 param set``, because a change would alter what other clients get.
    """

    name: str
    type: type
    default: Any
    help: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    unset: Any = None
    read_only: bool = False

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-").replace(".", "-")

    def bounds(self) -> str:
        """The range in words: ``in [2, 200000]``, ``>= 0``, ``one of a, b``."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.lo is not None and self.hi is not None and self.hi < 2**32 - 1:  # a field's own bound goes unsaid
            return f"in [{self.lo:g}, {self.hi:g}]"
        if self.lo is not None:
            return f">= {self.lo:g}"
        if self.hi is not None:
            return f"<= {self.hi:g}"
        return ""

    def describe(self, default: bool = True, unset: bool = True) -> str:
        """Help text with the unit, and (optionally) what the empty value means and the default."""
        text = self.help + (f" [{self.unit}]" if self.unit else "")
        if unset and self.unset is not None:
            text += f"; {self.unset!r} = the default"
        if default and self.default not in (None, "", [], ()):
            text += f" (default {self.default})"
        return text

    # -- validation ----------------------------------------------------------------------
    def check(self, value: Any) -> Any:
        """``value`` as this option's type, else :class:`OptionError` (one line)."""
        kind = self.type
        if kind is bool:
            if not isinstance(value, bool) and type(value).__name__ != "bool_":
                raise OptionError(f"{self.name} must be true or false, got {shown(value)}")
            return bool(value)
        if kind is int:
            return self._check_number(value, integer=True)
        if kind is float:
            return self._check_number(value, integer=False)
        if kind is str:
            return self._check_text(value)
        if kind is list:
            if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
                raise OptionError(f"{self.name} must be a list of strings, got {shown(value)}")
            return [self._check_text(v) for v in value]
        raise TypeError(f"option {self.name}: unsupported type {kind!r}")

    def _check_number(self, value: Any, *, integer: bool) -> float | int:
        if integer:
            if not _is_int(value):
                raise OptionError(f"{self.name} must be an integer{self._range_words()}, got {shown(value)}")
            v: float | int = int(value)
        else:
            if isinstance(value, bool) or not (isinstance(value, (int, float)) or _is_int(value)
                                               or type(value).__name__.startswith("float")):
                raise OptionError(f"{self.name} must be a number{self._range_words()}, got {shown(value)}")
            v = float(value)
            if not math.isfinite(v):
                raise OptionError(f"{self.name} must be finite, got {shown(value)}")
        if (self.lo is not None and v < self.lo) or (self.hi is not None and v > self.hi):
            if self.unset is None or v != self.unset:
                kind = "an integer" if integer else "a number"
                raise OptionError(f"{self.name} must be {kind}{self._range_words()}, got {shown(value)}")
        return v

    def _range_words(self) -> str:
        b = self.bounds()
        unset = f" (or {self.unset!r} for the default)" if self.unset is not None and b else ""
        return f" {b}{unset}" if b else ""

    def _check_text(self, value: Any, choices: bool = True) -> str:
        if not isinstance(value, str):
            raise OptionError(f"{self.name} must be a string, got {shown(value)}")
        if has_control_characters(value):
            raise OptionError(f"{self.name} holds a control character: {shown(value)}")
        if choices and self.choices:
            v = value.strip().lower()
            if v == "" and self.unset == "":
                return ""
            if v not in self.choices:
                raise OptionError(f"unknown {self.name} {shown(value)}; expected one of {', '.join(self.choices)}")
            return v
        return value

    def resolve(self, value: Any, default: Any = None) -> Any:
        """A message field: checked, with :attr:`unset` meaning ``default`` (this option's
        own default when None)."""
        v = self.check(value)
        if self.unset is not None and v == self.unset:
            return self.default if default is None else default
        return v


class OptionSet(tuple):
    """An ordered, immutable set of options, looked up by name."""

    def __new__(cls, options: Iterable[Option]) -> "OptionSet":
        opts = tuple(options)
        names = [o.name for o in opts]
        if len(set(names)) != len(names):
            raise ValueError(f"options repeat a name: {names}")
        return super().__new__(cls, opts)

    def __getitem__(self, key):  # type: ignore[override]
        if isinstance(key, str):
            for o in self:
                if o.name == key:
                    return o
            raise KeyError(key)
        return super().__getitem__(key)

    def __add__(self, other: Iterable[Option]) -> "OptionSet":  # type: ignore[override]
        return OptionSet(tuple(self) + tuple(other))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self)

    def only(self, *names: str) -> "OptionSet":
        return OptionSet(self[n] for n in names)

    def without(self, *names: str) -> "OptionSet":
        return OptionSet(o for o in self if o.name not in names)

    def replace(self, name: str, **changes: Any) -> "OptionSet":
        """These options with ``name``'s declaration changed (e.g. a front end's default)."""
        return OptionSet(dataclasses.replace(o, **changes) if o.name == name else o for o in self)

    def defaults(self) -> dict[str, Any]:
        return {o.name: o.default for o in self}


# ----------------------------------------------------------------------------- dataclasses
def option(default: Any, help: str, **declaration: Any) -> Any:
    """A dataclass field declared as an :class:`Option` (its name is the field's)."""
    return dataclasses.field(default=default, metadata={"option": (help, declaration)})


def as_field(opt: Option, **changes: Any) -> Any:
    """A dataclass field declared by ``opt`` with ``changes`` (the field's name must be
    ``opt.name``): how one declaration serves another settings object."""
    o = dataclasses.replace(opt, **changes)
    decl = {k: getattr(o, k) for k in ("unit", "lo", "hi", "choices", "unset", "read_only")}
    return dataclasses.field(default=o.default, metadata={"option": (o.help, {**decl, "type": o.type})})


def options_of(cls: type) -> OptionSet:
    """The options declared by :func:`option` fields of dataclass ``cls``, in order."""
    out = []
    for f in dataclasses.fields(cls):
        if "option" not in f.metadata:
            continue
        help_text, decl = f.metadata["option"]
        decl = dict(decl)
        kind = decl.pop("type", None) or type(f.default)
        out.append(Option(f.name, kind, f.default, help_text, **decl))
    return OptionSet(out)


def check_fields(obj: Any, renamed: Mapping[str, str] | None = None) -> None:
    """Check every :func:`option` field of the dataclass instance ``obj`` (frozen ones
    too), normalising the value (ints to int, choices lower-cased); ``renamed`` gives the
    words an error uses for a field (``method`` -> ``reliability method``)."""
    for opt in options_of(type(obj)):
        value = getattr(obj, opt.name)
        if value is None and opt.default is None:
            continue
        try:
            checked = opt.check(value)
        except OptionError as exc:
            if renamed and opt.name in renamed:
                raise OptionError(str(exc).replace(opt.name, renamed[opt.name], 1)) from None
            raise
        object.__setattr__(obj, opt.name, checked)


# ----------------------------------------------------------------------------- YAML
def yaml_value(value: Any) -> str:
    """A value as it appears in a ROS parameter file."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '""' if value == "" else (value if value.replace("_", "").replace("/", "").replace(".", "").isalnum()
                                         else f'"{value}"')
    if isinstance(value, float):
        text = repr(value)
        mantissa, e, exponent = text.partition("e")
        # YAML 1.1 (PyYAML, and ROS's parser) reads 2e-05 as a string: a float needs a dot
        return f"{mantissa}.0e{exponent}" if e and "." not in mantissa else text
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(yaml_value(v) for v in value) + "]"
    return str(value)


def yaml_lines(options: Iterable[Option], indent: int = 4) -> list[str]:
    """``name: default  # help [unit] (range)`` per option, for a ROS parameter file."""
    pad = " " * indent
    out = []
    for o in options:
        note = o.describe(default=False) + (f"; {o.bounds()}" if o.bounds() else "")
        note += "; read-only" if o.read_only else ""
        out.append(f"{pad}{o.name}: {yaml_value(o.default)}  # {note}")
    return out


def check_choice(name: str, value, choices: tuple, error: type[ValueError] = ValueError) -> None:
    """The one rule of every named choice: ``value`` is one of ``choices``, else ``error``
    says which ones are."""
    if value not in choices:
        raise error(f"{name} must be one of {choices}, got {value!r}")
