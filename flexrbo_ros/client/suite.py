"""A client of a running suite, apart from the servers (the nav2_simple_commander pattern).

:class:`SuiteClient` holds its own rclpy context, node and executor, so that a script, a
test or a command can talk to a suite in any ROS domain without touching the process's
global rclpy state::

    from flexrbo_ros.client import SuiteClient

    with SuiteClient() as suite:
        rec, server = suite.evaluate_reliability([2e-5, 0.0025, 0.029], method="form")
        status, result = suite.optimise({"problem": "II-d", "generations": 10}, on_feedback=print)

Requests are filled from plain fields (the message's own names, :mod:`flexrbo_ros.service.declarations`)
and answers come back as the JSON records of the in-process commands
(:mod:`flexrbo_ros.service.answers`). A refusal raises :class:`Refused` with the server's
message; no answer (no server, a timeout, the server gone) raises :class:`NoAnswer`.
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable, Mapping, Sequence

from flexrbo_ros.options import has_control_characters
from flexrbo_ros.service.answers import design_fields, objectives_record, reliability_record
from flexrbo_ros.service.messages import fill, to_dict
from flexrbo_ros.service.declarations import (EVALUATE_DESIGNS, EVALUATE_DESIGNS_TYPE, EVALUATE_RELIABILITY,
                                              NAMESPACE, OPTIMISE, OPTIMISER, SIMULATOR)

#: [s] longest wait for a server to show up in the graph (discovery takes about a second)
DISCOVERY_WAIT = 15.0
#: [s] a server absent from the graph this long while a request runs is taken as gone
SERVER_GONE_S = 3.0
#: [s] longest wait inside one spin of the client's loops (Ctrl-C is handled between them)
SPIN_PERIOD = 0.2
#: [s] spun between finding the action server and sending it a goal: the server must
#: discover this client's response reader too, and Fast DDS drops a response whose reader
#: has not matched within 100 ms (rmw_fastrtps), so a goal sent at once to a loaded
#: server can be accepted and run while its acceptance never reaches the client
ACTION_SETTLE_S = 1.0


def local_discovery_default(env: dict | None = None) -> dict:
    """Keep DDS discovery on this machine unless ROS_AUTOMATIC_DISCOVERY_RANGE is set."""
    env = os.environ if env is None else env
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; the range supersedes it
    return env


def check_namespace(namespace: str) -> str:
    """``namespace`` as an absolute ROS namespace (a relative one is taken from the root,
    as ROS resolves it), else one ValueError saying what a namespace is."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    ns = namespace.strip()
    ns = ns if ns.startswith("/") else "/" + ns
    try:
        validate_namespace(ns)
    except InvalidNamespaceException:
        raise ValueError(f"invalid namespace {ns!r}: a ROS namespace is /name[/name...], names of letters, digits "
                         f"and _, not starting with a digit") from None
    return ns


def checked(fields: Mapping[str, Any]) -> dict[str, Any]:
    """``fields`` unchanged, or one ValueError for a string holding a control character:
    the middleware would cut it at a NUL and send the rest, which no server can tell."""
    for name, value in fields.items():
        values = value if isinstance(value, (list, tuple)) else [value]
        if any(isinstance(v, str) and has_control_characters(v) for v in values):
            raise ValueError(f"{name} holds a control character: {value!r}")
    return dict(fields)


class NoAnswer(TimeoutError):
    """No answer: no server, a timeout, or the server left the graph before answering."""


class Refused(RuntimeError):
    """The server refused the request or goal; ``message`` is its reason."""

    def __init__(self, message: str):
        super().__init__(message)
        self.message = message


