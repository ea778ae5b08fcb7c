"""Assembling the report: its sections in order, the head that cites the paper, the table of
differences, and both renderings (see the package's docstring)."""

from __future__ import annotations

import importlib
import time
from pathlib import Path
from typing import Callable

from flexrbo_ros.atomic import atomic_write_text

from .document import Context, Heading, Items, Scale, Table, Text

#: section name -> the module of this package whose ``section(ctx)`` computes it, in
#: report order (imported when run: the CLI's --help stays light)
SECTIONS: dict[str, str] = {"model": "nominal_response", "kl": "karhunen_loeve", "mcs": "monte_carlo",
                            "table2": "table2", "fig8": "design_space", "optimisation": "optimisation",
                            "readings": "readings"}
#: the sections a report runs unless told: all but the readings study (``--readings``)
DEFAULT_SECTIONS: tuple[str, ...] = tuple(name for name in SECTIONS if name != "readings")
TITLE = "flexrbo_ros: the paper's numerical results from this model"
REPORT_MD = "report.md"
REPORT_HTML = "report.html"


class ReportError(ValueError):
    """A report that cannot be asked for (an unknown section)."""


def check_sections(chosen) -> list[str]:
    chosen = [s.strip() for s in chosen if s.strip()]
    bad = [s for s in chosen if s not in SECTIONS]
    if bad or not chosen:
        raise ReportError(f"unknown section(s) {bad}; choose from {','.join(SECTIONS)}")
    return chosen


def _head(ctx: Context, elapsed_s: float) -> list:
    from . import paper_values as paper
    from .readings import in_effect

    s = ctx.scale
    return [Heading(TITLE, 1),
            Text(f"Reference: \"{paper.TITLE}\", {paper.DOI_URL} (DOI {paper.DOI}). Where the paper is ambiguous this "
                 "model follows the decisions D1-D10 of docs/decisions.md in the repository."),
            Text(in_effect(ctx.params)),
            Text(f"Scale: {s.name}; optimiser population {s.population} x {s.generations} generations, seed {s.seed}; "
                 f"Table 2 MCS {s.mcs_samples} samples per design. Generated in {elapsed_s:.0f} s.")]


def _tail(ctx: Context, omitted: list) -> list:
    rows = [(d.result, d.paper, d.ours, d.why) for d in ctx.differences]
    out = [Heading("Where and why this model differs from the paper"),
           Table(("result", "paper", "this model", "why"), rows, "Differences from the paper and their reasons")
           if rows else Text("(no sections run)")]
    if omitted:
        out += [Heading("Omitted"), Items(tuple(f"{n}: {why}" for n, why in omitted))]
    return out


def _prefetch(ctx: Context, chosen: list[str]) -> None:
    """Let every chosen section that computes ahead (its module's ``prefetch(ctx)``: the
    optimisation runs) start before the first section computes."""
    for name in chosen:
        try:
            start = getattr(importlib.import_module(f"{__package__}.{SECTIONS[name]}"), "prefetch", None)
        except ImportError:  # the section itself reports it
            continue
        if start is not None:
            start(ctx)


def write_report(out, params, scale: Scale, sections=DEFAULT_SECTIONS, note: Callable[[str], None] = lambda line: None
                 ) -> dict[str, Path]:
    """Compute ``sections`` into ``out`` and write report.md and report.html; returns
    their paths. A section whose library piece is missing (ImportError,
    AttributeError) is listed as omitted instead of failing the report."""
    chosen = check_sections(sections)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ctx = Context(out=out, params=params, scale=scale, note=note)
    t_all = time.perf_counter()
    body, omitted, finished = [], [], False
    try:
        _prefetch(ctx, chosen)
        for name in chosen:
            t = time.perf_counter()
            note(f"section {name} ...")
            try:
                body += importlib.import_module(f"{__package__}.{SECTIONS[name]}").section(ctx)
            except (ImportError, AttributeError) as exc:
                omitted.append((name, f"{type(exc).__name__}: {exc}"))
                note(f"section {name} omitted: {exc}")
                continue
            note(f"section {name} done in {time.perf_counter() - t:.1f} s")
        finished = True
    finally:
        if ctx.runs is not None:
            ctx.runs.close(finished)
    from . import html as html_renderer
    from . import markdown as markdown_renderer

    blocks = _head(ctx, time.perf_counter() - t_all) + body + _tail(ctx, omitted)
    paths = {"md": out / REPORT_MD, "html": out / REPORT_HTML}
    atomic_write_text(paths["md"], markdown_renderer.render(blocks))
    atomic_write_text(paths["html"], html_renderer.render(blocks, out, TITLE))
    return paths


__all__ = ["SECTIONS", "DEFAULT_SECTIONS", "Scale", "ReportError", "check_sections", "write_report", "REPORT_MD", "REPORT_HTML"]
