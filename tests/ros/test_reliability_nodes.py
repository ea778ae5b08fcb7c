"""The reliability node over real DDS: its answers equal the in-process library's, it
serves concurrent clients, and a flood of bad requests leaves it serving."""

from __future__ import annotations

import json
import math
import time

import numpy as np

from _nodeutil import RosClient, cli_argv, design_msg, nodes  # noqa: F401  (nodes is a fixture)

from flexrbo_ros.model import objectives
from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.reliability.limit_state import design_reliability

DESIGNS = np.array([[2e-5, 0.002, 0.028], [3e-5, 0.0025, 0.027], [1e-5, 0.0028, 0.03]])
SERVER = "/flexrbo/reliability_1"


def test_service_answers_equal_in_process_answers(ros_env, nodes):
    from flexrbo_interfaces.srv import EvaluateDesigns, EvaluateReliability

    from flexrbo_ros import service as cv
    from flexrbo_ros.nodes.rosutil import to_dict

    nodes("reliability_node", env=ros_env, name="reliability_1")
    cli = nodes.run(cli_argv("call", "reliability", "--design", "3e-5", "0.0025", "0.027", "--method", "lhs",
                             "--samples", "3000", "--seed", "7", "--json"), env=ros_env, name="call")
    params = ManipulatorParameters()
    with RosClient(ros_env) as c:
        rel = c.client(EvaluateReliability, f"{SERVER}/evaluate_reliability")
        for method, samples, seed in (("form", 0, 0), ("lhs", 2000, 5), ("is", 500, 1)):
            res = c.call(rel, EvaluateReliability.Request(design=design_msg(DESIGNS[0]), method=method,
                                                          samples=samples, seed=seed, fidelity="linear",
                                                          uncertainty="lumped"))
            assert res.success, res.message
            ref = design_reliability(DESIGNS[:1], params, method=method, samples=samples or None, seed=seed)[0]
            assert res.method == method
            assert res.reliability == ref.reliability and res.beta == ref.beta
            assert res.failure_probability == ref.failure_probability
            assert res.model_evaluations == ref.evaluations and res.converged == ref.converged
            assert list(res.design_point_standard) == list(ref.design_point)
            assert list(res.design_point_physical) == list(ref.design_point_physical)
            assert list(res.design_point_names) == list(ref.physical_names)
            if method != "form":
                assert res.std_error == ref.std_error and list(res.ci95) == list(ref.ci95)
                assert res.coefficient_of_variation == ref.coefficient_of_variation

        des = c.client(EvaluateDesigns, f"{SERVER}/evaluate_designs")
        res = c.call(des, EvaluateDesigns.Request(designs=[design_msg(x) for x in DESIGNS], compute_reliability=True,
                                                  sigma_samples=30, sigma_seed=2, seed=-1))
        assert res.success, res.message
        ref = objectives.evaluate(DESIGNS, params, sigma_samples=30, seed=2).records()
        rel_ref = design_reliability(DESIGNS, params, method="form", seed=0)
        for o, r, rr in zip(res.objectives, ref, rel_ref):
            rec = cv.objectives_record(to_dict(o))
            assert rec.pop("reliability") == rr.reliability and rec.pop("beta") == rr.beta
            assert rec.pop("model_evaluations") == rr.evaluations
            assert rec.pop("reliability_converged") == rr.converged
            assert rec == r

        # what the optimiser asks: some quantities, reliability only of feasible designs
        res = c.call(des, EvaluateDesigns.Request(designs=[design_msg(x) for x in DESIGNS], compute_reliability=True,
                                                  quantities=["actuator_power"], skip_infeasible_reliability=True))
        assert res.success and all(math.isnan(o.mass) for o in res.objectives)
        power = objectives.actuator_power(DESIGNS, params)
        assert [o.actuator_power for o in res.objectives] == list(power)

    # the CLI client prints the keys of `flexrbo reliability --json` with the same values
    assert cli.wait(timeout=60) == 0, cli.output
    got = json.loads(cli.output[cli.output.index("{"):])
    ref = design_reliability(DESIGNS[1:2], params, method="lhs", samples=3000, seed=7)[0]
    assert got["reliability"] == ref.reliability and got["model_evaluations"] == ref.evaluations
    assert got["ci95"] == list(ref.ci95) and got["design"] == list(DESIGNS[1])
    assert got["coefficient_of_variation"] == ref.coefficient_of_variation and got["converged"] == ref.converged


#: the readings of issue 16 other than the defaults, as a worker's model_overrides
READING = ["manoeuvre.drive=prescribed", "uncertainty.correlation=independent"]


