"""Where an Optimise goal may write (issue 15, item 3), over DDS with real processes.

The optimiser's ``output_root`` parameter (read-only) is the results root: a goal's
``output_dir`` is relative to it, and a goal naming a folder outside it (absolute, ``..``,
a symlink out, a path cut at a NUL byte) or with control characters is refused with
``success: false``, with nothing outside the root touched. A fresh run removes only what
it wrote itself, result files follow the umask and checkpoints are 0600, and a remote
client is told no path outside the root (the refusal of an altered checkpoint named the
signing key's file).

The optimiser runs in a working directory of its own under the test's tmp_path, so that
a relative path today (relative to its working directory) lands there too."""

from __future__ import annotations

import hashlib
import os
import stat

import pytest

from _nodeutil import READY, RosClient, node_argv, nodes  # noqa: F401  (nodes is a fixture)
from test_optimiser_nodes import _goal, _Run

UMASK = 0o027
SMALL = dict(problem="II-d", population=8, generations=2, no_plots=True)


def _tree(top, skip=()) -> dict[str, str]:
    """Every entry under ``top`` (not following symlinks): relative path -> kind and digest."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(top):
        dirnames[:] = [d for d in dirnames if os.path.join(dirpath, d) not in skip]
        for name in dirnames + filenames:
            p = os.path.join(dirpath, name)
            rel = os.path.relpath(p, top)
            if os.path.islink(p):
                out[rel] = "link:" + os.readlink(p)
            elif os.path.isdir(p):
                out[rel] = "dir"
            else:
                with open(p, "rb") as f:
                    out[rel] = "file:" + hashlib.sha256(f.read()).hexdigest()
    return out


def _optimiser(nodes, env, tmp_path, umask: int | None = None):
    """The optimiser with output_root tmp_path/root, in tmp_path/cwd, under ``umask``."""
    root, cwd = tmp_path / "root", tmp_path / "cwd"
    root.mkdir(exist_ok=True)
    cwd.mkdir(exist_ok=True)
    argv = node_argv("optimiser_node", params={"output_root": str(root)})
    if umask is not None:
        argv = ["/bin/sh", "-c", f"umask {umask:03o} && exec \"$@\"", "sh", *argv]
    p = nodes.run(argv, env=env, name="optimiser", cwd=str(cwd))
    p.wait_for_line(READY["optimiser_node"], timeout=60)
    return p, root


def _outside(tmp_path):
    """A folder beside the root with a file of the user's in it."""
    out = tmp_path / "outside"
    out.mkdir(exist_ok=True)
    (out / "notes.txt").write_text("mine\n")
    return out


def test_output_dirs_out_of_the_root_are_refused_and_nothing_outside_is_touched(ros_env, nodes, tmp_path):
    nodes("reliability_node", env=ros_env, name="reliability_1")
    opt, root = _optimiser(nodes, ros_env, tmp_path)
    outside = _outside(tmp_path)
    (root / "link").symlink_to(outside, target_is_directory=True)
    skip = {str(root), str(tmp_path / "ros_log")}
    before = _tree(tmp_path, skip)
    cases = {
        "absolute, outside": str(outside / "run"),
        "dot-dot": "../outside/run",
        "dot-dot inside a path": "a/../../outside/run",
        "symlink out": "link/run",
        "cut at a NUL byte": str(outside) + "\x00/ignored",
        "newline": "run\nname",
        "escape character": "run\x1b[2Jname",
        "tab": "run\tname",
    }
    written, answers = [], {}
    with RosClient(ros_env) as c:
        for what, out in cases.items():
            status, result = _Run(c, _goal(output_dir=out, **SMALL)).result(timeout=120)
            answers[what] = result
            after = _tree(tmp_path, skip)
            written += [f"{what}: {p}" for p in sorted(after) if after[p] != before.get(p) and not p.startswith("cwd")]
            before = after
    in_cwd = sorted(p for p in _tree(tmp_path / "cwd"))
    print(f"{len(written)} entries written or changed outside the root: {written}; in the optimiser's working "
          f"directory: {in_cwd}; goals accepted: {[w for w, r in answers.items() if r.success]}")
    assert [w for w, r in answers.items() if r.success] == [], {w: r.message for w, r in answers.items()}
    assert all(r.message and len(r.message) < 400 and "\n" not in r.message.strip() for r in answers.values())
    assert written == [] and in_cwd == [] and sorted(_tree(outside)) == ["notes.txt"]
    assert opt.proc.poll() is None and "Traceback" not in opt.output