class SuiteClient:
    """rclpy with one node in ``namespace`` of domain ``domain_id`` (None: the
    environment's), spun by the client's own calls; see the module docstring."""

    def __init__(self, namespace: str = NAMESPACE, *, name: str = "flexrbo_client", domain_id: int | None = None):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        from flexrbo_ros.middleware import middleware_refusal

        local_discovery_default()
        self.namespace = check_namespace(namespace)
        self.context = Context()
        kwargs = {} if domain_id is None else {"domain_id": int(domain_id)}
        try:
            rclpy.init(context=self.context, **kwargs)
            self.node = Node(name, namespace=self.namespace, context=self.context)
        except _rclpy.RCLError as exc:  # e.g. security settings the middleware cannot honour
            self.context.try_shutdown()
            raise ValueError(middleware_refusal(exc)) from None
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._clients: dict[tuple, Any] = {}

    def close(self) -> None:
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            self.context.try_shutdown()

    def __enter__(self) -> "SuiteClient":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # -- spinning -------------------------------------------------------------------------
    def spin_once(self, timeout: float) -> None:
        self.executor.spin_once(timeout_sec=timeout)

    def spin_until(self, done: Callable[[], bool], timeout: float | None) -> bool:
        """Spin until ``done()`` or ``timeout`` seconds (None: no limit); True if done."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not done():
            left = SPIN_PERIOD if deadline is None else min(SPIN_PERIOD, deadline - time.monotonic())
            if left <= 0:
                return False
            self.executor.spin_once(timeout_sec=left)
        return True

    def name(self, *parts: str) -> str:
        """A name in the suite's namespace: ``name("optimiser", "optimise")``."""
        return "/".join([self.namespace.rstrip("/"), *parts])

    # -- services -------------------------------------------------------------------------
    def find_server(self, wanted: str = "", timeout: float = DISCOVERY_WAIT) -> str:
        """The node path of an EvaluateDesigns server (``/flexrbo/reliability_1``): ``wanted``
        (a node name in the namespace, a full node path or a service name), else the
        first found."""
        ns = self.namespace.rstrip("/")
        wanted = wanted.rstrip("/")
        if wanted.endswith((f"/{EVALUATE_DESIGNS}", f"/{EVALUATE_RELIABILITY}")):
            wanted = wanted.rsplit("/", 1)[0]  # a service name: its node

        def matches() -> list[str]:
            nodes = sorted(n.rsplit("/", 1)[0] for n, t in self.node.get_service_names_and_types()
                           if EVALUATE_DESIGNS_TYPE in t)
            if wanted.startswith("/"):  # a full node path, in any namespace
                return [n for n in nodes if n == wanted]
            return [n for n in nodes if n == f"{ns}/{wanted}" or (not wanted and n.rsplit("/", 1)[0] == ns)]

        if not self.spin_until(lambda: bool(matches()), min(max(timeout, 0.1), DISCOVERY_WAIT)):
            where = f" in namespace {ns or '/'}" if not wanted.startswith("/") else ""
            raise NoAnswer("no reliability server" + (f" named {wanted!r}" if wanted else "") + where
                           + " found (is 'flexrbo up' running in this ROS domain?)")
        return matches()[0]

    def call(self, srv_type, name: str, request, timeout: float = 0.0):
        """``request`` to the service ``name``; its response. ``timeout`` 0: no limit.
        The client of each service is made once and kept."""
        key = (srv_type, name)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, name)
        client = self._clients[key]
        limit = timeout if timeout > 0 else None
        if not self.spin_until(client.service_is_ready, limit if limit is not None else DISCOVERY_WAIT * 4):
            raise NoAnswer(f"service {name} not available")
        fut = client.call_async(request)
        self._wait_while_present(fut, client.service_is_ready, limit, lambda: client.remove_pending_request(fut),
                                 f"the server of {name} is gone (it stopped before answering)",
                                 f"no answer from {name} within {timeout:g} s")
        return fut.result()

    def _wait_while_present(self, fut, present: Callable[[], bool], timeout: float | None,
                            abandon: Callable[[], Any], gone: str, late: str) -> None:
        """Spin until ``fut`` is done; NoAnswer when ``timeout`` passes or the server has not
        been ``present`` for SERVER_GONE_S."""
        deadline = None if timeout is None else time.monotonic() + timeout
        gone_since = None
        while not self.spin_until(fut.done, 0.5):
            now = time.monotonic()
            if deadline is not None and now > deadline:
                abandon()
                raise NoAnswer(late)
            if present():
                gone_since = None
            elif gone_since is None:
                gone_since = now
            elif now - gone_since > SERVER_GONE_S:
                abandon()
                raise NoAnswer(gone)

    def evaluate_reliability(self, design: Sequence[float], *, server: str = "", timeout: float = 120.0,
                             **fields: Any) -> tuple[dict, str]:
        """EvaluateReliability of one design: (the record of ``flexrbo reliability --json``
        that the service carries, the server's node path). ``fields``: method, samples,
        seed, fidelity, uncertainty (left out: the server's defaults)."""
        from flexrbo_interfaces.srv import EvaluateReliability

        path = self.find_server(server, timeout)
        req = fill(EvaluateReliability.Request(), {"design": design_fields(design), **checked(fields)})
        res = self.call(EvaluateReliability, f"{path}/{EVALUATE_RELIABILITY}", req, timeout)
        if not res.success:
            raise Refused(res.message)
        return reliability_record(to_dict(res), design), path

    def evaluate_designs(self, designs: Sequence[Sequence[float]], *, server: str = "", timeout: float = 300.0,
                         **fields: Any) -> tuple[list[dict], str, str]:
        """EvaluateDesigns of a batch: (one record of ``flexrbo evaluate --json`` per design,
        the server's message, its node path). ``fields``: the request's other fields."""
        from flexrbo_interfaces.msg import Design
        from flexrbo_interfaces.srv import EvaluateDesigns

        path = self.find_server(server, timeout)
        req = fill(EvaluateDesigns.Request(), checked(fields))
        req.designs = [fill(Design(), design_fields(x)) for x in designs]
        res = self.call(EvaluateDesigns, f"{path}/{EVALUATE_DESIGNS}", req, timeout)
        if not res.success:
            raise Refused(res.message)
        with_reliability = bool(fields.get("compute_reliability"))
        return [objectives_record(to_dict(o), with_reliability) for o in res.objectives], res.message, path

    def trigger(self, service: str, timeout: float = 30.0):
        """A simulator service (``start_manoeuvre``, ``reset``): its Trigger response."""
        from std_srvs.srv import Trigger

        return self.call(Trigger, self.name(SIMULATOR, service), Trigger.Request(), timeout)

    # -- the optimiser's action -----------------------------------------------------------
    def optimise(self, goal: Mapping[str, Any], *, timeout: float = 0.0, on_feedback: Callable | None = None,
                 on_accepted: Callable | None = None, cancel_after_generation: int = 0):
        """Send an Optimise goal (its fields by name); returns ``(status, result)`` or raises
        :class:`Refused` when the optimiser rejects it (it runs one goal at a time).
        ``timeout`` 0: no limit; ``on_feedback(feedback)`` after every generation."""
        from flexrbo_interfaces.action import Optimise

        name = self.name(OPTIMISER, OPTIMISE)
        client = self.action_client(timeout if timeout > 0 else 60.0)
        try:
            handle = self._send(client, fill(Optimise.Goal(), checked(goal)), on_feedback, cancel_after_generation)
            if on_accepted is not None:
                on_accepted(handle)
            rf = handle.get_result_async()
            self._wait_while_present(
                rf, client.server_is_ready, timeout if timeout > 0 else None, handle.cancel_goal_async,
                f"the action server {name} is gone (the optimiser stopped before answering); a checkpoint, if one "
                f"was written, is in the goal's output folder", f"no result within {timeout:g} s (goal cancelled)")
            out = rf.result()
            return out.status, out.result
        finally:
            client.destroy()

    def action_client(self, timeout: float, name: str | None = None):
        """An ActionClient of the Optimise action ``name`` (default the optimiser's in this
        client's namespace), ready for a goal: its server found within ``timeout`` [s] (else
        :class:`NoAnswer`) and ACTION_SETTLE_S spun."""
        from rclpy.action import ActionClient

        from flexrbo_interfaces.action import Optimise

        name = name or self.name(OPTIMISER, OPTIMISE)
        client = ActionClient(self.node, Optimise, name)
        if not self.spin_until(client.server_is_ready, timeout):
            client.destroy()
            raise NoAnswer(f"action server {name} not available (is 'flexrbo up' running in this ROS domain?)")
        self.spin_until(lambda: False, ACTION_SETTLE_S)
        return client

    def _send(self, client, goal, on_feedback, cancel_after_generation: int):
        state: dict[str, Any] = {"cancelled": False, "handle": None}

        def feedback(msg) -> None:
            if on_feedback is not None:
                on_feedback(msg.feedback)
            if cancel_after_generation and msg.feedback.generation >= cancel_after_generation and not state["cancelled"]:
                state["cancelled"] = True
                state["handle"].cancel_goal_async()

        fut = client.send_goal_async(goal, feedback_callback=feedback)
        if not self.spin_until(fut.done, 60.0):
            raise NoAnswer("the optimiser did not answer the goal")
        handle = state["handle"] = fut.result()
        if not handle.accepted:
            raise Refused("the optimiser rejected the goal: it is busy with another one (one goal at a time)")
        return handle

    def cancel_goal(self, handle, timeout: float = 5.0) -> bool:
        """Ask the optimiser to cancel ``handle``'s goal; True if it acknowledged in time."""
        fut = handle.cancel_goal_async()
        return self.spin_until(fut.done, timeout) and bool(fut.result().goals_canceling)

    # -- topics ---------------------------------------------------------------------------
    def messages(self, msg_type, topic: str, on_message: Callable[[Any], None], *, count: int = 0,
                 idle_timeout: float = 0.0) -> int:
        """Pass the messages of ``topic`` (a name in the suite's namespace) to
        ``on_message`` until ``count`` arrived (0: no limit) or none came for
        ``idle_timeout`` seconds (0: no limit); returns how many arrived."""
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        got = [0, time.monotonic()]

        def take(msg) -> None:
            if not count or got[0] < count:
                got[0] += 1
                got[1] = time.monotonic()
                on_message(msg)

        sub = self.node.create_subscription(msg_type, topic, take,
                                            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        try:
            while not count or got[0] < count:
                self.executor.spin_once(timeout_sec=0.1)
                if idle_timeout and time.monotonic() - got[1] > idle_timeout:
                    break
        finally:
            self.node.destroy_subscription(sub)
        return got[0]
