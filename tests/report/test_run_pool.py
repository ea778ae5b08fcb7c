"""The report's optimisation runs computed ahead in worker processes are the runs computed
one after another in the report's own process: the same result files, bit for bit."""

from __future__ import annotations

import json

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