def test_a_worker_with_other_readings_answers_as_the_library_with_them(ros_env, nodes):
    from flexrbo_interfaces.srv import EvaluateDesigns, EvaluateReliability

    nodes("reliability_node", env=ros_env, name="reliability_1", overrides=READING)
    params = ManipulatorParameters().override(dict(o.split("=") for o in READING))
    with RosClient(ros_env) as c:
        rel = c.client(EvaluateReliability, f"{SERVER}/evaluate_reliability")
        res = c.call(rel, EvaluateReliability.Request(design=design_msg(DESIGNS[0]), method="form", samples=0,
                                                      seed=0, fidelity="linear", uncertainty="lumped"))
        assert res.success, res.message
        ref = design_reliability(DESIGNS[:1], params, method="form")[0]
        assert res.reliability == ref.reliability and list(res.design_point_standard) == list(ref.design_point)
        assert len(res.design_point_standard) == 3  # three independent inputs, not the default's one
        assert res.reliability != design_reliability(DESIGNS[:1], ManipulatorParameters(), method="form")[0].reliability
        des = c.client(EvaluateDesigns, f"{SERVER}/evaluate_designs")
        res = c.call(des, EvaluateDesigns.Request(designs=[design_msg(x) for x in DESIGNS], compute_reliability=False,
                                                  quantities=["actuator_power"]))
        assert res.success, res.message
        # a prescribed hub's power comes from the torque its motion takes (Eq. 9), per design
        assert [o.actuator_power for o in res.objectives] == list(objectives.actuator_power(DESIGNS, params))


def test_bad_request_flood_leaves_the_node_serving(ros_env, nodes):
    from flexrbo_interfaces.msg import Design
    from flexrbo_interfaces.srv import EvaluateDesigns, EvaluateReliability

    proc = nodes("reliability_node", env=ros_env, name="reliability_1")
    good = DESIGNS[0]
    bad_reliability = [
        dict(design=design_msg([float("nan"), 0.002, 0.028])),
        dict(design=design_msg([2e-5, float("inf"), 0.028])),
        dict(design=design_msg([2e-5, -0.002, 0.028])),
        dict(design=design_msg([0.0, 0.002, 0.028])),
        dict(design=design_msg([2e-5, 0.002, 50.0])),
        dict(design=design_msg([2e-5, 0.002, 1e-300])),  # not physical (was answered with NaN)
        dict(design=design_msg(good), method="sorm"),
        dict(design=design_msg(good), method="x" * 5000),
        dict(design=design_msg(good), fidelity="exact"),
        dict(design=design_msg(good), uncertainty="fuzzy"),
        dict(design=design_msg(good), method="mcs", samples=4_000_000_000),
        dict(design=design_msg(good), method="lhs", samples=1),
        dict(design=design_msg(good), seed=-7),
    ]
    bad_designs = [
        dict(designs=[]),
        dict(designs=[design_msg(good), Design(hub_inertia=-1.0, thickness=0.002, width=0.028)]),
        dict(designs=[design_msg(good)] * 6000),
        dict(designs=[design_msg(good)], quantities=["mass", "colour"]),
        dict(designs=[design_msg(good)], compute_reliability=True, method="lhs", samples=100_000,
             sigma_samples=10) | {"designs": [design_msg(good)] * 100},
        dict(designs=[design_msg(good)], sigma_samples=1),
    ]
    with RosClient(ros_env) as c:
        # a deep client queue: this one client sends ~200 requests at once
        rel = c.client(EvaluateReliability, "/flexrbo/reliability_1/evaluate_reliability", depth=1000)
        des = c.client(EvaluateDesigns, "/flexrbo/reliability_1/evaluate_designs", depth=1000)
        # a long request first: it must not hold up the answers to the others
        long = rel.call_async(EvaluateReliability.Request(design=design_msg(good), method="lhs", samples=150000))
        futures = []
        for _ in range(10):
            futures += [rel.call_async(EvaluateReliability.Request(**kw)) for kw in bad_reliability]
            futures += [des.call_async(EvaluateDesigns.Request(**kw)) for kw in bad_designs]
        t0 = time.monotonic()
        quick = rel.call_async(EvaluateReliability.Request(design=design_msg(good), method="form"))
        assert c.spin_until(lambda: all(f.done() for f in futures) and quick.done(), 60)
        answered = time.monotonic() - t0
        assert not long.done(), "the long request should still be running"
        answers = [f.result() for f in futures]
        assert all(not a.success and a.message for a in answers)
        assert len({a.message for a in answers}) >= len(bad_reliability) + len(bad_designs) - 1
        assert all(len(a.message) < 400 for a in answers)
        assert quick.result().success and answered < 20, answered
        # still serving, still right (the long request still occupies one of the two threads)
        res = c.call(rel, EvaluateReliability.Request(design=design_msg(good)))
        ref = design_reliability(DESIGNS[:1], ManipulatorParameters())[0]
        assert res.success and res.reliability == ref.reliability
        # every parameter readable (ros2 param dump), and a client cannot lift the limits
        params = c.all_parameters("/flexrbo/reliability_1")
        assert list(params["model_overrides"].string_array_value) == []
        assert params["max_samples"].integer_value == 200000
        refused = c.set_parameters("/flexrbo/reliability_1", max_samples=10**9)
        assert not refused[0].successful and "read-only" in refused[0].reason
        # nor change what the others get when they leave a field empty (issue 15)
        refused = c.set_parameters("/flexrbo/reliability_1", samples=1000)
        assert not refused[0].successful and "read-only" in refused[0].reason
    assert proc.proc.poll() is None, proc.output
    assert "Traceback" not in proc.output


def test_two_nodes_of_one_name_are_warned_about(ros_env, nodes):
    """ROS lets two nodes share a name, and both then answer every request: each says so."""
    a = nodes("reliability_node", env=ros_env, name="reliability_1")
    b = nodes("reliability_node", env=ros_env, name="reliability_1")
    for p in (a, b):
        p.wait_for_line(r"2 nodes are named /flexrbo/reliability_1 on this ROS domain", timeout=30)
