"""``flexrbo optimise`` and ``flexrbo paper`` end to end (small runs), and their one-line errors."""

from __future__ import annotations

import csv
import json

import pytest

from flexrbo_ros.cli.main import main

REPORTED = ("mass", "actuator_power", "sigma_omega1", "reliability", "static_tip_deflection", "omega1")


def _run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_optimise_json_files_and_resume(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["optimise", "--problem", "I-b", "--population", "10", "--generations", "5", "--seed", "3",
            "--out", str(out), "--json"]
    rc, stdout, err = _run(capsys, *args)
    assert rc == 0, err
    doc = json.loads(stdout)
    assert {"problem", "settings", "solutions", "evaluations", "elapsed_s", "hypervolume"} <= set(doc)
    assert doc["problem"]["name"] == "I-b" and doc["evaluations"] == 50
    assert doc["settings"]["optimiser"]["population"] == 10 and doc["settings"]["algorithm"] == "GA"
    (sol,) = doc["solutions"]
    assert len(sol["design"]) == 3 and all(isinstance(sol[q], float) for q in REPORTED)
    assert set(sol["constraints"]) == {"h1", "h2", "reliability"}
    assert len(doc["hypervolume"]) == 5
    for name in ("result.json", "solutions.csv", "history.csv", "hypervolume.png", "checkpoint.pkl"):
        assert (out / name).is_file(), name
    assert json.loads((out / "result.json").read_text())["solutions"] == doc["solutions"]
    rows = list(csv.DictReader((out / "solutions.csv").open()))
    assert len(rows) == 1 and float(rows[0]["mass"]) == sol["mass"]
    assert rows[0]["imposed_constraints"].split() == sol["imposed_constraints"] and rows[0]["feasible"] in ("0", "1")
    assert len(list(csv.DictReader((out / "history.csv").open()))) == 5
    # a finished run resumed gives the same solutions
    rc, stdout, err = _run(capsys, *args, "--resume")
    assert rc == 0 and json.loads(stdout)["solutions"] == doc["solutions"]
    # also without its --generations: the run's own 5, not the default 100
    rc, stdout, err = _run(capsys, *[a for a in args if a not in ("--generations", "5")], "--resume")
    assert rc == 0 and len(json.loads(stdout)["history"]) == 5 and json.loads(stdout)["solutions"] == doc["solutions"]


def test_a_fresh_run_leaves_nothing_of_an_earlier_one(tmp_path, capsys):
    """A run into a used folder without --resume replaces every file of the earlier run
    (here a different problem, then --no-plots): no stale plot, checkpoint or result."""
    out = tmp_path / "run"
    rc, _, err = _run(capsys, "optimise", "--problem", "II-d", "--population", "8", "--generations", "2",
                      "--out", str(out))
    assert rc == 0, err
    assert (out / "front.png").is_file()
    rc, stdout, err = _run(capsys, "optimise", "--problem", "I-b", "--population", "8", "--generations", "3",
                           "--out", str(out), "--no-plots", "--json")
    assert rc == 0, err
    assert "removed the results of an earlier run" in err
    assert not (out / "front.png").exists() and not (out / "hypervolume.png").exists()
    assert json.loads((out / "result.json").read_text())["problem"]["name"] == "I-b"
    assert len(list(csv.DictReader((out / "history.csv").open()))) == 3


def test_a_run_that_fails_at_its_start_keeps_the_earlier_results(tmp_path, capsys, monkeypatch):
    """Stale files go only once the new run has its first generation: a run refused at
    its start (here an evaluator that fails) leaves the earlier run's results intact."""
    out = tmp_path / "run"
    rc, _, err = _run(capsys, "optimise", "--problem", "I-b", "--population", "8", "--generations", "2",
                      "--out", str(out))
    assert rc == 0, err
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    import flexrbo_ros.optimisation.evaluation as ev

    def refuse(self, X):
        raise ValueError("refused: more samples than this node allows")

    monkeypatch.setattr(ev.InProcessEvaluator, "__call__", refuse)
    rc, _, err = _run(capsys, "optimise", "--problem", "II-d", "--population", "8", "--generations", "2",
                      "--out", str(out))
    assert rc == 2 and "refused" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_runs_with_several_bounds_and_single_runs_replace_each_other(tmp_path, capsys):
    base = ["optimise", "--problem", "I-b", "--population", "8", "--generations", "2", "--out", str(tmp_path)]
    assert _run(capsys, *base)[0] == 0
    assert (tmp_path / "result.json").is_file()
    rc, _, err = _run(capsys, *base, "--min-reliability", "0.1", "0.2")
    assert rc == 0, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["R0.1", "R0.2", "manifest.json", "optima.png"]
    rc, _, err = _run(capsys, *base, "--min-reliability", "0.1", "0.3", "--no-plots")
    assert rc == 0, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["R0.1", "R0.3", "manifest.json"]
    assert _run(capsys, *base)[0] == 0
    assert not any(p.name.startswith("R") for p in tmp_path.iterdir()) and (tmp_path / "result.json").is_file()
    rc, _, err = _run(capsys, *base, "--min-reliability", "0.5", "0.5")
    assert rc == 2 and "must differ" in err


def test_a_damaged_checkpoint_is_named_in_one_line(tmp_path, capsys):
    (tmp_path / "checkpoint.pkl").write_bytes(b"garbage\n")
    rc, _, err = _run(capsys, "optimise", "--problem", "I-b", "--population", "8", "--generations", "2",
                      "--out", str(tmp_path), "--resume")
    assert rc == 2 and err.count("\n") == 1
    assert err.startswith("flexrbo: error: ") and "checkpoint.pkl is not a flexrbo optimisation checkpoint" in err


def test_optimise_several_bounds_writes_fronts(tmp_path, capsys):
    rc, stdout, err = _run(capsys, "optimise", "--problem", "III-h", "--min-reliability", "0", "0.3",
                           "--population", "8", "--generations", "3", "--out", str(tmp_path))
    assert rc == 0, err
    assert "III-h R(l)=0:" in stdout and "III-h R(l)=0.3:" in stdout
    assert (tmp_path / "fronts.png").is_file() and (tmp_path / "R0.3" / "front.png").is_file()


@pytest.mark.parametrize("argv, message", [
    (["--problem", "IV-z"], "unknown problem"),
    (["--problem", "II-d", "--min-reliability", "0.5"], "no bound R(l)"),
    (["--problem", "I-a", "--min-reliability", "1.5"], "[0, 1]"),
    (["--problem", "I-a", "--resume"], "--resume needs --out"),
    (["--problem", "I-a", "--generations", "0"], "--generations: must be between 1 and"),
    (["--problem", "I-a", "--population", "3"], "--population: must be between 4 and"),
    (["--problem", "I-a", "--samples", "100"], "not to form"),
    (["--problem", "I-a", "--reliability-seed", "-1"], "--reliability-seed: must be an integer from 0"),
    (["--problem", "I-a", "--out", __file__], "is a file, not a folder"),
])
def test_optimise_bad_input_is_one_line(capsys, argv, message):
    rc, out, err = _run(capsys, "optimise", *argv)
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("flexrbo: error:") and message in err


def test_paper_reruns_at_another_scale_in_the_same_folder(tmp_path, capsys):
    """The report resumes its runs when it can and runs them afresh when the folder holds
    runs of another scale (it stopped with 'belongs to a different run' after every other
    section had been recomputed)."""
    argv = ["paper", "--out", str(tmp_path), "--quick", "--sections", "optimisation", "--generations", "1"]
    rc, _, err = _run(capsys, *argv, "--population", "6")
    assert rc == 0, err
    rc, _, err = _run(capsys, *argv, "--population", "8")
    assert rc == 0, err
    assert "differs in optimiser.population" in err and "running it afresh" in err
    res = json.loads((tmp_path / "runs" / "II-d" / "result.json").read_text())
    assert res["settings"]["optimiser"]["population"] == 8 and res["evaluations"] == 8
    # the same report again resumes (nothing to redo); after a change of the library code
    # (here its fingerprint) the runs are computed afresh, not shown from the old code
    rc, _, err = _run(capsys, *argv, "--population", "8")
    assert rc == 0 and "afresh" not in err, err
    (tmp_path / "runs" / "II-d" / "code.sha256").write_text("0" * 64 + "\n")
    rc, _, err = _run(capsys, *argv, "--population", "8")
    assert rc == 0 and "computed by other library code; running it afresh" in err, err


def test_paper_report_section(tmp_path, capsys):
    rc, out, err = _run(capsys, "paper", "--out", str(tmp_path), "--quick", "--sections", "kl")
    assert rc == 0, err
    text = (tmp_path / "report.md").read_text()
    assert "## Fig. 5" in text and "## Where and why" in text
    assert (tmp_path / "fig5_kl_eigenpairs.png").is_file()
    rc, out, err = _run(capsys, "paper", "--out", str(tmp_path), "--sections", "nope")
    assert rc == 2 and "unknown section" in err
