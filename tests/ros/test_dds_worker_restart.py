"""A worker killed and restarted under its name mid-goal is used again within two
generations (issue 15, item 2), with real processes over DDS."""

from __future__ import annotations

import os
import signal

import pytest

from _nodeutil import RosClient, node_argv, nodes  # noqa: F401  (nodes is a fixture)
from test_dds_liveness import POP, _log_time, _TimedRun
from test_optimiser_nodes import _goal

pytestmark = pytest.mark.slow


def test_a_worker_killed_and_restarted_mid_goal_is_used_again_within_two_generations(ros_env, nodes, tmp_path):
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
    gens = 40
    with RosClient(ros_env) as c:
        # LHS with 2,000 samples per design: generations of a few seconds, longer than a
        # restarted worker takes to be discovered (1-2 s here)
        run = _TimedRun(c, _goal(problem="II-d", population=POP, generations=gens, output_dir="", method="lhs",
                                 samples=2000))
        assert run.generation_reached(2, 120)
        os.kill(victim.proc.pid, signal.SIGKILL)
        assert run.generation_reached(4, 120)  # the survivor took its share over
        back = worker("reliability_2", spin=run.spin_until)  # the goal's feedback keeps arriving meanwhile
        t_back = next(_log_time(line) for line in back.lines if "]: serving " in line)
        # generation g_back + 1 was under way when it came back; g_back + 2 and g_back + 3
        # are the two that start after it
        g_back = max(f.generation for t, f in run.arrivals if t <= t_back)
        assert run.generation_reached(g_back + 3, 120) and not run.result_future.done(), "run ended too soon"
        t_due = next(t for t, f in run.arrivals if f.generation >= g_back + 3)
        served = [t for t in map(_log_time, (ln for ln in back.lines if "designs: objectives" in ln)) if t]
        print(f"restarted worker: first answer {served[0] - t_back:.1f} s after it served again" if served
              else f"restarted worker: no answer in the {t_due - t_back:.1f} s (2 generations) after it served again")
        assert served and served[0] <= t_due, f"the restarted worker answered nothing up to generation {g_back + 3}"
        fut = run.handle.cancel_goal_async()
        assert c.spin_until(fut.done, 30)
        assert run.result(timeout=60)[0] == GoalStatus.STATUS_CANCELED
