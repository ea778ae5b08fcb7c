"""Seeded reproducibility, cancel, and exact resume from the per-generation checkpoint."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from flexrbo_ros.optimisation import OptimiserSettings, optimise
from flexrbo_ros import atomic
from flexrbo_ros.optimisation.checkpoint import load_checkpoint
from flexrbo_ros.optimisation.output import result_json

REPO = Path(__file__).resolve().parents[2]
TIMING = ("elapsed_s", "evaluation_s", "overhead_s")


def _same(a, b):
    """Everything but wall times is identical (bit for bit)."""
    np.testing.assert_array_equal(a.designs, b.designs)
    np.testing.assert_array_equal(a.F, b.F)
    np.testing.assert_array_equal(a.CV, b.CV)
    assert a.solutions == b.solutions
    assert (a.evaluations, a.model_runs) == (b.evaluations, b.model_runs)
    strip = lambda r: [{k: v for k, v in h.to_dict().items() if k not in TIMING} for h in r.history]  # noqa: E731
    assert strip(a) == strip(b)


def _stop_after(n):
    seen = []
    return (lambda rec: seen.append(rec.generation)), (lambda: len(seen) >= n)


def test_same_seed_same_result_and_other_seed_differs():
    s = OptimiserSettings(population=20, generations=15, seed=7)
    a = optimise("I-a", settings=s)
    b = optimise("I-a", settings=s)
    _same(a, b)
    c = optimise("I-a", settings=OptimiserSettings(population=20, generations=15, seed=8))
    assert not np.array_equal(a.designs, c.designs)


def test_seed_is_independent_of_numpy_global_state():
    s = OptimiserSettings(population=12, generations=5, seed=3)
    np.random.seed(1)
    a = optimise("III-h", settings=s)
    np.random.seed(2)
    np.random.random(17)
    b = optimise("III-h", settings=s)
    _same(a, b)


def test_resume_after_cancel_equals_uninterrupted(tmp_path):
    # II-d: the real FORM reliability path, small population
    s = OptimiserSettings(population=10, generations=4, seed=5)
    full = optimise("II-d", settings=s, checkpoint=tmp_path / "full.pkl")
    progress, cancel = _stop_after(2)
    part = optimise("II-d", settings=s, checkpoint=tmp_path / "part.pkl", progress=progress, cancel=cancel)
    assert part.status == "cancelled" and part.history[-1].generation == 2
    resumed = optimise("II-d", settings=s, checkpoint=tmp_path / "part.pkl", resume=True)
    assert resumed.status == "completed" and resumed.resumed
    assert [h.generation for h in resumed.history] == [1, 2, 3, 4]
    _same(full, resumed)
    assert result_json(full)["solutions"] == result_json(resumed)["solutions"]
    # both checkpoints end with the same numpy Generator state
    a, b = (load_checkpoint(tmp_path / n, None)["algorithm"].random_state.bit_generator.state
            for n in ("full.pkl", "part.pkl"))
    assert a == b


def test_resume_after_hard_kill_equals_uninterrupted(tmp_path):
    """SIGKILL right after generation 3's checkpoint, in a child process, then resume."""
    s = dict(population=16, generations=8, seed=11)
    child = textwrap.dedent(f"""
        import os, signal
        from flexrbo_ros.optimisation import OptimiserSettings, optimise
        def progress(rec):
            if rec.generation == 3:
                os.kill(os.getpid(), signal.SIGKILL)
        optimise("I-c", settings=OptimiserSettings(**{s!r}), checkpoint={str(tmp_path / 'ck.pkl')!r}, progress=progress)
    """)
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-c", child], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == -9, proc.stderr
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    resumed = optimise("I-c", settings=OptimiserSettings(**s), checkpoint=tmp_path / "ck.pkl", resume=True)
    assert resumed.resumed and resumed.history[0].generation == 1 and len(resumed.history) == 8
    _same(optimise("I-c", settings=OptimiserSettings(**s)), resumed)


