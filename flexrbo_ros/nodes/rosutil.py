"""Small rclpy helpers shared by the nodes and the ``flexrbo up/call/echo/demo`` commands.

- :func:`declare` -- a parameter with its descriptor (description, read-only, range);
- :func:`fill` / :func:`to_dict` -- message fields from / to plain dicts (what
  ``rosidl_runtime_py`` does on a full ROS install; it is not on PyPI);
- :func:`spin_node` -- the ``main`` of a node: init, executor, clean stop on SIGINT and
  SIGTERM, shutdown;
- :func:`local_discovery_default` -- keep DDS discovery on this machine unless the user
  chose otherwise;
- :func:`model_parameters` -- the model parameters of the ``model_file`` and
  ``model_overrides`` node parameters, read the way ``--params``/``--set`` are.

Checked against Jazzy's rclpy 7.x (no ``with rclpy.init()``, ``Parameter.Type`` for
typed declarations, ``add_post_set_parameters_callback``).
"""

from __future__ import annotations

import array
import math
import os
import signal
import sys
import time
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from flexrbo_ros.allocator import keep_freed_memory

#: the namespace of the suite (REP 2001-style: one namespace per application)
NAMESPACE = "/flexrbo"
#: the service types the optimiser discovers reliability servers by
EVALUATE_DESIGNS_TYPE = "flexrbo_interfaces/srv/EvaluateDesigns"

_PTYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
}


def declare(node: Node, name: str, default: Any, description: str, *, read_only: bool = False,
            lo: float | None = None, hi: float | None = None, constraints: str = "") -> Any:
    """Declare ``name`` with a descriptor and return its value.

    ``default`` fixes the type; ``[]`` or a list of str declares a string array. ``lo``/
    ``hi`` become the descriptor's integer or floating-point range (enforced by rclpy).
    """
    desc = ParameterDescriptor(name=name, description=description, read_only=read_only,
                               additional_constraints=constraints)
    if isinstance(default, list):
        # rclpy cannot declare a string array with an empty default (it types [] as a
        # byte array), and an uninitialised parameter makes ~/get_parameters answer
        # nothing at all (ros2 param dump fails): declare it by type, give it the default
        # if no override set it, and only then make it read-only
        desc.type = ParameterType.PARAMETER_STRING_ARRAY
        writable = ParameterDescriptor(name=name, description=description, read_only=False,
                                       additional_constraints=constraints, type=desc.type)
        p = node.declare_parameter(name, Parameter.Type.STRING_ARRAY, writable)  # rclpy keeps this object
        try:
            value = p.value
        except ParameterUninitializedException:
            value = None
        if value is None:
            node.set_parameters([Parameter(name, Parameter.Type.STRING_ARRAY, [str(v) for v in default])])
        if read_only:
            node.set_descriptor(name, desc)
        return list(default) if value is None else list(value)
    desc.type = _PTYPES[type(default)]
    if lo is not None or hi is not None:
        if isinstance(default, bool):
            raise TypeError("no range for a bool parameter")
        if isinstance(default, int):
            desc.integer_range = [IntegerRange(from_value=int(lo if lo is not None else -(2**63)),
                                               to_value=int(hi if hi is not None else 2**63 - 1), step=0)]
        else:
            desc.floating_point_range = [FloatingPointRange(from_value=float(lo if lo is not None else -math.inf),
                                                            to_value=float(hi if hi is not None else math.inf),
                                                            step=0.0)]
    return node.declare_parameter(name, default, desc).value


def string_array(node: Node, name: str) -> list[str]:
    """A declared string-array parameter ([] when uninitialised)."""
    try:
        v = node.get_parameter(name).value
    except ParameterUninitializedException:
        return []
    return [] if v is None else [str(s) for s in v]


def set_result(ok: bool, reason: str = "") -> SetParametersResult:
    return SetParametersResult(successful=ok, reason=reason)


# ----------------------------------------------------------------------------- messages
def fill(msg: Any, fields: Mapping[str, Any]) -> Any:
    """Set ``msg``'s fields from a dict (nested dicts for nested messages); float lists
    are assigned whole (fast path of rclpy's array setters)."""
    types = msg.get_fields_and_field_types()
    for key, value in fields.items():
        if key not in types:
            raise KeyError(f"{type(msg).__name__} has no field {key!r}")
        if isinstance(value, dict):  # not typing.Mapping: its isinstance check was most of fill's time
            fill(getattr(msg, key), value)
        elif types[key].startswith("sequence<double") and not isinstance(value, array.array):
            setattr(msg, key, array.array("d", [float(v) for v in value]))
        else:
            setattr(msg, key, value)
    return msg


