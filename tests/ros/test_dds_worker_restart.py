"""A worker killed and restarted under its name mid-goal is used again within seconds, from
the batch that finds it back (issue 15, item 2), with real processes over DDS."""

from __future__ import annotations

import os
import re
import signal

import pytest

from _nodeutil import RosClient, node_argv, nodes  # noqa: F401  (nodes is a fixture)
from test_dds_liveness import POP, _log_time, _TimedRun
from test_optimiser_nodes import _goal

pytestmark = pytest.mark.slow

#: [s] from serving again to its first answer to the optimiser, at most
USED_WITHIN = 30.0


def test_a_worker_killed_and_restarted_mid_goal_is_used_again_once_found_back(ros_env, nodes, tmp_path):
    from action_msgs.msg import GoalStatus

    def worker(name: str, spin=None):
        # its served requests are logged at debug level: the evidence that it is used
        p = nodes.run(node_argv("reliability_node", name) + ["--log-level", f"flexrbo.{name}:=debug"], env=ros_env,
                      name=name)
        serving = lambda: any("]: serving " in line for line in p.lines)  # noqa: E731
        assert (spin or (lambda done, t: p.wait_for_line(r"\]: serving ", timeout=t)))(serving, 60), p.output
        return p

    nodes("reliability_node", env=ros_env, name="reliability_1")
    victim = worker("reliability_2")
    opt = nodes("optimiser_node", env=ros_env, params={"straggler_min_wait": 1.0, "straggler_slack": 3.0,
                                                        "output_root": str(tmp_path)})
    opt.wait_for_line(r"reliability servers \(2\)", timeout=30)
    gens = 200  # more than the test waits for: it cancels the goal
    with RosClient(ros_env) as c:
        # LHS with 6,000 samples per design: generations of about a second each
        run = _TimedRun(c, _goal(problem="II-d", population=POP, generations=gens, output_dir="", method="lhs",
                                 samples=6000))
        assert run.generation_reached(2, 120)
        os.kill(victim.proc.pid, signal.SIGKILL)
        assert run.generation_reached(4, 120)  # the survivor took its share over
        back = worker("reliability_2", spin=run.spin_until)  # the goal's feedback keeps arriving meanwhile
        t_serving = next(_log_time(line) for line in back.lines if "]: serving " in line)
        # it answers within USED_WITHIN of serving again: the optimiser's client must match it
        # (DDS discovery, 1-3 s under load) and, if it counted it dead, a probe find it back
        served = lambda: [t for t in map(_log_time, (ln for ln in back.lines if "designs: objectives" in ln)) if t]  # noqa: E731
        assert run.spin_until(lambda: bool(served()) or run.result_future.done(), USED_WITHIN + 10)
        assert not run.result_future.done(), "run ended too soon"
        assert served(), f"the restarted worker answered nothing in the {USED_WITHIN + 10:g} s after it served again"
        print(f"restarted worker: first answer {served()[0] - t_serving:.1f} s after it served again")
        assert served()[0] - t_serving <= USED_WITHIN, "the restarted worker was not used again"
        # a server the optimiser counted dead is used from the batch that finds it back
        found = _batch_back(opt.lines)
        if found is not None:
            assert run.spin_until(lambda: found[0] + 1 in _batches(opt.lines) or run.result_future.done(), 60)
            used = [k for k in (found[0], found[0] + 1) if _batches(opt.lines).get(k, {}).get("reliability_2", 0) > 0]
            assert used, f"the restarted worker was found back in batch {found[0]} but not used in it or the next"
        fut = run.handle.cancel_goal_async()
        assert c.spin_until(fut.done, 30)
        assert run.result(timeout=60)[0] == GoalStatus.STATUS_CANCELED


def _batches(lines) -> dict[int, dict[str, int]]:
    """The optimiser's batch lines: batch number -> designs answered per worker."""
    out = {}
    for line in lines:
        m = re.search(r"batch (\d+): \d+ designs in [\d.]+ s \(([^)]*)\)", line)
        if m:
            out[int(m.group(1))] = {w: int(n) for w, n in (part.rsplit(" ", 1) for part in m.group(2).split(", ") if part)}
    return out


def _batch_back(lines) -> tuple[int, float] | None:
    """(number, log time) of the first batch line that reports reliability_2 back."""
    for line in lines:
        m = re.search(r"batch (\d+): .*reliability_2 back", line)
        if m:
            return int(m.group(1)), _log_time(line)
    return None
