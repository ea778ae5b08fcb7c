"""The report as Markdown (``report.md``): figures referenced as the PNG files beside it."""

from __future__ import annotations

from typing import Iterable

from .document import Block, Figure, Heading, Items, Table, Text


def table(t: Table) -> str:
    """A pipe table (cells' ``|`` escaped), its caption in italics above it."""

    def row(cells) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

    lines = [f"*{t.caption}*", ""] if t.caption else []
    lines += [row(t.header), "|" + "---|" * len(t.header), *(row(r) for r in t.rows)]
    return "\n".join(lines)


def block(b: Block) -> str:
    if isinstance(b, Heading):
        return "#" * b.level + " " + b.text
    if isinstance(b, Text):
        return b.text
    if isinstance(b, Figure):
        return f"![{b.caption}]({b.file})\n\n*{b.caption}*"
    if isinstance(b, Table):
        return table(b)
    if isinstance(b, Items):
        return "\n".join(f"- {i}" for i in b.items)
    raise TypeError(f"not a report block: {b!r}")


def render(blocks: Iterable[Block]) -> str:
    """The blocks as one Markdown document, separated by blank lines."""
    return "\n\n".join(block(b) for b in blocks) + "\n"
