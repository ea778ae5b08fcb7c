"""Small rclpy helpers of the nodes: parameters from their declarations, and a node's ``main``.

- :func:`declare` / :func:`declare_options` -- parameters with their descriptors, from their
  declarations (:mod:`flexrbo_ros.options`);
- :func:`spin_node` -- the ``main`` of a node: init, executor, clean stop on SIGINT and
  SIGTERM, shutdown;
- :func:`model_parameters` -- the model parameters of the ``model_file`` and
  ``model_overrides`` node parameters, read the way ``--params``/``--set`` are.

Checked against Jazzy's rclpy 7.x (no ``with rclpy.init()``, ``Parameter.Type`` for
typed declarations, ``add_post_set_parameters_callback``).
"""

from __future__ import annotations

import math
import os
import sys
from typing import Any, Callable, Iterable, Sequence

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from flexrbo_ros.allocator import keep_freed_memory
from flexrbo_ros.middleware import install_stop_signals, middleware_refusal
from flexrbo_ros.model.parameters import ManipulatorParameters, parameters_from
from flexrbo_ros.options import Option
from flexrbo_ros.service.messages import fill, to_dict  # noqa: F401 - the nodes' message helpers

_PTYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
    list: ParameterType.PARAMETER_STRING_ARRAY,
}


def descriptor(opt: Option) -> ParameterDescriptor:
    """The ROS parameter descriptor of an option: its type, description (help, unit),
    read-only flag and range (widened to the option's ``unset`` value, which a parameter
    may hold like a message field: ``-1`` for a seed means the default)."""
    desc = ParameterDescriptor(name=opt.name, description=opt.describe(default=False), read_only=opt.read_only,
                               additional_constraints=opt.bounds() if opt.choices else "", type=_PTYPES[opt.type])
    if opt.type in (int, float) and (opt.lo is not None or opt.hi is not None):
        lo = opt.lo if opt.unset is None or opt.lo is None else min(opt.lo, opt.unset)
        if opt.type is int:
            desc.integer_range = [IntegerRange(from_value=int(lo if lo is not None else -(2**63)),
                                               to_value=int(opt.hi if opt.hi is not None else 2**63 - 1), step=0)]
        else:
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(lo if lo is not None else -math.inf),
                to_value=float(opt.hi if opt.hi is not None else math.inf), step=0.0)]
    return desc


def declare(node: Node, opt: Option) -> Any:
    """Declare the parameter ``opt`` with its :func:`descriptor`; returns its value."""
    desc = descriptor(opt)
    if opt.type is list:
        # rclpy cannot declare a string array with an empty default (it types [] as a
        # byte array), and an uninitialised parameter makes ~/get_parameters answer
        # nothing at all (ros2 param dump fails): declare it by type, give it the default
        # if no override set it, and only then make it read-only
        writable = ParameterDescriptor(name=opt.name, description=desc.description, read_only=False,
                                       additional_constraints=desc.additional_constraints, type=desc.type)
        p = node.declare_parameter(opt.name, Parameter.Type.STRING_ARRAY, writable)  # rclpy keeps this object
        try:
            value = p.value
        except ParameterUninitializedException:
            value = None
        if value is None:
            node.set_parameters([Parameter(opt.name, Parameter.Type.STRING_ARRAY, [str(v) for v in opt.default])])
        if opt.read_only:
            node.set_descriptor(opt.name, desc)
        return list(opt.default) if value is None else list(value)
    return node.declare_parameter(opt.name, opt.default, desc).value


def declare_options(node: Node, options: Iterable[Option]) -> dict[str, Any]:
    """Declare every option as a parameter; their values by name."""
    return {opt.name: declare(node, opt) for opt in options}


def string_array(node: Node, name: str) -> list[str]:
    """A declared string-array parameter ([] when uninitialised)."""
    try:
        v = node.get_parameter(name).value
    except ParameterUninitializedException:
        return []
    return [] if v is None else [str(s) for s in v]


def set_result(ok: bool, reason: str = "") -> SetParametersResult:
    return SetParametersResult(successful=ok, reason=reason)


# ----------------------------------------------------------------------------- processes
def model_parameters(node: Node) -> ManipulatorParameters:
    """The model parameters of the declared ``model_file`` and ``model_overrides``
    parameters, read exactly as ``--params``/``--set`` of the in-process commands."""
    return parameters_from(node.get_parameter("model_file").value or None, string_array(node, "model_overrides"))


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
        kind = type(exc).__name__ + ": " if isinstance(exc, (MemoryError, ParameterException)) else ""
        print(f"{prog}: error: {kind}{str(exc).splitlines()[0] if str(exc) else ''}", file=sys.stderr)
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
