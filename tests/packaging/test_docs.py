"""The docs against the code: the generated tables of docs/ros.md and docs/cli.md are
current, every command, interface and parameter section has its table, every JSON field
the commands print and every reliability status is described, every link of README.md
and docs/ resolves inside the repository, the README's Python example runs, and the paper
is cited by its DOI, never by a path outside the repository."""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import io
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
CLI_DOC = ROOT / "docs" / "cli.md"


def _doc_tables():
    spec = importlib.util.spec_from_file_location("doc_tables", ROOT / "scripts" / "doc_tables.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("doc", _doc_tables().DOCS)
def test_generated_parts_are_current(doc):
    text = (ROOT / doc).read_text(encoding="utf-8")
    assert _doc_tables().render(text) == text, f"{doc} is out of date: run .venv/bin/python scripts/doc_tables.py"


def test_every_interface_parameter_section_and_command_has_its_table():
    from flexrbo_ros.cli.main import COMMANDS
    from flexrbo_ros.service.declarations import CONFIG_SECTIONS

    tables = _doc_tables()
    ros = set(tables.regions((ROOT / "docs" / "ros.md").read_text(encoding="utf-8")))
    interfaces = {str(p.relative_to(ROOT / "msg_defs")) for p in (ROOT / "msg_defs").glob("*/*.*")}
    assert {f"interface {i}" for i in interfaces} <= ros
    assert {f"parameters {s}" for s in ["/**", *CONFIG_SECTIONS]} <= ros
    targets = next(a for a in tables._command("call")._actions if isinstance(a, argparse._SubParsersAction)).choices
    commands = [c for c in COMMANDS if c != "call"] + [f"call {t}" for t in targets if t != "reset"]
    cli = set(tables.regions(CLI_DOC.read_text(encoding="utf-8")))
    assert {f"flags {c}" for c in commands} <= cli
    assert "model parameters" in cli


def _keys(obj, out: set[str]) -> set[str]:
    """Every key of ``obj``'s dicts, at any depth (the keys of ``parameters`` are the model's)."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.add(k)
            if k != "parameters":
                _keys(v, out)
    elif isinstance(obj, list):
        for v in obj:
            _keys(v, out)
    return out


def _json_of(argv: list[str]):
    from flexrbo_ros.cli.main import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(argv) == 0
    return json.loads(buf.getvalue())


def test_every_json_field_the_commands_print_is_described(tmp_path):
    design = ["--design", "2e-5", "0.0025", "0.029"]
    outputs = [
        _json_of(["evaluate", *design, "--json"]),
        _json_of(["reliability", *design, "--json"]),
        _json_of(["reliability", *design, "--method", "lhs", "--samples", "300", "--json"]),
        _json_of(["simulate", *design, "--samples", "2", "--fidelity", "linear", "--no-plots", "--out",
                  str(tmp_path / "sim"), "--json"]),
        _json_of(["table2", "--samples", "50", "--json"]),
        _json_of(["optimise", "--problem", "I-b", "--population", "4", "--generations", "2", "--json"]),
    ]
    text = CLI_DOC.read_text(encoding="utf-8") + (ROOT / "docs" / "outputs.md").read_text(encoding="utf-8")
    missing = sorted(k for k in set().union(*(_keys(o, set()) for o in outputs)) if f"`{k}`" not in text)
    assert not missing, f"docs/cli.md (and the columns of docs/outputs.md) do not describe the JSON fields {missing}"


def test_every_reliability_status_is_described():
    from flexrbo_ros.reliability.status import FormStatus, SamplingStatus

    section = CLI_DOC.read_text(encoding="utf-8").split("### Reliability status codes", 1)[1].split("\n## ", 1)[0]
    rows = {int(m.group(1)): m.group(0) for m in re.finditer(r"^\| (\d+) \|.*$", section, re.M)}
    for status in [*FormStatus, *SamplingStatus]:
        assert f"`{status.name}`" in rows.get(int(status), ""), f"status {int(status)} {status.name}"


def _anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation but '-' and '_' dropped, spaces as '-'."""
    text = heading.strip().lower().replace("`", "")
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = re.sub(r"^```.*?^```", "", path.read_text(encoding="utf-8"), flags=re.M | re.S)
    return {_anchor(h) for h in re.findall(r"^#+ (.+)$", text, re.M)}


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_links_resolve_inside_the_repository(doc):
    text = re.sub(r"^```.*?^```", "", doc.read_text(encoding="utf-8"), flags=re.M | re.S)
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"https?://", target):
            continue
        file, _, anchor = target.partition("#")
        path = (doc.parent / file).resolve() if file else doc
        assert path.is_relative_to(ROOT) and path.exists(), f"{doc.name}: link {target} leads nowhere in the repository"
        if anchor and path.suffix == ".md":
            assert anchor in _anchors(path), f"{doc.name}: link {target}: no such heading in {path.name}"


def test_the_paper_is_cited_by_doi_and_never_by_a_path_outside_the_repository():
    from flexrbo_ros.report.paper_values import DOI

    for name in ("README.md", "docs/model.md", "docs/decisions.md"):
        assert DOI in (ROOT / name).read_text(encoding="utf-8"), f"{name} does not cite the paper's DOI"
    sources = DOCS + [p for sub in ("flexrbo_ros", "scripts", "bench", "launch", "config")
                      for p in (ROOT / sub).rglob("*") if p.suffix in (".py", ".md", ".yaml", ".sh")]
    for path in sources:
        text = path.read_text(encoding="utf-8")
        for pattern in (r"\.\./shared", r"\.\./paper/", r"beside (the|this) repository", r"/work/shared"):
            assert not re.search(pattern, text), f"{path.relative_to(ROOT)} points outside the repository ({pattern})"


def test_the_readme_python_example_runs():
    code = (ROOT / "README.md").read_text(encoding="utf-8").split("```python\n", 1)[1].split("```", 1)[0]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    assert "I-b R(l)=0.33: completed" in out.getvalue()
