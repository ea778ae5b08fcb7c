"""The report's readings section (issue 16): opt-in, every study table present beside the
paper's values, the reading in effect named in every report."""

from __future__ import annotations

import re

import pytest

from flexrbo_ros.cli.main import build_parser
from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.report.build import DEFAULT_SECTIONS, SECTIONS, write_report
from flexrbo_ros.report.document import Scale
from flexrbo_ros.study import readings as study

#: two readings that differ in the one option the default changed: a study in seconds
TWO = (study.PREVIOUS, study.Reading.of())


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setattr(study, "all_readings", lambda: TWO)
    try:
        out = tmp_path_factory.mktemp("readings")
        paths = write_report(out, ManipulatorParameters(), Scale.of(True, population=4, generations=1, mcs_samples=200),
                             ["readings"])
    finally:
        mp.undo()
    return paths["md"].read_text(), paths["html"].read_text()


def test_the_readings_study_is_opt_in():
    assert "readings" in SECTIONS and "readings" not in DEFAULT_SECTIONS
    args = build_parser().parse_args(["paper", "--out", "x", "--readings"])
    assert args.readings and "readings" not in args.sections.split(",")


def test_the_section_has_every_study_table_with_the_papers_values(report):
    md, html = report
    for title in ("Summary (distances", "Table 2: R_f by MCS", "Fig. 4: natural frequencies",
                  "Table 4 at the paper's designs", "Table 4 optimised"):
        assert title in md and title in html
    # the paper's printed values stand beside the model's: Table 2's first R_f, Fig. 4's omega_1
    assert f"{study.PAPER_MCS[0]:.4f}" in md and f"{study.OMEGA[0]:.2f}" in md
    for reading in TWO:
        assert "/".join((reading.drive, reading.correlation, reading.hub, reading.window)) in md
    # the nearest named is the smallest overall distance of the summary's well-posed and
    # consistent rows (read back from the table the section printed)
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in md.splitlines()
            if line.startswith("| feedforward/")]
    summary = [r for r in rows if len(r) == 10]
    ok = {r[0]: float(r[9]) for r in summary if r[3] == "yes" and r[4] == "0"}
    m = re.search(r"Nearest well-posed reading consistent with Table 4's optima: (.+?) \(overall distance ([\d.]+)\)", md)
    assert ok and m, md
    assert float(m.group(2)) == min(ok.values())
    assert "/".join(m.group(1).replace(" hub", "").split(", ")) == min(ok, key=ok.get)


def test_every_report_names_the_reading_in_effect_and_why(report):
    md, _ = report
    r = study.Reading.of()
    assert f"uncertainty.correlation = {r.correlation}" in md and f"manoeuvre.drive = {r.drive}" in md
    assert "nearest the paper's printed numbers" in md
