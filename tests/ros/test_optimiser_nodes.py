"""The optimiser node over real DDS: an action run equals the in-process run with the
same seed; two workers share each generation; killing one mid-run loses nothing;
cancel works; a refused goal says why. Small problems (II-d, 10-12 designs, a few
generations) so that the suite fits two shared cores."""

from __future__ import annotations

import json
import os
import re
import signal
import time

from _nodeutil import RosClient, cli_argv, node_argv, nodes  # noqa: F401  (nodes is a fixture)

from flexrbo_ros.optimisation.driver import OptimiserSettings, optimise
from flexrbo_ros.optimisation.evaluation import EvaluationSettings, InProcessEvaluator
from flexrbo_ros.optimisation.output import result_json
from flexrbo_ros.optimisation.problems import problem_spec

ACTION = "/flexrbo/optimiser/optimise"
GENS = 14


def in_process(problem: str, population: int, generations: int, seed: int = 1) -> dict:
    """The in-process run (``flexrbo optimise``) with the same settings."""
    res = optimise(problem_spec(problem), evaluation=EvaluationSettings(), evaluator=InProcessEvaluator(
        problem_spec(problem)), settings=OptimiserSettings(population=population, generations=generations, seed=seed))
    return result_json(res)


def same_run(a: dict, b: dict) -> None:
    for key in ("problem", "status", "feasible", "solutions", "evaluations", "model_runs", "hypervolume"):
        assert a[key] == b[key], key
    strip = lambda h: [{k: v for k, v in r.items() if not k.endswith("_s")} for r in h]  # noqa: E731
    assert strip(a["history"]) == strip(b["history"])
    assert a["settings"]["optimiser"] == b["settings"]["optimiser"]
    assert a["settings"]["evaluation"] == b["settings"]["evaluation"]


def _goal(**kw):
    from flexrbo_interfaces.action import Optimise

    kw.setdefault("seed", 1)
    return Optimise.Goal(**kw)


class _Run:
    """An action goal sent from the test process, with its feedback."""

    def __init__(self, c: RosClient, goal, accepted: bool = True):
        self.c = c
        self.feedback = []
        self.client = c.suite.action_client(30, ACTION)
        fut = self.client.send_goal_async(goal, feedback_callback=lambda m: self.feedback.append(m.feedback))
        assert c.spin_until(fut.done, 30)
        self.handle = fut.result()
        assert self.handle.accepted == accepted
        self.result_future = self.handle.get_result_async() if accepted else None

    def wait_generation(self, g: int, timeout: float = 120) -> None:
        assert self.c.spin_until(lambda: any(f.generation >= g for f in self.feedback) or self.result_future.done(),
                                 timeout)

    def result(self, timeout: float = 300):
        assert self.c.spin_until(self.result_future.done, timeout), "no result"
        r = self.result_future.result()
        return r.status, r.result


def test_action_run_equals_the_in_process_run(ros_env, nodes, tmp_path):
    nodes("reliability_node", env=ros_env, name="reliability_1")
    nodes("optimiser_node", env=ros_env, params={"output_root": str(tmp_path)})
    call = nodes.run(cli_argv("call", "optimise", "--problem", "II-d", "--population", "10", "--generations", "3",
                              "--out", str(tmp_path / "call"), "--json"), env=ros_env, name="call")
    ref = in_process("II-d", 10, 3)
    assert call.wait(timeout=180) == 0, call.output
    got = json.loads(call.output[call.output.index("{"):])
    same_run(got, ref)
    assert (tmp_path / "call" / "result.json").exists() and (tmp_path / "call" / "front.png").exists()
    assert (tmp_path / "call" / "checkpoint.pkl").exists()
    # a fresh run into the same folder replaces that run, and the client is told so
    with RosClient(ros_env) as c:
        status, result = _Run(c, _goal(problem="II-d", population=8, generations=2,
                                       output_dir=str(tmp_path / "call"))).result(timeout=120)
    assert result.success and "removed the results of an earlier run in" in result.message, result.message

    # headless: the same problem from the node's parameters, run once, exit 0
    headless = nodes("optimiser_node", env=ros_env, name="headless", wait=False,
                     params={"problem": "II-d", "population": 10, "generations": 3, "output_root": str(tmp_path),
                             "output_dir": "headless", "no_plots": True})
    assert headless.wait(timeout=180) == 0, headless.output
    same_run(json.loads((tmp_path / "headless" / "result.json").read_text()), ref)

    # an optimiser in another namespace does not use /flexrbo's server (a remapped
    # namespace isolates a suite), unless told to look at the whole graph
    for ns, code in ((None, 1), ("/", 0)):
        params = {"problem": "II-d", "population": 10, "generations": 3, "output_root": str(tmp_path),
                  "output_dir": str(tmp_path / f"ns{code}"),
                  "no_plots": True, "discovery_timeout": 3.0} | ({"server_namespace": ns} if ns else {})
        argv = node_argv("optimiser_node", "elsewhere", params)
        other = nodes.run(argv + ["-r", "__ns:=/team_b"], env=ros_env, name=f"elsewhere{code}")
        assert other.wait(timeout=180) == code, other.output
        if code:
            assert "no flexrbo_interfaces/srv/EvaluateDesigns server found" in other.output, other.output