def test_resume_extends_a_finished_run_to_more_generations(tmp_path):
    """A finished 3-generation run resumed with generations=6 ends exactly as an
    uninterrupted 6-generation run (same solutions, history and Generator state); a
    run cancelled after 2 of 4 resumed with 6 does too; fewer than it holds is refused."""
    s6 = OptimiserSettings(population=10, generations=6, seed=3)
    full = optimise("I-c", settings=s6, checkpoint=tmp_path / "full.pkl")
    short = optimise("I-c", settings=OptimiserSettings(population=10, generations=3, seed=3),
                     checkpoint=tmp_path / "ext.pkl")
    assert [h.generation for h in short.history] == [1, 2, 3]
    with pytest.raises(ValueError, match="holds 3 generations; generations must be at least 3, got 2"):
        optimise("I-c", settings=OptimiserSettings(population=10, generations=2, seed=3),
                 checkpoint=tmp_path / "ext.pkl", resume=True)
    same = optimise("I-c", settings=OptimiserSettings(population=10, generations=3, seed=3),
                    checkpoint=tmp_path / "ext.pkl", resume=True)  # nothing left to do
    assert same.resumed and len(same.history) == 3 and result_json(same)["solutions"] == result_json(short)["solutions"]
    extended = optimise("I-c", settings=s6, checkpoint=tmp_path / "ext.pkl", resume=True)
    assert extended.resumed and [h.generation for h in extended.history] == [1, 2, 3, 4, 5, 6]
    _same(full, extended)
    assert result_json(full)["solutions"] == result_json(extended)["solutions"]
    a, b = (load_checkpoint(tmp_path / n, None)["algorithm"].random_state.bit_generator.state
            for n in ("full.pkl", "ext.pkl"))
    assert a == b
    # the checkpoint now belongs to the 6-generation run: resuming it with 6 does nothing more
    again = optimise("I-c", settings=s6, checkpoint=tmp_path / "ext.pkl", resume=True)
    assert len(again.history) == 6 and result_json(again)["solutions"] == result_json(full)["solutions"]

    progress, cancel = _stop_after(2)
    part = optimise("I-c", settings=OptimiserSettings(population=10, generations=4, seed=3),
                    checkpoint=tmp_path / "part.pkl", progress=progress, cancel=cancel)
    assert part.status == "cancelled"
    _same(full, optimise("I-c", settings=s6, checkpoint=tmp_path / "part.pkl", resume=True))


def test_resume_without_a_number_of_generations_keeps_the_checkpoints(tmp_path):
    """A run of 6 generations stopped after 2 and resumed without naming the generations
    ends after its own 6 (not the default 100, nor refused), exactly as uninterrupted; a
    finished run resumed so does nothing more."""
    s6 = OptimiserSettings(population=10, generations=6, seed=3)
    full = optimise("I-c", settings=s6)
    progress, cancel = _stop_after(2)
    optimise("I-c", settings=s6, checkpoint=tmp_path / "ck.pkl", progress=progress, cancel=cancel)
    default = OptimiserSettings(population=10, seed=3)  # generations: the default 100
    resumed = optimise("I-c", settings=default, checkpoint=tmp_path / "ck.pkl", resume=True, resume_generations=True)
    assert [h.generation for h in resumed.history] == [1, 2, 3, 4, 5, 6]
    _same(full, resumed)
    again = optimise("I-c", settings=default, checkpoint=tmp_path / "ck.pkl", resume=True, resume_generations=True)
    assert len(again.history) == 6 and again.solutions == full.solutions


def test_resume_refuses_another_run(tmp_path):
    s = OptimiserSettings(population=8, generations=2, seed=1)
    optimise("I-b", settings=s, checkpoint=tmp_path / "ck.pkl")
    with pytest.raises(ValueError, match=r"different run \(differs in optimiser.seed\)"):
        optimise("I-b", settings=OptimiserSettings(population=8, generations=2, seed=2),
                 checkpoint=tmp_path / "ck.pkl", resume=True)
    with pytest.raises(ValueError, match="problem.min_reliability"):
        optimise("I-b", min_reliability=0.5, settings=s, checkpoint=tmp_path / "ck.pkl", resume=True)
    (tmp_path / "junk.pkl").write_bytes(b"not a pickle")
    with pytest.raises(ValueError, match="is not a flexrbo optimisation checkpoint"):
        optimise("I-b", settings=s, checkpoint=tmp_path / "junk.pkl", resume=True)


