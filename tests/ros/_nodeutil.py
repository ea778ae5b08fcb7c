"""Helpers for the node-suite tests (on top of _rosutil.py, which they reuse).

- :func:`node_argv` -- the argv of a suite node as a process (``python -m``);
- the ``nodes`` fixture -- start nodes as :class:`_rosutil.RosProcess` with their names,
  all stopped at the end of the test;
- :class:`RosClient` -- an rclpy client *inside the test process*, in the test's private
  domain (own rclpy Context), to call services, send action goals and subscribe
  without the cost of another interpreter.
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable

import pytest

from _rosutil import PYTHON, RosProcess

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))

#: a short manoeuvre for tests: 0.2 s slew + 0.1 s rest
SHORT_MANOEUVRE = ["manoeuvre.duration=0.2", "manoeuvre.rest_time=0.1"]
READY = {
    "simulator_node": r"\]: simulating run",
    "reliability_node": r"\]: serving ",
    "optimiser_node": r"\]: action server .* ready",
}


def node_argv(module: str, name: str | None = None, params: dict[str, Any] | None = None,
              overrides: list[str] | None = None) -> list[str]:
    """``python -m flexrbo_ros.nodes.<module> --ros-args ...``."""
    argv = [PYTHON, "-m", f"flexrbo_ros.nodes.{module}", "--ros-args"]
    if name:
        argv += ["-r", f"__node:={name}"]
    for k, v in (params or {}).items():
        if isinstance(v, bool):
            v = "true" if v else "false"
        argv += ["-p", f"{k}:={v}"]
    if overrides:
        argv += ["-p", "model_overrides:=[" + ", ".join(f"'{o}'" for o in overrides) + "]"]
    return argv


def cli_argv(*args: str) -> list[str]:
    """``python -m flexrbo_ros.cli.main <args>`` (the ``flexrbo`` console script)."""
    return [PYTHON, "-m", "flexrbo_ros.cli.main", *args]


@pytest.fixture
def nodes():
    """``nodes(module, env=..., name=..., params=..., overrides=..., wait=True)`` starts a
    node and (by default) waits until it serves; ``nodes.run(argv, env=...)`` starts any
    command. Everything is stopped (SIGINT, then SIGKILL) when the test ends."""
    started: list[RosProcess] = []

    def start(module: str, *, env, name: str | None = None, params=None, overrides=None, wait: bool = True,
              timeout: float = 60.0) -> RosProcess:
        p = RosProcess(node_argv(module, name, params, overrides), env=env, cwd=REPO, name=name or module)
        started.append(p)
        if wait:
            p.wait_for_line(READY[module], timeout=timeout)
        return p

    def run(argv: list[str], *, env, name: str = "cli", cwd: str = REPO) -> RosProcess:
        p = RosProcess(argv, env=env, cwd=cwd, name=name)
        started.append(p)
        return p

    start.run = run  # type: ignore[attr-defined]
    yield start
    for p in reversed(started):
        p.stop()


class RosClient:
    """The client library's :class:`~flexrbo_ros.client.SuiteClient` in the test process,
    in the domain of ``env`` (localhost discovery is set for the whole test run by
    tests/conftest.py), with the raw service and parameter calls the tests make."""

    def __init__(self, env: dict[str, str], name: str = "test_client"):
        from flexrbo_ros.client import SuiteClient

        assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST"
        self.suite = SuiteClient("/", name=name, domain_id=int(env["ROS_DOMAIN_ID"]))
        self.node, self.executor, self.context = self.suite.node, self.suite.executor, self.suite.context

    def close(self) -> None:
        self.suite.close()

    def __enter__(self) -> "RosClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def spin_until(self, done: Callable[[], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def client(self, srv_type, name: str, timeout: float = 30.0, depth: int = 10):
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        c = self.node.create_client(srv_type, name,
                                    qos_profile=QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE))
        assert self.spin_until(c.service_is_ready, timeout), f"service {name} not available"
        return c

    def call(self, client, request, timeout: float = 60.0):
        fut = client.call_async(request)
        assert self.spin_until(fut.done, timeout), "no answer within the timeout"
        return fut.result()

    def set_parameters(self, node_name: str, **values):
        from rcl_interfaces.msg import Parameter as ParamMsg
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        c = self.client(SetParameters, f"{node_name}/set_parameters")
        req = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        assert all(isinstance(p, ParamMsg) for p in req.parameters)
        return self.call(c, req).results


    def all_parameters(self, node_name: str) -> dict:
        """Every parameter of ``node_name`` by ~/list_parameters and ~/get_parameters (what
        ``ros2 param dump`` does): name -> ParameterValue."""
        from rcl_interfaces.srv import GetParameters, ListParameters

        names = self.call(self.client(ListParameters, f"{node_name}/list_parameters"),
                          ListParameters.Request()).result.names
        values = self.call(self.client(GetParameters, f"{node_name}/get_parameters"),
                           GetParameters.Request(names=list(names))).values
        assert len(values) == len(names), f"{node_name}: {len(names)} parameters listed, {len(values)} values"
        return dict(zip(names, values))


def design_msg(x):
    from flexrbo_interfaces.msg import Design

    return Design(hub_inertia=float(x[0]), thickness=float(x[1]), width=float(x[2]))


__all__ = ["nodes", "node_argv", "cli_argv", "RosClient", "design_msg", "SHORT_MANOEUVRE", "REPO"]