def to_dict(msg: Any) -> Any:
    """A message as plain Python (its own field names; arrays as lists)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: to_dict(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple, array.array, np.ndarray)):
        return [to_dict(v) for v in msg]
    if isinstance(msg, np.generic):
        return msg.item()
    return msg


def json_safe(value: Any) -> Any:
    """Non-finite floats to None, recursively (strict JSON)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [json_safe(v) for v in value]
    return value


# ----------------------------------------------------------------------------- processes
def local_discovery_default(env: dict | None = None) -> dict:
    """Keep DDS discovery on this machine unless ROS_AUTOMATIC_DISCOVERY_RANGE is set."""
    env = os.environ if env is None else env
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; the range supersedes it
    return env


def model_parameters(model_file: str, overrides: Sequence[str]):
    """ManipulatorParameters from a YAML file and ``group.name=value`` overrides, exactly
    as ``--params``/``--set`` of the in-process commands read them."""
    import argparse

    from flexrbo_ros.cli.common import model_parameters as from_args

    return from_args(argparse.Namespace(params=model_file or None, overrides=list(overrides)))


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def install_stop_signals() -> None:
    """SIGINT and SIGTERM raise KeyboardInterrupt in the main thread.

    Used instead of rclpy's own SIGINT handler (``SignalHandlerOptions.NO``): rclpy's
    handler shuts the context down while callbacks may still be running, and a timer
    that publishes after that fails with "publisher's context is invalid". Raising in the
    main thread instead stops the spin loop first; the node is destroyed and rclpy shut
    down after it. The spin loops wake at least every :data:`SPIN_PERIOD` seconds so
    that the signal is handled promptly (Python runs signal handlers between bytecodes,
    not inside ``rcl_wait``)."""
    signal.signal(signal.SIGINT, _raise_interrupt)
    signal.signal(signal.SIGTERM, _raise_interrupt)


#: longest wait inside one spin_once of the main loops [s]
SPIN_PERIOD = 0.2


def init(args: Sequence[str] | None = None) -> None:
    """rclpy.init with this module's signal handling (see :func:`install_stop_signals`)."""
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=list(args) if args is not None else None, signal_handler_options=SignalHandlerOptions.NO)
    install_stop_signals()


def spin_until_stopped(executor) -> None:
    while rclpy.ok():
        executor.spin_once(timeout_sec=SPIN_PERIOD)


def warn_if_name_taken(node: Node, every_s: float = 5.0) -> None:
    """Every ``every_s`` seconds (a graph query: cheap), warn when the number of nodes of
    the graph with this node's fully qualified name has risen above one. ROS does not
    refuse a second node of one name, and both then answer every request sent to the
    shared service names."""
    warned = [1]

    def check() -> None:
        me = (node.get_name(), node.get_namespace())
        n = sum(1 for entry in node.get_node_names_and_namespaces() if entry == me)
        if n > warned[0]:
            node.get_logger().warning(
                f"{n} nodes are named {node.get_fully_qualified_name()} on this ROS domain: each request to its "
                f"services is answered by all of them; start each with its own name (--ros-args -r "
                f"__node:=<name>)")
        warned[0] = max(1, n)  # a later rise is warned about again

    node.create_timer(every_s, check)


#: the environment of ROS 2 security (SROS2) that rcl reads at init and node creation
SECURITY_VARIABLES = ("ROS_SECURITY_ENABLE", "ROS_SECURITY_STRATEGY", "ROS_SECURITY_KEYSTORE",
                      "ROS_SECURITY_ENCLAVE_OVERRIDE")


def middleware_refusal(exc: Exception) -> str:
    """One line for an rcl error at init or node creation (rcl appends source locations
    and may span lines), naming the security settings of the environment, if any: they
    are the usual cause (the PyPI wheels' Fast DDS has no DDS Security, docs/security.md)."""
    import re

    text = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
    text = re.sub(r",? at /\S+:\d+", "", text).strip()
    given = [f"{k}={os.environ[k]}" for k in SECURITY_VARIABLES if os.environ.get(k)]
    if given:
        unset = ("; ROS_SECURITY_KEYSTORE is not set" if os.environ.get("ROS_SECURITY_ENABLE", "").lower() == "true"
                 and not os.environ.get("ROS_SECURITY_KEYSTORE") else "")
        text += f" (security settings: {', '.join(given)}{unset}; see docs/security.md of flexrbo_ros)"
    return f"the ROS middleware refused to start: {text}"