class _Payload:
    """Unpickling this runs code: it creates the file ``marker``."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_resume_refuses_a_checkpoint_it_did_not_sign_without_unpickling_it(tmp_path, monkeypatch):
    """A checkpoint path can come from any client (an Optimise goal's output_dir): a forged
    pickle, a signed file altered by one byte, and a checkpoint signed with another user's
    key are all refused, and the forged payload never runs."""
    from flexrbo_ros.optimisation import checkpoint as ck

    s = OptimiserSettings(population=8, generations=2, seed=1)
    marker = tmp_path / "payload_ran"
    forged = tmp_path / "forged.pkl"
    forged.write_bytes(pickle.dumps(_Payload(marker)))
    with pytest.raises(ValueError, match="is not a flexrbo optimisation checkpoint"):
        optimise("I-b", settings=s, checkpoint=forged, resume=True)
    # the same payload behind our header and a made-up signature
    forged.write_bytes(ck._MAGIC + b"\0" * ck._MAC_BYTES + pickle.dumps(_Payload(marker)))
    with pytest.raises(ValueError, match="not signed with this user's key"):
        optimise("I-b", settings=s, checkpoint=forged, resume=True)
    assert not marker.exists()

    good = tmp_path / "good.pkl"
    optimise("I-b", settings=s, checkpoint=good)
    data = bytearray(good.read_bytes())
    data[-5] ^= 1
    (tmp_path / "altered.pkl").write_bytes(bytes(data))
    with pytest.raises(ValueError, match="not signed with this user's key"):
        optimise("I-b", settings=s, checkpoint=tmp_path / "altered.pkl", resume=True)

    monkeypatch.setenv("FLEXRBO_CHECKPOINT_KEY", str(tmp_path / "other_user.key"))
    with pytest.raises(ValueError, match="not signed with this user's key"):
        optimise("I-b", settings=s, checkpoint=good, resume=True)
    optimise("I-b", settings=s, checkpoint=tmp_path / "theirs.pkl")  # makes and uses the other key
    assert (tmp_path / "other_user.key").stat().st_mode & 0o777 == 0o600
    assert load_checkpoint(tmp_path / "theirs.pkl", None)["format"] == ck.CHECKPOINT_FORMAT


def test_resume_without_checkpoint_starts_afresh(tmp_path):
    s = OptimiserSettings(population=8, generations=3, seed=4)
    a = optimise("I-b", settings=s, checkpoint=tmp_path / "none.pkl", resume=True)
    assert not a.resumed
    _same(a, optimise("I-b", settings=s))


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path, monkeypatch):
    p = tmp_path / "f.bin"
    atomic.atomic_write_bytes(p, b"old")
    assert p.stat().st_mode & 0o777 == 0o644  # not mkstemp's 0600

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(atomic.os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        atomic.atomic_write_bytes(p, b"new")
    assert p.read_bytes() == b"old"
    assert [q.name for q in tmp_path.iterdir()] == ["f.bin"]


def test_a_failed_atomic_write_names_the_file_asked_for(tmp_path, monkeypatch):
    """An OS error names the target, never the temporary file (users saw
    '.checkpoint.pkl.4iusyu_q.tmp')."""
    import errno

    p = tmp_path / "checkpoint.pkl"

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(atomic.os, "fsync", full)
    with pytest.raises(OSError) as info:
        atomic.atomic_write_bytes(p, b"x")
    assert str(p) in str(info.value) and ".tmp" not in str(info.value) and info.value.errno == errno.ENOSPC
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(OSError, match=f"cannot write {tmp_path / 'nope' / 'f.bin'}"):
        atomic.atomic_write_bytes(tmp_path / "nope" / "f.bin", b"x")


def _make_key(path, q):
    os.environ["FLEXRBO_CHECKPOINT_KEY"] = str(path)
    from flexrbo_ros.optimisation import checkpoint as ck

    try:
        q.put(ck._key(create=True))
    except Exception as exc:  # reported to the parent
        q.put(repr(exc))


def test_the_key_is_made_once_whole_by_processes_racing_for_it(tmp_path):
    """Four processes making the key at once all get the same whole key (a reader had
    found it empty between its creation and its write: 'too short (0 bytes)')."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    for trial in range(10):
        path, q = tmp_path / f"t{trial}" / "checkpoint.key", ctx.Queue()
        procs = [ctx.Process(target=_make_key, args=(path, q)) for _ in range(4)]
        for p in procs:
            p.start()
        got = [q.get(timeout=60) for _ in procs]
        for p in procs:
            p.join()
        assert all(isinstance(k, bytes) and len(k) == 32 for k in got) and len(set(got)) == 1, got
        assert [f.name for f in path.parent.iterdir()] == ["checkpoint.key"]  # no temporaries left


def test_a_key_others_can_read_or_that_cannot_be_made_is_one_clear_error(tmp_path, monkeypatch):
    from flexrbo_ros.optimisation.checkpoint import CheckpointError

    s = OptimiserSettings(population=8, generations=2, seed=1)
    key = tmp_path / "open.key"
    key.write_bytes(os.urandom(32))
    key.chmod(0o644)
    monkeypatch.setenv("FLEXRBO_CHECKPOINT_KEY", str(key))
    with pytest.raises(CheckpointError, match="must be yours and private"):
        optimise("I-b", settings=s, checkpoint=tmp_path / "a.pkl")
    monkeypatch.setenv("FLEXRBO_CHECKPOINT_KEY", str(tmp_path))  # a folder
    seen = []
    with pytest.raises(CheckpointError, match="checkpoint key .*FLEXRBO_CHECKPOINT_KEY"):
        optimise("I-b", settings=s, checkpoint=tmp_path / "b.pkl", progress=seen.append)
    assert seen == []  # refused before the first generation, not after it


def test_a_checkpoint_written_before_a_parameter_was_added_still_resumes(tmp_path, monkeypatch):
    """A key without hub.frequencies (checkpoints written before that option) counts as
    the default (free): the run resumes and ends as an uninterrupted one."""
    from flexrbo_ros.optimisation import driver

    s = OptimiserSettings(population=10, generations=3, seed=4)
    full = optimise("I-c", settings=s)
    new_key = driver._run_key

    def old_key(*args):
        key = new_key(*args)
        del key["parameters"]["hub"]["frequencies"]
        return key

    monkeypatch.setattr(driver, "_run_key", old_key)  # the run key as the older code wrote it
    progress, cancel = _stop_after(1)
    optimise("I-c", settings=s, checkpoint=tmp_path / "ck.pkl", progress=progress, cancel=cancel)
    monkeypatch.setattr(driver, "_run_key", new_key)
    _same(full, optimise("I-c", settings=s, checkpoint=tmp_path / "ck.pkl", resume=True))
