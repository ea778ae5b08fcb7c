"""What any peer on the ROS domain can send the suite (issue 15, items 4-6), over DDS
with real processes: a fuzz of malformed requests of both services and of Optimise goals
(every one answered, the nodes alive, a valid request answered exactly as before it),
and the guards: a worker's defaults guarded from peers, control characters refused,
requests bounded by predicted wall time, ``elapsed_s`` without the queue wait, long
fields not echoed in full.

A NUL byte is not among the fuzzed characters: the sender's own type support cuts a
string at it before it is sent (``"form\\x00mcs"`` serialises as ``"form"``), so no
server can see it, let alone refuse it."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from _nodeutil import RosClient, design_msg, nodes  # noqa: F401  (nodes is a fixture)
from test_optimiser_nodes import ACTION

from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.reliability.limit_state import design_reliability

SERVER = "/flexrbo/reliability_1"
GOOD = [2e-5, 0.002, 0.028]
#: requests per kind: 2,000 in all (the issue's count for a fuzz that keeps it true)
N_RELIABILITY, N_DESIGNS, N_GOALS = 900, 850, 250
#: values that make a field of a request malformed (each fuzzed request has one or more)
BAD_NUMBERS = [float("nan"), float("inf"), -float("inf"), -1.0, 0.0, 1e300, -1e-300, 1e6]
BAD_STRINGS = ["sorm", "FORM!", "x" * 5000, "\u00e9\u00e8", "mcs;rm -rf /", "form\x01", "lhs\x7f", "\ud7ff", "is is",
               "linear\x1b[2J", "lumped/field", "../..", "%s%s%n", "{}", "null"]
BAD_COUNTS = [1, 4_000_000_000, 2**32 - 1, 10**9]
BAD_SEEDS = [-2, -7, -(2**62), -(2**63)]


def _bad_design(rng) -> list[float]:
    x = list(GOOD)
    for i in rng.choice(3, size=rng.integers(1, 4), replace=False):
        x[i] = float(rng.choice(BAD_NUMBERS))
    return x


def _reliability_request(rng):
    from flexrbo_interfaces.srv import EvaluateReliability

    kind = rng.integers(6)
    kw = {"design": design_msg(GOOD)}
    if kind == 0:
        kw["design"] = design_msg(_bad_design(rng))
    elif kind == 1:
        kw["method"] = str(rng.choice(BAD_STRINGS))
    elif kind == 2:
        kw["fidelity"] = str(rng.choice(BAD_STRINGS))
    elif kind == 3:
        kw["uncertainty"] = str(rng.choice(BAD_STRINGS))
    elif kind == 4:
        kw.update(method=str(rng.choice(["mcs", "lhs", "is"])), samples=int(rng.choice(BAD_COUNTS)))
    else:
        kw["seed"] = int(rng.choice(BAD_SEEDS))
    return EvaluateReliability.Request(**kw)


def _designs_request(rng):
    from flexrbo_interfaces.srv import EvaluateDesigns

    kind = rng.integers(7)
    kw = {"designs": [design_msg(GOOD)] * int(rng.integers(1, 4))}
    if kind == 0:
        kw["designs"] = kw["designs"] + [design_msg(_bad_design(rng))]
    elif kind == 1:
        kw["designs"] = []
    elif kind == 2:
        kw["quantities"] = ["mass", str(rng.choice(BAD_STRINGS))]
    elif kind == 3:
        kw["sigma_samples"] = int(rng.choice([1, 4_000_000_000]))
    elif kind == 4:
        kw.update(compute_reliability=True, method=str(rng.choice(BAD_STRINGS)))
    elif kind == 5:
        kw["sigma_seed"] = int(rng.choice(BAD_SEEDS))
    else:
        kw.update(compute_reliability=True, method="lhs", samples=200_000, designs=[design_msg(GOOD)] * 30)
    return EvaluateDesigns.Request(**kw)


def _goal(rng):
    from flexrbo_interfaces.action import Optimise

    kind = rng.integers(6)
    kw = {"problem": "II-d", "population": 8, "generations": 2, "no_plots": True}
    if kind == 0:  # (a 5,000-character name: test_a_refused_goal_does_not_echo_a_long_field)
        kw["problem"] = str(rng.choice([b for b in BAD_STRINGS if len(b) < 100] + ["II-z", "IV-a", ""]))
    elif kind == 1:
        kw["population"] = int(rng.choice([1, 2, 3, 4_000_000_000]))
    elif kind == 2:
        kw.update(problem="I-b", min_reliability=float(rng.choice([float("nan"), -0.5, 1.5, float("inf")])))
    elif kind == 3:
        kw["method"] = str(rng.choice(BAD_STRINGS))
    elif kind == 4:
        kw["crossover_prob"] = float(rng.choice([float("nan"), -1.0, 1.5, float("inf")]))
    else:
        kw.update(method="mcs", samples=int(rng.choice(BAD_COUNTS)))
    return Optimise.Goal(**kw)


def _valid(c: RosClient):
    """A valid EvaluateReliability (FORM) and EvaluateDesigns (LHS reliability) answer."""
    from flexrbo_interfaces.srv import EvaluateDesigns, EvaluateReliability

    rel = c.call(c.client(EvaluateReliability, f"{SERVER}/evaluate_reliability"),
                 EvaluateReliability.Request(design=design_msg(GOOD)))
    des = c.call(c.client(EvaluateDesigns, f"{SERVER}/evaluate_designs"),
                 EvaluateDesigns.Request(designs=[design_msg(GOOD)], compute_reliability=True, method="lhs",
                                         samples=2000, seed=3))
    return rel, des


def _wait_all(c: RosClient, futures, timeout: float) -> list:
    assert c.spin_until(lambda: all(f.done() for f in futures), timeout), \
        f"{sum(not f.done() for f in futures)} of {len(futures)} requests unanswered after {timeout:g} s"
    return [f.result() for f in futures]


def _send_goals(c: RosClient, goals) -> list:
    """Each goal in turn (one at a time is the optimiser's rule): its final result."""
    client = c.suite.action_client(30, ACTION)
    results = []
    for goal in goals:
        fut = client.send_goal_async(goal)
        assert c.spin_until(fut.done, 30), "goal neither accepted nor rejected"
        handle = fut.result()
        if not handle.accepted:
            results.append(None)
            continue
        res = handle.get_result_async()
        assert c.spin_until(res.done, 30), f"no result for goal {goal}"
        results.append(res.result().result)
    return results


def test_fuzzed_requests_and_goals_are_all_answered_and_the_nodes_keep_serving(ros_env, nodes, tmp_path):
    rng = np.random.default_rng(15)
    worker = nodes("reliability_node", env=ros_env, name="reliability_1")
    opt = nodes("optimiser_node", env=ros_env, params={"output_root": str(tmp_path)})
    from flexrbo_interfaces.srv import EvaluateDesigns, EvaluateReliability

    with RosClient(ros_env) as c:
        rel_before, des_before = _valid(c)
        assert rel_before.success and des_before.success
        rel = c.client(EvaluateReliability, f"{SERVER}/evaluate_reliability", depth=1000)
        des = c.client(EvaluateDesigns, f"{SERVER}/evaluate_designs", depth=1000)
        t0 = time.monotonic()
        answers = []
        for _ in range(5):  # bursts of 350: within the queues' depth of 1000
            futures = [rel.call_async(_reliability_request(rng)) for _ in range(N_RELIABILITY // 5)]
            futures += [des.call_async(_designs_request(rng)) for _ in range(N_DESIGNS // 5)]
            answers += _wait_all(c, futures, 120)
        goals = _send_goals(c, [_goal(rng) for _ in range(N_GOALS)])
        elapsed = time.monotonic() - t0
        rel_after, des_after = _valid(c)
    print(f"{len(answers)} requests and {len(goals)} goals answered in {elapsed:.1f} s")
    assert len(answers) == N_RELIABILITY + N_DESIGNS and len(goals) == N_GOALS
    assert [a.message for a in answers if a.success] == []
    assert all(a.message and len(a.message) < 400 for a in answers)
    assert all(g is not None and not g.success and g.message and len(g.message) < 400 for g in goals), \
        [g.message if g else "rejected" for g in goals if g is None or g.success][:5]
    # a valid request is answered exactly as before, and as the library answers it
    ref = design_reliability(np.array([GOOD]), ManipulatorParameters())[0]
    assert rel_after.reliability == rel_before.reliability == ref.reliability
    assert rel_after.beta == rel_before.beta and rel_after.model_evaluations == rel_before.model_evaluations
    ref = design_reliability(np.array([GOOD]), ManipulatorParameters(), method="lhs", samples=2000, seed=3)[0]
    assert des_after.objectives[0].reliability == des_before.objectives[0].reliability == ref.reliability
    assert worker.proc.poll() is None and opt.proc.poll() is None
    assert "Traceback" not in worker.output + opt.output


def test_a_refused_goal_does_not_echo_a_long_field(ros_env, nodes, tmp_path):
    from flexrbo_interfaces.action import Optimise

    nodes("optimiser_node", env=ros_env, params={"output_root": str(tmp_path)})
    with RosClient(ros_env) as c:
        (result,) = _send_goals(c, [Optimise.Goal(problem="x" * 5000, population=8, generations=2)])
    print(f"refusal of a 5,000-character problem name: {len(result.message)} characters")
    assert not result.success and len(result.message) < 400


def test_a_peer_cannot_change_what_other_clients_get(ros_env, nodes):
    nodes("reliability_node", env=ros_env, name="reliability_1")
    with RosClient(ros_env) as c:
        before = _valid(c)[0]
        changed = {name: r.successful for name, r in zip(
            ("method", "fidelity", "samples", "seed", "uncertainty", "sigma_samples"),
            (c.set_parameters(SERVER, method="mcs")[0], c.set_parameters(SERVER, fidelity="nonlinear")[0],
             c.set_parameters(SERVER, samples=1000)[0], c.set_parameters(SERVER, seed=9)[0],
             c.set_parameters(SERVER, uncertainty="field")[0], c.set_parameters(SERVER, sigma_samples=3)[0]))}
        print(f"parameters a peer changed: {[k for k, ok in changed.items() if ok]}")
        assert not any(changed.values()), changed
        after = _valid(c)[0]
    assert after.method == before.method == "form" and after.reliability == before.reliability


def test_control_characters_in_strings_are_refused(ros_env, nodes, tmp_path):
    from flexrbo_interfaces.action import Optimise
    from flexrbo_interfaces.srv import EvaluateReliability

    nodes("reliability_node", env=ros_env, name="reliability_1")
    nodes("optimiser_node", env=ros_env, params={"output_root": str(tmp_path)})
    with RosClient(ros_env) as c:
        rel = c.client(EvaluateReliability, f"{SERVER}/evaluate_reliability")
        fields = [{"method": "form\n"}, {"method": "\tlhs"}, {"fidelity": "linear\r"}, {"uncertainty": "lumped\x0b"}]
        answers = [c.call(rel, EvaluateReliability.Request(design=design_msg(GOOD), **kw)) for kw in fields]
        goals = _send_goals(c, [Optimise.Goal(problem=p, population=8, generations=2, no_plots=True)
                                for p in ("II-d\n", "\tII-d")])
    served = [kw for kw, a in zip(fields, answers) if a.success] + [g.message[:20] for g in goals if g and g.success]
    print(f"served despite control characters: {served}")
    assert served == []


def test_a_request_predicted_to_run_for_minutes_is_refused_at_once(ros_env, nodes):
    from flexrbo_interfaces.srv import EvaluateDesigns

    nodes("reliability_node", env=ros_env, name="reliability_1")
    with RosClient(ros_env) as c:
        params = c.all_parameters(SERVER)
        assert "max_request_seconds" in params, sorted(params)
        des = c.client(EvaluateDesigns, f"{SERVER}/evaluate_designs")
        t0 = time.monotonic()
        # 200 designs x MCS 15,000: 3 million model runs, about 2 minutes here
        fut = des.call_async(EvaluateDesigns.Request(designs=[design_msg(GOOD)] * 200, compute_reliability=True,
                                                     method="mcs", samples=15000))
        answered = c.spin_until(fut.done, 20)
        waited = time.monotonic() - t0
        print(f"200 designs x MCS 15,000: {'answered' if answered else 'no answer'} after {waited:.1f} s")
        assert answered and not fut.result().success and "max_request_seconds" in fut.result().message
        refused = c.set_parameters(SERVER, max_request_seconds=1e6)
        assert not refused[0].successful


def test_elapsed_s_of_evaluate_designs_leaves_out_the_queue_wait(ros_env, nodes):
    from flexrbo_interfaces.srv import EvaluateDesigns

    nodes("reliability_node", env=ros_env, name="reliability_1", params={"max_concurrent": 1})
    with RosClient(ros_env) as c:
        des = c.client(EvaluateDesigns, f"{SERVER}/evaluate_designs", depth=100)
        # 20,000 linear model runs each: a few seconds; seeds of their own, so that no answer
        # comes from the worker's cache of answers
        reqs = [EvaluateDesigns.Request(designs=[design_msg(GOOD)] * 10, compute_reliability=True, method="lhs",
                                        samples=2000, seed=k) for k in range(3)]
        t0 = time.monotonic()
        futures = [des.call_async(req) for req in reqs]  # one at a time: the third waits for two
        answers = _wait_all(c, futures, 120)
        total = time.monotonic() - t0
    elapsed = [a.elapsed_s for a in answers]
    print(f"elapsed_s of three queued requests: {[round(e, 2) for e in elapsed]}, all answered in {total:.2f} s")
    assert all(a.success for a in answers)
    assert max(elapsed) < 0.6 * total and max(elapsed) < 2.0 * min(elapsed), (elapsed, total)
    assert math.isclose(sum(elapsed), total, rel_tol=0.5)
