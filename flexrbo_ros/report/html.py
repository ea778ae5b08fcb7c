"""The report as one self-contained HTML file (``report.html``): every figure embedded as a
``data:`` URI, the style inline, no script and no reference to any other file, so it opens
offline in any browser and can be mailed as it is."""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path
from typing import Iterable

from .document import Block, Figure, Heading, Items, Table, Text

STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; max-width: 62rem; margin: 2rem auto;
       padding: 0 1rem; line-height: 1.45; color: #1b1b1b; }
h1 { font-size: 1.7rem; } h2 { margin-top: 2.4rem; border-bottom: 1px solid #ccc; } h3 { margin-top: 1.6rem; }
figure { margin: 1.2rem 0; } figure img { max-width: 100%; height: auto; border: 1px solid #e3e3e3; }
figcaption { font-size: 0.9rem; color: #444; }
table { border-collapse: collapse; margin: 1rem 0; font-size: 0.85rem; }
caption { caption-side: top; text-align: left; font-style: italic; padding-bottom: 0.3rem; }
th, td { border: 1px solid #bbb; padding: 0.25rem 0.5rem; vertical-align: top; }
th { background: #f2f2f2; } tr:nth-child(even) td { background: #fafafa; }
code { background: #f2f2f2; padding: 0 0.2rem; }
nav { background: #f7f7f7; padding: 0.5rem 1rem; border: 1px solid #e3e3e3; }
"""

_CODE = re.compile(r"`([^`]+)`")
_LINK = re.compile(r"(https://[^\s<>\"')]+)")


def inline(text: str) -> str:
    """Escaped text with `code` spans and https links."""
    out = html.escape(text, quote=False)
    out = _CODE.sub(lambda m: f"<code>{m.group(1)}</code>", out)
    return _LINK.sub(lambda m: f'<a href="{m.group(1)}">{m.group(1)}</a>', out)


def slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def data_uri(path: Path) -> str:
    """The PNG file as a data: URI (a missing figure is a one-line error naming it)."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise FileNotFoundError(f"the report's figure {path} is missing") from None
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def table(t: Table) -> str:
    cap = f"<caption>{inline(t.caption)}</caption>" if t.caption else ""
    head = "".join(f"<th>{inline(h)}</th>" for h in t.header)
    body = "".join("<tr>" + "".join(f"<td>{inline(c)}</td>" for c in r) + "</tr>" for r in t.rows)
    return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def block(b: Block, folder: Path) -> str:
    if isinstance(b, Heading):
        return f'<h{b.level} id="{slug(b.text)}">{inline(b.text)}</h{b.level}>'
    if isinstance(b, Text):
        return f"<p>{inline(b.text)}</p>"
    if isinstance(b, Figure):
        alt = html.escape(b.caption)
        return (f'<figure><img src="{data_uri(folder / b.file)}" alt="{alt}" title="{html.escape(b.file)}">'
                f"<figcaption>{inline(b.caption)}</figcaption></figure>")
    if isinstance(b, Table):
        return table(b)
    if isinstance(b, Items):
        return "<ul>" + "".join(f"<li>{inline(i)}</li>" for i in b.items) + "</ul>"
    raise TypeError(f"not a report block: {b!r}")


def contents(blocks: list[Block]) -> str:
    """Links to the sections (level-2 headings)."""
    links = [f'<li><a href="#{slug(b.text)}">{inline(b.text)}</a></li>' for b in blocks
             if isinstance(b, Heading) and b.level == 2]
    return f"<nav><strong>Contents</strong><ul>{''.join(links)}</ul></nav>" if links else ""


def render(blocks: Iterable[Block], folder: Path, title: str) -> str:
    """One HTML document: the figures of ``folder`` embedded, the first heading and the
    blocks up to the first section before the contents."""
    blocks = list(blocks)
    first = next((i for i, b in enumerate(blocks) if isinstance(b, Heading) and b.level == 2), len(blocks))
    parts = [block(b, folder) for b in blocks[:first]] + [contents(blocks)] + [block(b, folder) for b in blocks[first:]]
    body = "\n".join(parts)
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">\n<title>{html.escape(title)}</title>\n'
            f"<style>{STYLE}</style>\n</head>\n<body>\n{body}\n</body>\n</html>\n")
