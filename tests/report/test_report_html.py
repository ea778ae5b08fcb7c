"""report.html: one self-contained file that Chromium renders with every figure decoded and
every table of report.md present; built from a small, fast report (Fig. 5 and Table 2 at a
few hundred samples)."""

from __future__ import annotations

import base64
import re

import pytest

from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.report.build import write_report
from flexrbo_ros.report.document import Scale
from flexrbo_ros.report.paper_values import DOI

from ._chromium import MISSING, find_chromium, probe

FIGURE_MD = re.compile(r"!\[[^\]]*\]\(([^)]+)\)")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    paths = write_report(out, ManipulatorParameters(), Scale.of(True, mcs_samples=200), ["kl", "table2"])
    return out, paths["md"].read_text(), paths["html"].read_text()


def md_tables(md: str) -> int:
    """Tables of the Markdown report: their separator rows."""
    return sum(1 for line in md.splitlines() if re.fullmatch(r"\|(---\|)+", line))


def test_every_figure_of_the_markdown_is_embedded_in_the_html(report):
    out, md, page = report
    files = FIGURE_MD.findall(md)
    assert files == ["fig5_kl_eigenpairs.png", "table2.png"]
    for name in files:
        data = (out / name).read_bytes()
        assert data.startswith(b"\x89PNG")
        assert "data:image/png;base64," + base64.b64encode(data).decode() in page
    assert page.count("<img ") == len(files)


def test_the_html_fetches_nothing(report):
    """No script, no stylesheet or image by reference: only data: URIs and links to click."""
    _, _, page = report
    assert "<script" not in page and "<link" not in page and "url(" not in page
    sources = re.findall(r'src="([^"]*)"', page)
    assert len(sources) == page.count("<img ") and all(s.startswith("data:image/png;base64,") for s in sources)
    assert all(h.startswith(("#", "https://doi.org/")) for h in re.findall(r'href="([^"]*)"', page))


def test_the_paper_is_cited_by_title_and_doi_never_by_a_path(report):
    _, md, page = report
    for text in (md, page):
        assert "Reliability-Based Optimization of Flexible Manipulators" in text and DOI in text
        assert "shared/paper" not in text and "beside the repository" not in text


@pytest.fixture(scope="module")
def chromium():
    if find_chromium() is None:
        pytest.skip(MISSING)


def test_chromium_decodes_every_figure_and_shows_every_table(report, chromium, tmp_path):
    out, md, _ = report
    seen = probe(out / "report.html")
    assert [i["title"] for i in seen["images"]] == FIGURE_MD.findall(md)
    assert all(i["decoded"] and i["width"] > 100 for i in seen["images"]), seen["images"]
    assert seen["tables"] == md_tables(md) == 3  # Fig. 5's, Table 2 and the differences
    assert seen["title"].startswith("flexrbo_ros")


def test_the_chromium_probe_sees_a_broken_figure(report, chromium, tmp_path):
    """The check can fail: a figure whose bytes are not a PNG is reported as not decoded."""
    out, _, page = report
    broken = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "data:image/png;base64,AAAA", page, count=1)
    (tmp_path / "broken.html").write_text(broken)
    seen = probe(tmp_path / "broken.html")
    assert [i["decoded"] for i in seen["images"]] == [False, True]
