"""Load on a running suite (issue 15): 8 clients x 100 calls over real DDS.

The suite as ``flexrbo up --workers 2`` starts it (simulator, reliability_1,
reliability_2, optimiser; :class:`flexrbo_ros.cli.up.Suite`) in a private ROS domain
with discovery on localhost; then 8 client processes (this file with ``--client K``),
each its own DDS participant, send 100 calls one after another: EvaluateReliability
(FORM, or LHS with 500 samples) and EvaluateDesigns (3 designs, every quantity and the
FORM reliability), to reliability_1 or reliability_2, designs drawn inside the
Table 6 bounds from ``numpy.random.default_rng([seed, client])``.

Counted: answers; lost (no answer within ``--timeout`` s, or the call failed); wrong
(an answer that differs from the in-process library's for the same request, computed
after the load by the node's own conversions and library calls
(:mod:`flexrbo_ros.nodes.backend`), compared field by field except the timings and the
timing text); latency p50/p95 from each call's send to its answer, per service and
overall. Exit status 1 when an answer is lost or wrong.

Usage: ``.venv/bin/python bench/bench_load.py [--clients 8] [--calls 100] [--timeout 120]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

SEED = 15
LOWER, UPPER = np.array([5e-6, 0.001, 0.025]), np.array([5e-5, 0.003, 0.030])  # Table 6 bounds
SERVERS = ("/flexrbo/reliability_1", "/flexrbo/reliability_2")


def call_specs(client: int, calls: int) -> list[dict]:
    """The calls of client ``client``: service, server and request fields (plain data)."""
    rng = np.random.default_rng([SEED, client])
    out = []
    for _ in range(calls):
        server = SERVERS[int(rng.integers(len(SERVERS)))]
        kind = rng.random()
        if kind < 0.6:
            x = (LOWER + rng.random(3) * (UPPER - LOWER)).tolist()
            fields = {"design": x, "method": "form"} if kind < 0.4 else \
                {"design": x, "method": "lhs", "samples": 500, "seed": int(rng.integers(1000))}
            out.append({"service": "evaluate_reliability", "server": server, "fields": fields})
        else:
            X = (LOWER + rng.random((3, 3)) * (UPPER - LOWER)).tolist()
            out.append({"service": "evaluate_designs", "server": server,
                        "fields": {"designs": X, "compute_reliability": True, "method": "form"}})
    return out


def _request(spec: dict):
    from flexrbo_interfaces.msg import Design
    from flexrbo_interfaces.srv import EvaluateDesigns, EvaluateReliability

    f = dict(spec["fields"])
    design = lambda x: Design(hub_inertia=x[0], thickness=x[1], width=x[2])  # noqa: E731
    if spec["service"] == "evaluate_reliability":
        return EvaluateReliability.Request(**{**f, "design": design(f["design"])})
    return EvaluateDesigns.Request(**{**f, "designs": [design(x) for x in f["designs"]]})


def client_main(client: int, calls: int, timeout: float) -> int:
    """One client: its calls in turn, one JSON line per call on stdout."""
    import rclpy
    from rclpy.node import Node

    from flexrbo_interfaces.srv import EvaluateDesigns, EvaluateReliability
    from flexrbo_ros.nodes.rosutil import to_dict

    rclpy.init()
    node = Node(f"bench_load_{client}", namespace="/flexrbo")
    types = {"evaluate_reliability": EvaluateReliability, "evaluate_designs": EvaluateDesigns}
    clients = {}
    try:
        for i, spec in enumerate(call_specs(client, calls)):
            name = f"{spec['server']}/{spec['service']}"
            if name not in clients:
                clients[name] = node.create_client(types[spec["service"]], name)
                clients[name].wait_for_service(timeout_sec=30.0)
            t = time.perf_counter()
            fut = clients[name].call_async(_request(spec))
            rclpy.spin_until_future_complete(node, fut, timeout_sec=timeout)
            latency = time.perf_counter() - t
            answer = to_dict(fut.result()) if fut.done() and fut.exception() is None else None
            print(json.dumps({"client": client, "i": i, "latency_s": latency, "answer": answer}), flush=True)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    return 0


def reference(spec: dict, params) -> dict:
    """The in-process answer's fields for a call (the node's own conversions and library calls)."""
    from flexrbo_interfaces.msg import Objectives
    from flexrbo_ros.nodes import backend
    from flexrbo_ros.nodes import conversions as cv
    from flexrbo_ros.nodes.rosutil import fill, to_dict

    f = spec["fields"]
    if spec["service"] == "evaluate_reliability":
        q = cv.reliability_query([f["design"]], f["method"], f.get("samples", 0), f.get("seed", -1), params=params)
        return backend.evaluate_reliability(q, params)
    q = cv.designs_query(f["designs"], True, f["method"], params=params)
    return {"success": True, "objectives": [to_dict(fill(Objectives(), r)) for r in backend.evaluate_designs(q, params)]}


def same(answer: dict, ref: dict) -> bool:
    """Equal in every field but the timings (NaN equals NaN: compared as JSON text)."""
    drop = {"elapsed_s", "message"}
    a = {k: v for k, v in answer.items() if k not in drop}
    b = {k: v for k, v in ref.items() if k not in drop}
    keys = set(b) if "objectives" in b else set(a) | set(b)
    return json.dumps({k: a.get(k) for k in sorted(keys)}) == json.dumps({k: b.get(k) for k in sorted(keys)})


def _pct(values, q) -> float:
    return float(np.percentile(values, q)) if len(values) else float("nan")


def run_load(clients: int, calls: int, timeout: float) -> tuple[list[dict], float]:
    """Start the suite and the clients; every client's records and the load's wall time [s]."""
    from flexrbo_ros.cli.up import Suite, free_domain_id

    env = dict(os.environ, ROS_DOMAIN_ID=str(free_domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    for var in ("ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY"):
        env.pop(var, None)
    suite = Suite(2, env=env)
    suite.start()
    try:
        suite.wait_for_discovery()
        t0 = time.perf_counter()
        procs = [subprocess.Popen([sys.executable, __file__, "--client", str(k), "--calls", str(calls), "--timeout",
                                   str(timeout)], env=suite.env, stdout=subprocess.PIPE, text=True)
                 for k in range(clients)]
        records = []
        for p in procs:
            out, _ = p.communicate(timeout=calls * timeout + 120)
            records += [json.loads(line) for line in out.splitlines() if line.startswith("{")]
        wall = time.perf_counter() - t0
        alive = suite.alive()
    finally:
        codes = suite.stop()
    print(f"  suite after the load: {len(alive)} of 4 nodes alive; stopped with {codes}")
    return records, wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--calls", type=int, default=100)
    ap.add_argument("--timeout", type=float, default=120.0, help="[s] a call not answered by then is lost")
    ap.add_argument("--client", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.client is not None:
        return client_main(args.client, args.calls, args.timeout)

    from flexrbo_ros.model.parameters import ManipulatorParameters

    print(f"bench_load: {args.clients} clients x {args.calls} calls against the suite (flexrbo up --workers 2), "
          f"localhost, {os.cpu_count()} cores")
    records, wall = run_load(args.clients, args.calls, args.timeout)
    params = ManipulatorParameters()
    specs = {(k, i): s for k in range(args.clients) for i, s in enumerate(call_specs(k, args.calls))}
    got = {(r["client"], r["i"]): r for r in records}
    lost = [key for key in specs if key not in got or got[key]["answer"] is None]
    answered = [key for key in specs if key not in lost]
    wrong = [key for key in answered if not same(got[key]["answer"], reference(specs[key], params))]
    print(f"  calls {len(specs)}: answers {len(answered)}, lost {len(lost)}, wrong {len(wrong)}; "
          f"{len(answered) / wall:.1f} answers/s over {wall:.1f} s")
    for service in ("evaluate_reliability", "evaluate_designs", None):
        lat = [got[k]["latency_s"] for k in answered if service in (None, specs[k]["service"])]
        print(f"  latency {service or 'all calls':22s} n={len(lat):4d}  p50 {_pct(lat, 50) * 1e3:8.1f} ms  "
              f"p95 {_pct(lat, 95) * 1e3:8.1f} ms  max {max(lat, default=float('nan')) * 1e3:8.1f} ms")
    if wrong:
        print(f"  first wrong answers (client, call): {wrong[:5]}")
    return 0 if not lost and not wrong else 1


if __name__ == "__main__":
    sys.exit(main())
