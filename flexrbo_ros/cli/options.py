"""argparse flags rendered from the option declarations (:mod:`flexrbo_ros.options`).

A flag's name, type, range, choices, default and help all come from its :class:`Option`;
a command only says which options it takes and, where it differs, its own default (``call``
sends the empty value of a field, so that the server's default applies).
"""

from __future__ import annotations

import argparse
import math
from typing import Any, Iterable

from flexrbo_ros.options import Option

_UNSET = object()


def integer(lo: float | None, hi: float | None, unset: Any = None):
    """argparse type of an integer in ``[lo, hi]`` (or ``unset``); ``1e5`` and ``15000.0``
    are integers too. The error names the range (argparse names the option)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            try:
                f = float(text)
            except ValueError:
                f = math.nan
            if not (math.isfinite(f) and f.is_integer()):
                raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
            v = int(f)
        if v == unset:
            return v
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            either = f"{unset} (the default) or " if unset is not None else ""
            if hi is None or hi >= 2**63 - 1:
                raise argparse.ArgumentTypeError(f"must be {either}an integer from {lo:g} to 2^63 - 1, got {v}")
            raise argparse.ArgumentTypeError(f"must be {either}between {lo:g} and {hi:,}, got {v}")
        return v

    parse.__name__ = "integer"  # argparse names the type in its messages
    return parse


def number(lo: float | None, hi: float | None, unit: str = ""):
    """argparse type of a finite number in ``[lo, hi]``."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number{' of ' + unit if unit else ''}, got {text!r}") from None
        if not math.isfinite(v) or (lo is not None and v < lo) or (hi is not None and v > hi):
            rng = f" in [{lo:g}, {hi:g}]" if lo is not None and hi is not None else (f" >= {lo:g}" if lo is not None else "")
            raise argparse.ArgumentTypeError(f"must be a finite number{rng}{' ' + unit if unit else ''}, got {text!r}")
        return v

    parse.__name__ = "number"
    return parse


def value_type(opt: Option, allow_unset: bool = False):
    """The argparse ``type`` of an option's value."""
    unset = opt.unset if allow_unset else None
    if opt.type is int:
        return integer(opt.lo, opt.hi, unset)
    if opt.type is float:
        lo = opt.lo if unset is None or opt.lo is None else min(opt.lo, unset)
        return number(lo, opt.hi, opt.unit)
    return str


def add_option(parser, opt: Option, *, default: Any = _UNSET, flag: str | None = None, server_default: bool = False,
               **kwargs: Any) -> argparse.Action:
    """The flag of ``opt``. With ``server_default`` the flag's default is the option's
    empty value (a request field left empty: the server's default applies)."""
    if default is _UNSET:
        default = opt.unset if server_default and opt.unset is not None else opt.default
    names = [flag or opt.flag]
    help_text = kwargs.pop("help", None) or opt.describe(default=False, unset=default == opt.unset and not server_default)
    if "help" not in kwargs and server_default:
        help_text += " (default: the server's)"
    elif default not in (None, "", [], ()) and "(default" not in help_text:
        help_text += f" (default {default})"
    kwargs.setdefault("dest", opt.name)
    if opt.type is bool:
        return parser.add_argument(*names, action="store_true", help=help_text, **kwargs)
    if opt.choices:
        kwargs.setdefault("choices", opt.choices + (("",) if server_default and opt.unset == "" else ()))
        kwargs.setdefault("metavar", "{" + ",".join(opt.choices) + "}")
    if opt.type is list:
        kwargs.setdefault("nargs", "+")
    else:
        kwargs.setdefault("type", value_type(opt, allow_unset=server_default or default == opt.unset))
    return parser.add_argument(*names, default=default, help=help_text, **kwargs)


def add_options(parser, options: Iterable[Option], **defaults: Any) -> None:
    """The flags of several options; ``defaults`` by option name override theirs."""
    for opt in options:
        add_option(parser, opt, **({"default": defaults[opt.name]} if opt.name in defaults else {}))


def given(args: argparse.Namespace, options: Iterable[Option]) -> dict[str, Any]:
    """The parsed values of ``options`` by name."""
    return {opt.name: getattr(args, opt.name) for opt in options}
