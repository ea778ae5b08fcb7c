"""Liveness of the optimiser's workers, told from the graph (issue 15, item 1), with
real processes over DDS: both workers killed mid-goal. A small problem (II-d, 12
designs); the wait after the kill is bounded by the issue's 60 s. The helpers here
serve test_dds_worker_restart.py (item 2) too."""

from __future__ import annotations

import json
import os
import re
import signal
import time

import pytest

from _nodeutil import RosClient, nodes  # noqa: F401  (nodes is a fixture)
from test_optimiser_nodes import _goal, _Run, in_process, same_run

pytestmark = pytest.mark.slow

GENS = 12
POP = 12
#: [s] the issue's bound: a goal whose last worker is gone fails within this
LAST_WORKER_BOUND = 60.0
#: [s] at most this long between two feedback messages while a goal waits for a worker
FEEDBACK_GAP = 15.0


def _feedback_texts(fb) -> list[str]:
    """The string fields of an Optimise feedback message (what it says it waits for)."""
    return [getattr(fb, name) for name, kind in fb.get_fields_and_field_types().items() if kind == "string"]


class _Stamped(list):
    """Feedback messages with their arrival times [s since the epoch, as the nodes' log
    lines are stamped] in ``times``."""

    def __init__(self, items=()):
        super().__init__(items)
        self.times = [time.time()] * len(self)

    def append(self, item) -> None:
        super().append(item)
        self.times.append(time.time())


class _TimedRun(_Run):
    """A goal whose feedback is stamped on arrival (the client spins all the while)."""

    def __init__(self, c: RosClient, goal):
        super().__init__(c, goal)
        self.feedback = _Stamped(self.feedback)  # the feedback callback appends to self.feedback

    @property
    def arrivals(self) -> list[tuple[float, object]]:
        return list(zip(self.feedback.times, self.feedback))

    def spin_until(self, done, timeout: float) -> bool:
        return self.c.spin_until(done, timeout)

    def generation_reached(self, g: int, timeout: float) -> bool:
        return self.spin_until(lambda: any(f.generation >= g for f in self.feedback) or self.result_future.done(),
                               timeout)


def test_both_workers_killed_the_goal_fails_within_60_s_and_resumes_bit_identically(ros_env, nodes, tmp_path):
    from action_msgs.msg import GoalStatus

    workers = [nodes("reliability_node", env=ros_env, name=f"reliability_{k}") for k in (1, 2)]
    opt = nodes("optimiser_node", env=ros_env, params={"output_root": str(tmp_path)})
    opt.wait_for_line(r"reliability servers \(2\)", timeout=30)
    out = tmp_path / "both"
    with RosClient(ros_env) as c:
        run = _TimedRun(c, _goal(problem="II-d", population=POP, generations=GENS, output_dir=str(out)))
        assert run.generation_reached(2, 120)
        for w in workers:
            os.kill(w.proc.pid, signal.SIGKILL)  # no goodbye: their DDS participants linger
        t_kill = time.time()
        done = run.spin_until(run.result_future.done, LAST_WORKER_BOUND + 5.0)
        waited = time.time() - t_kill
        print(f"both workers killed: result after {waited:.1f} s" if done else
              f"both workers killed: no result within {waited:.1f} s")
        assert done and waited <= LAST_WORKER_BOUND, f"no result {waited:.0f} s after the last worker was killed"
        r = run.result_future.result()
        assert r.status == GoalStatus.STATUS_ABORTED and not r.result.success
        assert "reliability server" in r.result.message and "resume" in r.result.message, r.result.message
        assert (out / "checkpoint.pkl").exists()
        # feedback kept flowing while it waited, saying what for
        after = [(t, f) for t, f in run.arrivals if t > t_kill]
        times = [t_kill] + [t for t, _ in after] + [t_kill + waited]
        assert max(b - a for a, b in zip(times, times[1:])) <= FEEDBACK_GAP, times
        assert any("wait" in s and "server" in s for _, f in after for s in _feedback_texts(f)), after

        # new workers: the run resumes from its checkpoint and equals the uninterrupted run
        for k in (3, 4):
            nodes("reliability_node", env=ros_env, name=f"reliability_{k}")
        status, result = _Run(c, _goal(problem="II-d", population=POP, generations=GENS, output_dir=str(out),
                                       resume=True)).result(timeout=180)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    same_run(json.loads(result.result_json), in_process("II-d", POP, GENS))


def _log_time(line: str) -> float | None:
    """The wall-clock time [s since the epoch] of an rcl console line ``[LEVEL] [t] ...``."""
    m = re.match(r"\[\w+\] \[(\d+\.\d+)\]", line)
    return float(m.group(1)) if m else None
