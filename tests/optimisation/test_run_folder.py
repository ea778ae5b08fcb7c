"""What a run may do to its folder: only its own files, only inside its results root."""

from __future__ import annotations

import json
import os
import stat

import pytest

from flexrbo_ros.optimisation.problems import problem_spec
from flexrbo_ros.optimisation.run import MANIFEST, Run, inside_root, run_bounds
from flexrbo_ros.optimisation.settings import OptimiserSettings

TINY = dict(settings=OptimiserSettings(population=6, generations=2))


def _files(folder) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_a_fresh_run_refuses_result_names_it_did_not_write(tmp_path):
    """A planted result.json (no manifest lists it) is neither overwritten nor removed: the
    run is refused before its first generation and the folder is left as it was."""
    (tmp_path / "result.json").write_text("planted")
    (tmp_path / "checkpoint.pkl").write_bytes(b"planted")
    before = _files(tmp_path)
    with pytest.raises(OSError, match="result.json, checkpoint.pkl, which no flexrbo run wrote there"):
        Run(problem_spec("I-b"), tmp_path).execute(**TINY)
    assert _files(tmp_path) == before


def test_a_fresh_run_replaces_only_what_an_earlier_run_wrote(tmp_path):
    spec = problem_spec("I-b")
    first = Run(spec, tmp_path).execute(**TINY)
    listed = set(json.loads((tmp_path / MANIFEST).read_text())["files"])
    assert listed == {os.path.basename(f) for f in first.files}
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "R0.5").mkdir()
    (tmp_path / "R0.5" / "result.json").write_text("someone's")  # a folder no run wrote
    second = Run(spec, tmp_path, keep_folders=()).execute(**TINY)
    assert any("removed the results of an earlier run" in n for n in second.notes)
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert (tmp_path / "R0.5" / "result.json").read_text() == "someone's"
    assert json.loads((tmp_path / "result.json").read_text())["status"] == "completed"


def test_result_files_follow_the_umask_and_the_checkpoint_is_private(tmp_path):
    old = os.umask(0o027)
    try:
        out = Run(problem_spec("I-b"), tmp_path / "run").execute(**TINY)
    finally:
        os.umask(old)
    modes = {os.path.basename(f): stat.S_IMODE(os.stat(f).st_mode) for f in out.files}
    assert modes.pop("checkpoint.pkl") == 0o600
    assert set(modes.values()) == {0o640}, modes


def test_several_bounds_keep_a_folder_that_no_run_wrote(tmp_path):
    spec = problem_spec("I-b")
    (tmp_path / "R0.9").mkdir()
    (tmp_path / "R0.9" / "data.csv").write_text("someone's")
    run_bounds(spec, [0.1, 0.2], tmp_path, **TINY)
    assert (tmp_path / "R0.9" / "data.csv").read_text() == "someone's"
    run_bounds(spec, [0.1], tmp_path, **TINY)  # one bound: R0.2 was written by a run, and goes
    assert (tmp_path / "R0.2").exists() is False and (tmp_path / "R0.9").exists()


@pytest.mark.parametrize("path", ["..", "../outside", "/etc", "a/../../b", "ok\x00/../..", "line\nbreak"])
def test_paths_out_of_the_results_root_are_refused(tmp_path, path):
    with pytest.raises(ValueError) as err:
        inside_root(tmp_path, path)
    assert str(tmp_path) not in str(err.value)  # the root itself is not named


def test_a_symlink_out_of_the_results_root_is_refused_and_inside_is_fine(tmp_path):
    root = tmp_path / "root"
    root.mkdir()
    (root / "escape").symlink_to(tmp_path)
    with pytest.raises(ValueError, match="outside the optimiser's results root"):
        inside_root(root, "escape/run")
    assert inside_root(root, "runs/II-d") == root / "runs" / "II-d"
    assert inside_root(root, str(root / "abs")) == root / "abs"
    assert inside_root(root, ".") == root