def spin_node(make_node: Callable[[], Node], *, threads: int = 0, args: Sequence[str] | None = None,
              after: Callable[[Node, Any], int] | None = None) -> int:
    """``main`` of a node: init with the ROS arguments, spin, stop cleanly.

    ``threads`` 0: a SingleThreadedExecutor; else a MultiThreadedExecutor with that many
    threads. ``after(node, executor)``, if given, runs instead of spinning until stopped
    and returns the exit status (the headless optimiser). SIGINT and SIGTERM both stop
    the node cleanly (exit status 0): first ``node.prepare_shutdown()`` if the node has
    one (to stop work in flight), then the executor, the node and rclpy. ``make_node`` may raise ``ValueError`` for bad
    parameters or ``OSError`` for an unreadable file: the message is printed, exit status 2.
    An rcl error of init or node creation (security settings the middleware cannot
    honour, an enclave missing from the keystore) is one line too, exit status 2.
    """
    import warnings

    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    keep_freed_memory()  # the model's temporaries stay mapped between requests (flexrbo_ros.allocator)
    argv = list(sys.argv if args is None else args)
    prog = os.path.basename(argv[0]) if argv else "node"
    try:
        init(argv)
    except _rclpy.RCLError as exc:
        print(f"{prog}: error: {middleware_refusal(exc)}", file=sys.stderr)
        return 2
    node = None
    code = 0
    executor = SingleThreadedExecutor() if threads <= 0 else MultiThreadedExecutor(num_threads=threads)
    try:
        try:
            with warnings.catch_warnings():  # rclpy's own follow-up warning of a node it could not create
                warnings.filterwarnings("ignore", "Failed to fini rosout publisher", RuntimeWarning)
                node = make_node()
        except _rclpy.RCLError as exc:
            print(f"{prog}: error: {middleware_refusal(exc)}", file=sys.stderr)
            return 2
        warn_if_name_taken(node)
        executor.add_node(node)
        if after is not None:
            code = after(node, executor)
        else:
            spin_until_stopped(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, OSError, MemoryError, ParameterException) as exc:  # bad parameters, an unreadable file
        print(f"{os.path.basename(argv[0]) if argv else 'node'}: error: {type(exc).__name__ + ': ' if isinstance(exc, (MemoryError, ParameterException)) else ''}"
              f"{str(exc).splitlines()[0] if str(exc) else ''}", file=sys.stderr)
        code = 2
    finally:
        try:
            if node is not None and hasattr(node, "prepare_shutdown"):
                node.prepare_shutdown(executor=executor)  # let work in flight stop while the handles are valid
            executor.shutdown(timeout_sec=2.0)
            if node is not None:
                node.destroy_node()
        finally:
            if rclpy.ok():
                rclpy.shutdown()
    return code


class Session:
    """``with Session("flexrbo_call") as node:`` -- rclpy initialised, one node, a
    single-threaded executor spun by :meth:`wait`; everything shut down on exit.

    For the short-lived CLI clients (``flexrbo call``, ``echo``, ``demo``): discovery
    stays on this machine unless the environment says otherwise."""

    def __init__(self, name: str, namespace: str = NAMESPACE):
        self.name = name
        self.namespace = namespace
        self.node: Node | None = None
        self.executor: SingleThreadedExecutor | None = None

    def __enter__(self) -> "Session":
        from rclpy.exceptions import InvalidNamespaceException
        from rclpy.validate_namespace import validate_namespace

        local_discovery_default()
        ns = self.namespace.strip()
        self.namespace = ns if ns.startswith("/") else "/" + ns  # relative: from the root, as ROS resolves it
        try:
            validate_namespace(self.namespace)
        except InvalidNamespaceException:
            raise ValueError(f"invalid namespace {self.namespace!r}: a ROS namespace is /name[/name...], "
                             f"names of letters, digits and _, not starting with a digit") from None
        init([sys.argv[0] if sys.argv else "flexrbo"])
        self.node = Node(self.name, namespace=self.namespace)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        return self

    def __exit__(self, *exc: Any) -> None:
        try:
            if self.executor is not None:
                self.executor.shutdown(timeout_sec=1.0)
            if self.node is not None:
                self.node.destroy_node()
        finally:
            if rclpy.ok():
                rclpy.shutdown()

    def wait(self, future, timeout: float | None) -> bool:
        """Spin until ``future`` is done or ``timeout`` seconds pass (None: no limit); True
        if done. Spins in slices of :data:`SPIN_PERIOD`, so Ctrl-C is handled at once."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not future.done():
            left = SPIN_PERIOD if deadline is None else min(SPIN_PERIOD, deadline - time.monotonic())
            if left <= 0:
                break
            self.executor.spin_until_future_complete(future, timeout_sec=left)
        return future.done()

    def spin_once(self, timeout: float) -> None:
        self.executor.spin_once(timeout_sec=timeout)