def test_a_relative_output_dir_and_the_root_parameter(ros_env, nodes, tmp_path):
    """What holds today and must stay: a relative output_dir inside the root is served
    (no refusal for a harmless name), and no client can move the root."""
    nodes("reliability_node", env=ros_env, name="reliability_1")
    _, root = _optimiser(nodes, ros_env, tmp_path)
    with RosClient(ros_env) as c:
        status, result = _Run(c, _goal(output_dir=str(root / "plain"), **SMALL)).result(timeout=120)
        assert result.success, result.message
        assert (root / "plain" / "result.json").exists()
        refused = c.set_parameters("/flexrbo/optimiser", output_root=str(tmp_path))
        assert not refused[0].successful and "read-only" in refused[0].reason


def test_a_relative_output_dir_is_under_the_root(ros_env, nodes, tmp_path):
    nodes("reliability_node", env=ros_env, name="reliability_1")
    _, root = _optimiser(nodes, ros_env, tmp_path)
    with RosClient(ros_env) as c:
        status, result = _Run(c, _goal(output_dir="team/a", **SMALL)).result(timeout=120)
    assert result.success, result.message
    assert (root / "team" / "a" / "result.json").exists() and not (tmp_path / "cwd" / "team").exists()
    assert all(os.path.realpath(f).startswith(str(root) + os.sep) for f in result.output_files), result.output_files


def _plant(folder) -> dict[str, str]:
    """Files of the result names that no run wrote, and a bound folder: their digests."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("result.json", "solutions.csv", "front.png", "hypervolume.png", "checkpoint.pkl"):
        (folder / name).write_bytes(f"planted {name}\n".encode())
    (folder / "R0.5").mkdir()
    (folder / "R0.5" / "result.json").write_text("planted bound\n")
    os.chmod(folder / "result.json", 0o600)
    return _tree(folder)


def test_planted_files_survive_a_fresh_run(ros_env, nodes, tmp_path):
    nodes("reliability_node", env=ros_env, name="reliability_1")
    _, root = _optimiser(nodes, ros_env, tmp_path)
    planted = _plant(root / "planted")
    with RosClient(ros_env) as c:
        _Run(c, _goal(output_dir=str(root / "planted"), **SMALL)).result(timeout=120)
    after = _tree(root / "planted")
    lost = sorted(k for k, v in planted.items() if after.get(k) != v)
    print(f"planted files removed or changed by a fresh run: {lost}")
    assert lost == []
    assert stat.S_IMODE(os.stat(root / "planted" / "result.json").st_mode) == 0o600


def test_result_files_follow_the_umask_and_checkpoints_are_private(ros_env, nodes, tmp_path):
    nodes("reliability_node", env=ros_env, name="reliability_1")
    _, root = _optimiser(nodes, ros_env, tmp_path, umask=UMASK)
    with RosClient(ros_env) as c:
        status, own = _Run(c, _goal(output_dir=str(root / "own"), **SMALL)).result(timeout=120)
    assert own.success, own.message
    modes = {os.path.basename(f): stat.S_IMODE(os.stat(f).st_mode) for f in own.output_files}
    print(f"modes under umask {UMASK:03o}: { {k: oct(v) for k, v in modes.items()} }")
    assert modes.pop("checkpoint.pkl") == 0o600
    assert modes and all(m == 0o666 & ~UMASK for m in modes.values()), modes


def test_an_altered_checkpoint_is_refused_without_naming_the_key(ros_env, nodes, tmp_path):
    nodes("reliability_node", env=ros_env, name="reliability_1")
    _, root = _optimiser(nodes, ros_env, tmp_path)
    out = root / "altered"
    with RosClient(ros_env) as c:
        status, result = _Run(c, _goal(output_dir=str(out), **SMALL)).result(timeout=120)
        assert result.success, result.message
        data = bytearray((out / "checkpoint.pkl").read_bytes())
        data[-1] ^= 0xFF  # one bit pattern changed: the signature no longer verifies
        (out / "checkpoint.pkl").write_bytes(bytes(data))
        status, result = _Run(c, _goal(output_dir=str(out), resume=True, **SMALL)).result(timeout=120)
    assert not result.success and "checkpoint" in result.message, result.message
    key = os.environ["FLEXRBO_CHECKPOINT_KEY"]  # tests/conftest.py: a key of this test run
    print(f"refusal of an altered checkpoint: {result.message!r}")
    assert os.path.dirname(key) not in result.message and "FLEXRBO_CHECKPOINT_KEY" not in result.message
