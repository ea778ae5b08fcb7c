"""The real ``flexrbo paper`` output, all sections at the smallest scale: report.md references
the paper's figures, each exists and is embedded in report.html, and Chromium decodes them."""

from __future__ import annotations

import re

import pytest

from flexrbo_ros.cli.main import main

from ._chromium import MISSING, find_chromium, probe

#: the figures the report must show, one or more per figure of the paper (and Table 2's)
FIGURES = ("fig4a_frequency_convergence.png", "fig4bc_manoeuvre_response.png", "fig4d_frf.png", "fig5_kl_eigenpairs.png",
           "fig6_mcs_convergence.png", "fig7_envelopes.png", "table2.png", "fig8_design_space.png", "fig9_II-d.png",
           "fig9_II-e.png", "fig9_II-f.png", "fig10_III-g.png", "fig10_III-h.png")


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert main(["paper", "--out", str(out), "--quick", "--population", "4", "--generations", "1",
                 "--mcs-samples", "100"]) == 0
    return out


def test_every_figure_the_report_references_exists_and_is_embedded(paper):
    md = (paper / "report.md").read_text()
    page = (paper / "report.html").read_text()
    referenced = tuple(re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md))
    assert referenced == FIGURES
    assert all((paper / name).is_file() for name in referenced)
    assert re.findall(r'<img src="data:image/png;base64,[^"]+" alt="[^"]*" title="([^"]+)"', page) == list(referenced)
    assert "## Omitted" not in md and "## Where and why this model differs from the paper" in md


def test_chromium_decodes_every_figure_of_the_real_report(paper):
    if find_chromium() is None:
        pytest.skip(MISSING)
    seen = probe(paper / "report.html")
    assert [i["title"] for i in seen["images"]] == list(FIGURES)
    assert all(i["decoded"] for i in seen["images"])
    assert seen["tables"] == (paper / "report.md").read_text().count("\n|---|")