def test_two_workers_share_generations_and_losing_one_loses_nothing(ros_env, nodes, tmp_path):
    from action_msgs.msg import GoalStatus

    nodes("reliability_node", env=ros_env, name="reliability_1")
    victim = nodes("reliability_node", env=ros_env, name="reliability_2")
    opt = nodes("optimiser_node", env=ros_env, params={"straggler_min_wait": 1.0, "straggler_slack": 3.0,
                                                        "output_root": str(tmp_path)})
    opt.wait_for_line(r"reliability servers \(2\)", timeout=30)  # discovery takes a moment
    with RosClient(ros_env) as c:
        run = _Run(c, _goal(problem="II-d", population=12, generations=GENS, output_dir=""))
        run.wait_generation(2)
        os.kill(victim.proc.pid, signal.SIGKILL)  # no goodbye: its DDS participant lingers
        status, result = run.result()
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    log = opt.output
    shares = re.findall(r"batch (\d+): 12 designs in [0-9.]+ s \(([^)]*)\)", log)
    assert any(who == "reliability_1 6, reliability_2 6" for _, who in shares), log  # generations split in two
    # each batch reports its slowest worker's own time, which is within the batch's wall time
    timed = re.findall(r"batch \d+: 12 designs in ([0-9.]+) s \([^)]*\), slowest worker ([0-9.]+) s", log)
    assert len(timed) == len(shares) and all(0 < float(w) <= float(b) for b, w in timed), log
    assert any("slow on /flexrbo/reliability_2" in line or "reliability_2 failed" in line
               for line in opt.lines), log  # the lost share was sent again
    assert [f.generation for f in run.feedback] == list(range(1, GENS + 1))
    # nothing lost: exactly the in-process run (a design's answer does not depend on its batch)
    same_run(json.loads(result.result_json), in_process("II-d", 12, GENS))
    assert result.evaluations == 12 * GENS and len(result.solutions) > 0
    after = [int(b) for b, who in shares if "reliability_2" not in who]
    assert after and max(after) == GENS, shares  # the later generations on the survivor alone


def test_cancel_and_a_refused_goal(ros_env, nodes, tmp_path):
    from action_msgs.msg import GoalStatus

    nodes("reliability_node", env=ros_env, name="reliability_1")
    opt = nodes("optimiser_node", env=ros_env, params={"output_root": str(tmp_path)})
    blocked = tmp_path / "blocked"
    blocked.write_text("a file where a folder would be")
    with RosClient(ros_env) as c:
        run = _Run(c, _goal(problem="II-d", population=10, generations=200, output_dir=str(tmp_path / "cancel")))
        run.wait_generation(2)
        # one goal at a time: a second one is rejected at once (ros2 action send_goal
        # prints "Goal was rejected"), not accepted and then aborted
        _Run(c, _goal(problem="I-b", population=8, generations=2, output_dir=str(tmp_path / "second")),
             accepted=False)
        fut = run.handle.cancel_goal_async()
        assert c.spin_until(fut.done, 30) and fut.result().goals_canceling
        status, result = run.result(timeout=60)
        assert status == GoalStatus.STATUS_CANCELED and not result.success
        assert "cancelled after" in result.message and (tmp_path / "cancel" / "checkpoint.pkl").exists()
        done = json.loads(result.result_json)
        assert done["status"] == "cancelled" and 2 <= len(done["history"]) < 200

        for goal, reason in ((_goal(problem="II-z"), "unknown problem"),
                             (_goal(problem="II-d", min_reliability=0.5), "no bound"),
                             (_goal(problem="I-b", population=2), "population"),
                             # an output folder it cannot create: a reason, not an empty message
                             (_goal(problem="I-b", population=8, generations=2, output_dir=str(blocked / "sub")),
                              "blocked/sub cannot be created"),
                             # outside its results root: refused, the root not named
                             (_goal(problem="I-b", population=8, generations=2, output_dir="/etc"),
                              "outside the optimiser's results root")):
            status, result = _Run(c, goal).result(timeout=30)
            assert status == GoalStatus.STATUS_ABORTED and not result.success
            assert reason in result.message, result.message
    assert opt.proc.poll() is None
    assert "Traceback" not in opt.output, opt.output


