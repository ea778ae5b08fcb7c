"""The report's optimisation runs: computed ahead in worker processes they are the runs
computed one after another in the report's own process (the same result files, bit for
bit), and a run stopped midway resumes from its checkpoint to the same result."""

from __future__ import annotations

import json

import pytest

from flexrbo_ros.model import parallel
from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.report import optimisation
from flexrbo_ros.report.build import write_report
from flexrbo_ros.report.document import Context, Scale
from flexrbo_ros.report.runs import RunPool

SCALE = Scale.of(True, population=6, generations=2)


def _results(out) -> dict:
    found = {}
    for path in sorted(out.glob("runs/**/result.json")):
        r = json.loads(path.read_text())
        found[str(path.relative_to(out))] = {k: r[k] for k in ("solutions", "evaluations", "model_runs", "hypervolume")}
    return found


def test_runs_computed_ahead_in_workers_equal_the_runs_computed_in_turn(tmp_path):
    try:
        parallel.set_threads(1)  # one core: no workers
        write_report(tmp_path / "in_turn", ManipulatorParameters(), SCALE, ["optimisation"])
        parallel.set_threads(2)
        ctx = Context(out=tmp_path / "ahead", params=ManipulatorParameters(), scale=SCALE)
        ctx.out.mkdir()
        optimisation.prefetch(ctx)
        assert isinstance(ctx.runs, RunPool)
        try:
            optimisation.section(ctx)
        finally:
            ctx.runs.close()
    finally:
        parallel.set_threads(None)
    in_turn, ahead = _results(tmp_path / "in_turn"), _results(tmp_path / "ahead")
    assert len(in_turn) == len(optimisation.report_runs()) and ahead == in_turn


def test_a_run_stopped_midway_resumes_from_its_checkpoint_to_the_same_result(tmp_path, monkeypatch):
    from flexrbo_ros.optimisation import driver
    from flexrbo_ros.report.runs import compute_run

    scale = Scale.of(True, population=6, generations=4)
    saves, real = [], driver.save_checkpoint

    def stop_after_two(*args, **kwargs):
        real(*args, **kwargs)
        saves.append(1)
        if len(saves) == 2:
            raise KeyboardInterrupt  # Ctrl-C after the second generation's checkpoint

    monkeypatch.setattr(driver, "save_checkpoint", stop_after_two)
    with pytest.raises(KeyboardInterrupt):
        compute_run(tmp_path / "stopped", ManipulatorParameters(), scale, print, "II-d", None)
    monkeypatch.setattr(driver, "save_checkpoint", real)
    resumed = compute_run(tmp_path / "stopped", ManipulatorParameters(), scale, print, "II-d", None)
    whole = compute_run(tmp_path / "whole", ManipulatorParameters(), scale, print, "II-d", None)
    assert resumed.resumed and not whole.resumed
    assert resumed.solutions == whole.solutions and resumed.model_runs == whole.model_runs
