"""Peer 1 of test_dds_plumbing: publishes TipState and serves EvaluateReliability.

Runs until SIGINT/SIGTERM. Prints READY once the publisher and the service exist.
The values are fixed functions of the request so the client can check them.
"""

import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from flexrbo_interfaces.msg import TipState
from flexrbo_interfaces.srv import EvaluateReliability

TOPIC = "/flexrbo_test/tip_state"
SERVICE = "/flexrbo_test/evaluate_reliability"


class Server(Node):
    def __init__(self) -> None:
        super().__init__("dds_plumbing_server")
        self.count = 0
        self.pub = self.create_publisher(TipState, TOPIC, 10)
        self.srv = self.create_service(EvaluateReliability, SERVICE, self.on_request)
        self.timer = self.create_timer(0.05, self.publish)

    def publish(self) -> None:
        msg = TipState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = "base_link"
        msg.tip_deflection = 0.00125
        msg.tip_deflection_rate = -0.5
        msg.tip_position.x = 0.8
        msg.tip_position.y = 0.25
        msg.tip_position.z = 0.0
        msg.hub_angle = 1.0 + self.count
        self.count += 1
        self.pub.publish(msg)

    def on_request(self, request, response):
        d = request.design
        response.success = True
        response.method = request.method or "form"
        response.message = f"echo {response.method} samples={request.samples} seed={request.seed}"
        response.beta = d.hub_inertia + d.thickness + d.width
        response.failure_probability = 0.125
        response.reliability = 1.0 - response.failure_probability
        response.model_evaluations = request.samples + 1
        response.converged = True
        response.design_point_standard = [0.5, -1.5, 2.0]
        response.design_point_physical = [d.hub_inertia, d.thickness, d.width]
        response.design_point_names = ["I_m1", "h", "b"]
        response.std_error = 0.01
        response.ci95 = [0.1, 0.15]
        response.elapsed_s = 0.0
        return response


def _on_sigterm(signum, frame):
    raise KeyboardInterrupt


def main() -> int:
    rclpy.init()
    signal.signal(signal.SIGTERM, _on_sigterm)  # SIGTERM stops as cleanly as Ctrl-C
    node = None
    try:
        node = Server()
        print("READY", flush=True)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
