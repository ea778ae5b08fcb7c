"""``flexrbo reliability`` and ``flexrbo table2``, in-process through the real entry point."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from scipy.stats import norm

from flexrbo_ros.cli.main import main

DESIGN = ["2e-5", "0.002", "0.029"]  # R about 0.10 with the default model (0.14 with independent inputs)
INDEPENDENT = ["--set", "uncertainty.correlation=independent"]  # D9's three variables


def run_json(capsys, *argv):
    assert main(list(argv) + ["--json"]) == 0
    out = capsys.readouterr().out
    return json.loads(out)


ISSUE_FIELDS = {"reliability", "beta", "failure_probability", "model_evaluations", "converged",
                "design_point", "std_error", "ci95", "elapsed_s", "method"}


@pytest.mark.parametrize("method", ["form", "lhs", "mcs", "is"])
def test_reliability_json_has_the_issue_fields(capsys, method):
    extra = [] if method == "form" else ["--samples", "400"]
    rec = run_json(capsys, "reliability", "--design", *DESIGN, "--method", method, *extra)
    assert ISSUE_FIELDS <= set(rec)
    assert rec["method"] == method and rec["design"] == [2e-5, 0.002, 0.029]
    assert 0.0 <= rec["reliability"] <= 1.0
    assert rec["failure_probability"] == pytest.approx(1.0 - rec["reliability"])
    if method == "form":
        assert rec["reliability"] == pytest.approx(norm.cdf(rec["beta"]))
        assert rec["std_error"] is None and rec["ci95"] is None
        assert rec["converged"] is True and rec["status"] == 0 and rec["model_evaluations"] <= 60
        assert set(rec["design_point_physical"]) == {"youngs_modulus", "density", "tip_mass"}
    else:
        lo, hi = rec["ci95"]
        assert lo <= rec["failure_probability"] <= hi and rec["std_error"] > 0
        assert rec["model_evaluations"] >= 400
    assert rec["elapsed_s"] > 0


def test_overrides_by_set_and_by_params_file_agree_and_act(capsys, tmp_path):
    base = run_json(capsys, "reliability", "--design", *DESIGN)
    looser = run_json(capsys, "reliability", "--design", *DESIGN, "--set", "limits.vibration=0.0011")
    f = tmp_path / "p.yaml"
    f.write_text("limits:\n  vibration: 0.0011\n")
    from_file = run_json(capsys, "reliability", "--design", *DESIGN, "--params", str(f))
    # a 10 % larger admissible vibration: delta is about 6 % below 1 mm at the mean
    # point, so the design goes from mostly failing to mostly safe
    assert base["reliability"] < 0.5 < looser["reliability"]
    for k in ("reliability", "beta", "model_evaluations", "design_point"):
        assert from_file[k] == looser[k]


def test_field_uncertainty_uses_the_kl_variables(capsys):
    rec = run_json(capsys, "reliability", "--design", *DESIGN, "--uncertainty", "field", *INDEPENDENT)
    assert len(rec["design_point"]) == len(rec["variable_names"]) == 33
    assert rec["variable_names"][-1] == "tip_mass"


def test_text_output_is_readable(capsys):
    assert main(["reliability", "--design", *DESIGN]) == 0
    out = capsys.readouterr().out
    for word in ("reliability R_f", "beta", "model_evaluations", "converged", "youngs_modulus"):
        assert word in out


def test_budget_is_reported(capsys):
    rec = run_json(capsys, "reliability", "--design", *DESIGN, "--max-evaluations", "10", *INDEPENDENT)
    assert rec["converged"] is False and rec["model_evaluations"] <= 10
    assert "budget" in rec["message"]


@pytest.mark.parametrize("argv, words", [
    (["reliability", "--design", *DESIGN, "--samples", "100"], "--samples"),
    (["reliability", "--design", *DESIGN, "--method", "lhs", "--samples", "1"], "--samples"),
    (["reliability", "--design", "2e-5", "0", "0.029"], "thickness"),
    (["reliability", "--design", *DESIGN, "--set", "limits.vibration"], "GROUP.NAME=VALUE"),
    (["reliability", "--design", *DESIGN, "--set", "limits.nope=1"], "nope"),
    (["reliability", "--design", *DESIGN, "--params", "/nonexistent/p.yaml"], "No such file"),
    (["reliability", "--design", *DESIGN, "--method", "lhs", "--max-evaluations", "5"], "FORM budget"),
    (["table2", "--samples", "1"], "--samples"),
])
def test_bad_input_is_one_line_on_stderr(capsys, argv, words):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("flexrbo: error: ") and words in err


def test_table2_writes_markdown_and_csv(capsys, tmp_path):
    out = tmp_path / "t2"
    assert main(["table2", "--samples", "600", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| x_d = [I_m1, h, b] |" in text and "median FORM model runs" in text
    md = (out / "table2.md").read_text()
    assert md in text
    with open(out / "table2.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 10
    designs = np.array([[float(r["I_m1"]), float(r["h"]), float(r["b"])] for r in rows])
    np.testing.assert_array_equal(designs[:, 1], [0.0025, 0.002, 0.001, 0.0025, 0.002, 0.001, 0.0025, 0.001, 0.0025, 0.001])
    for r in rows:
        assert int(r["n_mcs"]) == 600 and int(r["n_form"]) > 0
        assert abs(float(r["R_form"]) - float(r["R_mcs"])) == pytest.approx(float(r["abs_diff"]))
        assert float(r["R_mcs_ci95_low"]) <= float(r["R_mcs"]) <= float(r["R_mcs_ci95_high"])
    # the paper's values, read from its Table 2
    assert [float(r["paper_R_mcs"]) for r in rows][:3] == [0.7113, 0.3121, 0.0181]
    assert [int(r["paper_n_form"]) for r in rows][-3:] == [72, 95, 79]


def test_table2_json(capsys):
    rec = run_json(capsys, "table2", "--samples", "200")
    assert len(rec["rows"]) == 10 and rec["files"] is None
    assert rec["summary"]["samples"] == 200 and rec["summary"]["designs"] == 10
