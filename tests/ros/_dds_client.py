"""Peer 2 of test_dds_plumbing: receives one TipState, calls EvaluateReliability once.

Prints one line ``RESULT {json}`` and exits 0, or exits 1 with a reason on stderr.
Usage: _dds_client.py TIMEOUT_S
"""

import json
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.task import Future

from flexrbo_interfaces.msg import Design, TipState
from flexrbo_interfaces.srv import EvaluateReliability

from _dds_server import SERVICE, TOPIC


def main() -> int:
    timeout = float(sys.argv[1]) if len(sys.argv) > 1 else 30.0
    deadline = time.monotonic() + timeout
    rclpy.init()
    try:
        node = Node("dds_plumbing_client")
        got: Future = Future()

        def on_msg(msg: TipState) -> None:
            if not got.done():
                got.set_result(msg)

        node.create_subscription(TipState, TOPIC, on_msg, 10)
        rclpy.spin_until_future_complete(node, got, timeout_sec=max(0.1, deadline - time.monotonic()))
        if not got.done():
            print("no TipState received", file=sys.stderr)
            return 1
        msg: TipState = got.result()

        client = node.create_client(EvaluateReliability, SERVICE)
        if not client.wait_for_service(timeout_sec=max(0.1, deadline - time.monotonic())):
            print("service not available", file=sys.stderr)
            return 1
        req = EvaluateReliability.Request()
        req.design = Design(hub_inertia=0.5, thickness=0.01, width=0.05)
        req.method = "mcs"
        req.samples = 1000
        req.seed = 42
        req.fidelity = "linear"
        req.uncertainty = "lumped"
        fut = client.call_async(req)
        rclpy.spin_until_future_complete(node, fut, timeout_sec=max(0.1, deadline - time.monotonic()))
        if not fut.done():
            print("service call timed out", file=sys.stderr)
            return 1
        res = fut.result()
        out = {
            "msg": {
                "frame_id": msg.header.frame_id,
                "stamp_sec": msg.header.stamp.sec,
                "tip_deflection": msg.tip_deflection,
                "tip_deflection_rate": msg.tip_deflection_rate,
                "tip_position": [msg.tip_position.x, msg.tip_position.y, msg.tip_position.z],
                "hub_angle": msg.hub_angle,
            },
            "res": {
                "success": res.success,
                "message": res.message,
                "method": res.method,
                "reliability": res.reliability,
                "beta": res.beta,
                "failure_probability": res.failure_probability,
                "model_evaluations": res.model_evaluations,
                "converged": res.converged,
                "design_point_standard": list(res.design_point_standard),
                "design_point_physical": list(res.design_point_physical),
                "design_point_names": list(res.design_point_names),
                "std_error": res.std_error,
                "ci95": [float(v) for v in res.ci95],
            },
        }
        print("RESULT " + json.dumps(out), flush=True)
        node.destroy_node()
        return 0
    finally:
        rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