def test_goals_at_the_edges_two_at_once_cancel_at_once_and_shutdown(ros_env, nodes, tmp_path):
    """Two goals sent together: the second is rejected. A goal cancelled before its first
    generation leaves an earlier run's files as they were. After a goal that failed (logged
    at ERROR), stopping the node mid-goal still gives the client its result, and the node
    exits 0 without a traceback (rclpy fixes each log call's severity)."""
    from action_msgs.msg import GoalStatus
    from rclpy.action import ActionClient

    from flexrbo_interfaces.action import Optimise

    nodes("reliability_node", env=ros_env, name="reliability_1")
    opt = nodes("optimiser_node", env=ros_env, params={"output_root": str(tmp_path)})
    earlier = tmp_path / "earlier"
    with RosClient(ros_env) as c:
        status, result = _Run(c, _goal(problem="II-d", population=8, generations=2,
                                       output_dir=str(earlier))).result(timeout=120)
        assert result.success
        before = {p.name: p.read_bytes() for p in earlier.iterdir() if p.is_file()}

        client = ActionClient(c.node, Optimise, ACTION)
        assert c.spin_until(client.server_is_ready, 30)
        futs = [client.send_goal_async(_goal(problem="II-d", population=8, generations=50, output_dir=str(earlier)))
                for _ in range(2)]
        assert c.spin_until(lambda: all(f.done() for f in futs), 30)
        handles = [f.result() for f in futs]
        assert sorted(h.accepted for h in handles) == [False, True]
        first = next(h for h in handles if h.accepted)
        cancel = first.cancel_goal_async()  # at once: before its first generation
        res_fut = first.get_result_async()
        assert c.spin_until(res_fut.done, 60)
        assert res_fut.result().status == GoalStatus.STATUS_CANCELED
        message = res_fut.result().result.message
        if "before its first generation" in message:
            assert {p.name: p.read_bytes() for p in earlier.iterdir() if p.is_file()} == before, message

        status, result = _Run(c, _goal(problem="II-d", population=8, generations=2, resume=True,
                                       output_dir=str(tmp_path / "fresh"))).result(timeout=120)
        assert result.success and "no checkpoint in" in result.message and "started afresh" in result.message
        (tmp_path / "blocked").write_text("a file where a folder would be")
        status, result = _Run(c, _goal(problem="I-b", population=8, generations=2,
                                       output_dir=str(tmp_path / "blocked" / "sub"))).result(timeout=30)
        assert status == GoalStatus.STATUS_ABORTED  # logged at ERROR
        assert f"output_dir {tmp_path / 'blocked' / 'sub'} cannot be created" in result.message, result.message
        run = _Run(c, _goal(problem="II-d", population=10, generations=400, output_dir=str(tmp_path / "stop")))
        run.wait_generation(2)
        opt.proc.send_signal(signal.SIGINT)
        status, result = run.result(timeout=30)
        assert status == GoalStatus.STATUS_ABORTED and not result.success
        assert "shutting down" in result.message, result.message
    assert opt.wait(timeout=30) == 0, opt.output
    assert "Traceback" not in opt.output and "severity" not in opt.output, opt.output


def test_a_headless_run_stopped_by_a_signal_exits_130_and_keeps_its_checkpoint(ros_env, nodes, tmp_path):
    nodes("reliability_node", env=ros_env, name="reliability_1")
    out = tmp_path / "headless"
    run = nodes("optimiser_node", env=ros_env, name="headless", wait=False,
                params={"problem": "II-d", "population": 10, "generations": 400, "output_dir": str(out),
                        "output_root": str(tmp_path),
                        "no_plots": True})
    deadline = time.monotonic() + 120
    while not (out / "checkpoint.pkl").exists():
        assert time.monotonic() < deadline and run.proc.poll() is None, run.output
        time.sleep(0.2)
    run.proc.send_signal(signal.SIGINT)
    assert run.wait(timeout=30) == 130, run.output
    assert "stopped before the run finished; no result written" in run.output and "resume:=true" in run.output
    assert not (out / "result.json").exists()
