"""The generated parts of docs/ros.md and docs/cli.md, rendered from their one source.

- node parameters: the option tables of :mod:`flexrbo_ros.service.declarations` (the
  source of config/flexrbo.yaml too);
- interfaces: the files of msg_defs/ (the fields and their comments as built);
- command-line flags: the parser of ``flexrbo`` (:func:`flexrbo_ros.cli.main.build_parser`);
- model parameters: the groups of :class:`~flexrbo_ros.model.parameters.ManipulatorParameters`.

A generated part sits between ``<!-- generated: NAME -->`` and ``<!-- end generated -->``;
the text around it is written by hand. Run from the repository root::

    .venv/bin/python scripts/doc_tables.py          # rewrite the generated parts
    .venv/bin/python scripts/doc_tables.py --check  # exit 1 when a doc is out of date

tests/packaging/test_docs.py runs the check, so a doc cannot drift from the code.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Callable, Iterable

REPO = Path(__file__).resolve().parents[1]
#: the docs with generated parts
DOCS = ("docs/ros.md", "docs/cli.md")
REGION = re.compile(r"(<!-- generated: (?P<name>[^>]+?) -->\n)(?P<body>.*?)(<!-- end generated -->)", re.S)
#: the interface files, in the order docs/ros.md describes them
INTERFACES = ("msg/Design.msg", "msg/Objectives.msg", "msg/TipState.msg", "srv/EvaluateReliability.srv",
              "srv/EvaluateDesigns.srv", "action/Optimise.action")
#: the parts of a .srv and of an .action, in file order
PARTS = {".msg": ("fields",), ".srv": ("request", "response"), ".action": ("goal", "result", "feedback")}


def _cell(text: str) -> str:
    """``text`` in a Markdown table cell: no column break, no HTML tag (``<problem>``)."""
    return str(text).replace("|", "\\|").replace("<", "\\<").replace("\n", " ")


def _table(header: Iterable[str], rows: Iterable[Iterable[str]]) -> str:
    header = list(header)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- parameters
def parameters(section: str) -> str:
    """The parameters of one section of config/flexrbo.yaml (``/**``: the model ones every
    node shares) as a table."""
    from flexrbo_ros.options import yaml_value
    from flexrbo_ros.service.declarations import CONFIG_SECTIONS, MODEL_OPTIONS

    options = MODEL_OPTIONS if section == "/**" else [o for o in CONFIG_SECTIONS[section]
                                                      if o.name not in MODEL_OPTIONS.names]
    rows = [(f"`{o.name}`", f"`{yaml_value(o.default)}`", o.bounds(), "yes" if o.read_only else "",
             o.describe(default=False)) for o in options]
    return _table(("parameter", "default", "range", "read-only", "meaning [unit]"), rows)


# ----------------------------------------------------------------------------- interfaces
def _fields(lines: list[str]) -> list[tuple[str, str, str]]:
    """(name, type, comment) of the field lines of one part of an interface file; a
    comment line indented under a field continues that field's comment."""
    out: list[list[str]] = []
    for line in lines:
        code, _, comment = line.partition("#")
        if code.strip():
            words = code.split()
            kind, name = words[0], words[1]
            if len(words) > 2:  # a default value
                kind += f" = {' '.join(words[2:])}"
            out.append([name, kind, comment.strip()])
        elif comment.strip() and out and line.startswith(" "):
            out[-1][2] += " " + comment.strip()
    return [tuple(f) for f in out]


def interface(path: str) -> str:
    """One interface of msg_defs/ as a table per part (request/response, goal/result/feedback)."""
    file = REPO / "msg_defs" / path
    text = file.read_text(encoding="utf-8")
    parts = [p.splitlines() for p in re.split(r"^---$", text, flags=re.M)]
    names = PARTS[file.suffix]
    if len(parts) != len(names):
        raise ValueError(f"{path}: {len(parts)} parts, expected {len(names)} ({', '.join(names)})")
    out = []
    for name, lines in zip(names, parts):
        rows = [(f"`{n}`", f"`{k}`", c) for n, k, c in _fields(lines)]
        if len(names) > 1:
            out.append(f"*{name.capitalize()}*\n")
        out.append(_table(("field", "type", "meaning [unit]"), rows))
    return "\n".join(out)


# ----------------------------------------------------------------------------- flags
def _command(path: str) -> argparse.ArgumentParser:
    from flexrbo_ros.cli.main import build_parser

    parser = build_parser(only=path.split()[0])
    for word in path.split():
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[word]
    return parser


def flags(path: str) -> str:
    """The flags of ``flexrbo <path>`` (e.g. ``call designs``) as a table, in --help's words."""
    parser = _command(path)
    formatter = parser._get_formatter()
    rows = [(f"`{formatter._format_action_invocation(a)}`", formatter._expand_help(a) if a.help else "")
            for a in parser._actions
            if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))]
    return _table(("flag", "meaning"), rows)


# ----------------------------------------------------------------------------- model
def model(what: str) -> str:
    """The model parameters by group, with their defaults and units (the list the
    docstring of :class:`~flexrbo_ros.model.parameters.ManipulatorParameters` carries)."""
    from flexrbo_ros.model.parameters import _parameters_doc

    if what != "parameters":
        raise ValueError(f"unknown generated part 'model {what}': expected 'model parameters'")
    return "```\n" + "\n".join(line[4:] for line in _parameters_doc().splitlines()) + "\n```\n"


# ----------------------------------------------------------------------------- regions
def _renderer(name: str) -> Callable[[], str]:
    kind, _, arg = name.partition(" ")
    table = {"parameters": parameters, "interface": interface, "flags": flags, "model": model}
    if kind not in table or not arg:
        raise ValueError(f"unknown generated part {name!r}: expected 'parameters SECTION', 'interface FILE', "
                         f"'flags COMMAND' or 'model parameters'")
    return lambda: table[kind](arg)


def render(text: str) -> str:
    """``text`` with every generated part rendered afresh."""
    return REGION.sub(lambda m: m.group(1) + _renderer(m.group("name"))() + m.group(4), text)


def regions(text: str) -> list[str]:
    """The names of the generated parts of ``text``."""
    return [m.group("name") for m in REGION.finditer(text)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 when a doc is out of date, writing nothing")
    args = ap.parse_args(argv)
    stale = []
    for doc in DOCS:
        path = REPO / doc
        old = path.read_text(encoding="utf-8")
        new = render(old)
        if new != old:
            stale.append(doc)
            if not args.check:
                path.write_text(new, encoding="utf-8")
    if stale:
        verb = "out of date" if args.check else "rewritten"
        print(f"{verb}: {', '.join(stale)}" + (" (run scripts/doc_tables.py)" if args.check else ""))
    return 1 if stale and args.check else 0


if __name__ == "__main__":
    sys.exit(main())
