"""``reliability`` node: the reliability and objectives of designs as services.

Services (node-private, so several servers can run side by side):

- ``~/evaluate_reliability`` (flexrbo_interfaces/srv/EvaluateReliability): one design,
  FORM or sampling; the answer equals ``flexrbo reliability`` for the same request;
- ``~/evaluate_designs`` (flexrbo_interfaces/srv/EvaluateDesigns): a batch of designs,
  the Table 1 quantities asked for and optionally the reliability; the optimiser node
  splits its populations among every server of this type it discovers.

Run several as ``reliability_1``, ``reliability_2``, ... (``--ros-args -r
__node:=reliability_2``), on one machine or several on the same DDS domain.

Concurrency: the service callbacks are coroutines in a reentrant callback group; each
validates its request at once (a bad request is answered ``success: false`` with the
reason, never raised) and hands the computation to a pool of ``max_concurrent``
threads, awaiting the result. So a long MCS request does not hold up the answer to a
quick FORM request or to a refusal, as long as fewer than ``max_concurrent`` long ones
are running: beyond that, requests queue (and ``elapsed_s`` counts the computation
only, not the wait). A ROS 2 service call cannot be cancelled, so a computation runs to
its end even when its client has gone. The pool signals completion through a guard
condition, which wakes the executor to resume the awaiting coroutine.

Parameters (declared from :data:`~flexrbo_ros.service.declarations.RELIABILITY_NODE`, all
read-only: set at start-up from a parameter file or ``--ros-args``): the defaults that the
request fields left empty (0, or -1 for the seeds) take (``method``, ``samples``, ``seed``,
``fidelity``, ``uncertainty``, ``sigma_samples``, ``sigma_seed``: a change by one client would
change what every other gets), the limits of one request (``max_samples``, ``max_designs``,
``max_total_samples``, ``max_request_seconds``: its predicted time, from the cost per model run
measured at start-up and followed on large requests), ``max_concurrent``, ``model_threads``
(threads of a large model call, default 1: workers usually share the machine's cores),
``model_file`` (YAML of model parameters, as ``--params``) and ``model_overrides``
(``group.name=value`` strings, as ``--set``).
"""

from __future__ import annotations

import concurrent.futures
import os
import sys
import threading
import time
from typing import Any, Callable

from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from flexrbo_interfaces.msg import Objectives
from flexrbo_interfaces.srv import EvaluateDesigns, EvaluateReliability
from flexrbo_ros.model import parallel
from flexrbo_ros.service import answers, queries
from flexrbo_ros.service.declarations import (EVALUATE_DESIGNS, EVALUATE_RELIABILITY, NAMESPACE, RELIABILITY,
                                              RELIABILITY_NODE, ServiceDefaults)
from flexrbo_ros.service.evaluate import evaluate_designs, evaluate_reliability, seconds_per_run

from .rosutil import declare_options, fill, model_parameters, spin_node

#: depth of the services' request (and response) queues
SERVICE_QUEUE = 1000
#: sampling requests of at least this many model runs are logged when they start
LONG_REQUEST = 100_000
#: linear sampling requests of at least this many runs update the cost per run
OBSERVED_RUNS = 20_000
#: the parameters that make up the request defaults and limits
_DEFAULTS_FIELDS = tuple(f for f in RELIABILITY_NODE.names if f in ServiceDefaults.__dataclass_fields__)


class ReliabilityNode(Node):
    """Serves EvaluateReliability and EvaluateDesigns; see the module docstring."""

    def __init__(self, **kwargs: Any):
        super().__init__(RELIABILITY, namespace=NAMESPACE, **kwargs)
        values = declare_options(self, RELIABILITY_NODE)
        self.max_concurrent = values["max_concurrent"]
        parallel.set_threads(values["model_threads"])
        self.params = model_parameters(self)
        self.defaults = ServiceDefaults(**{name: values[name] for name in _DEFAULTS_FIELDS})
        self.seconds_per_run = seconds_per_run(self.params)

        self._pool = concurrent.futures.ThreadPoolExecutor(max_workers=self.max_concurrent,
                                                           thread_name_prefix="evaluation")
        self._wake = self.create_guard_condition(lambda: None)
        self._closing = threading.Event()
        group = ReentrantCallbackGroup()
        # a deep request queue: the default (keep last 10) drops requests of a burst
        # (many clients at once, or one client sending many) before they are taken
        qos = QoSProfile(depth=SERVICE_QUEUE, reliability=ReliabilityPolicy.RELIABLE)
        self.create_service(EvaluateReliability, f"~/{EVALUATE_RELIABILITY}", self._on_evaluate_reliability,
                            qos_profile=qos, callback_group=group)
        self.create_service(EvaluateDesigns, f"~/{EVALUATE_DESIGNS}", self._on_evaluate_designs, qos_profile=qos,
                            callback_group=group)
        self.get_logger().info(f"serving {self.get_fully_qualified_name()}/{EVALUATE_RELIABILITY} and "
                               f".../{EVALUATE_DESIGNS} (defaults: {self.defaults.method}, {self.defaults.fidelity}, "
                               f"{self.defaults.uncertainty}; {self.max_concurrent} at a time)")

    # -- computing off the executor -------------------------------------------------------
    async def _compute(self, fn: Callable[..., Any], *args: Any) -> tuple[Any, float]:
        """Run ``fn(*args)`` in the pool and await it without blocking an executor thread:
        its result and its own time [s] (the wait for a free thread left out)."""
        done: Future = Future()

        def timed() -> tuple[Any, float]:
            t = time.perf_counter()
            return fn(*args), time.perf_counter() - t

        def finished(cf: concurrent.futures.Future) -> None:
            if self._closing.is_set():
                return  # the node is going away: nobody awaits this answer any more
            exc = cf.exception()
            if exc is not None:
                done.set_exception(exc)
            else:
                done.set_result(cf.result())
            try:
                self._wake.trigger()  # wake the executor: it resumes the awaiting coroutine
            except InvalidHandle:  # destroyed between the check above and here
                pass

        self._pool.submit(timed).add_done_callback(finished)
        return await done

    def _log_if_long(self, what: str, q: queries.ReliabilityQuery) -> None:
        """Say when a sampling request of at least LONG_REQUEST model runs starts (an
        operator sees why the worker is busy)."""
        if q.sample_runs >= LONG_REQUEST:
            self.get_logger().info(f"{what}: started {len(q.designs)} design(s) x {q.samples} {q.method} samples")

    def _observed(self, q: queries.ReliabilityQuery, elapsed_s: float) -> None:
        """Follow the model's cost per run with what large linear sampling requests of
        EvaluateReliability take here (the start-up measure may have met a busier or a
        quieter machine). Not EvaluateDesigns: its designs may come from the cache of
        answers or be skipped as infeasible, so its time is no cost per run."""
        if q.sample_runs >= OBSERVED_RUNS and q.fidelity == "linear":
            self.seconds_per_run = 0.5 * (self.seconds_per_run + elapsed_s / q.sample_runs)

    def _refused(self, what: str, message: str) -> None:
        self.get_logger().warning(f"{what} refused: {message}", throttle_duration_sec=2.0)

    # -- services ----------------------------------------------------------------------
    async def _on_evaluate_reliability(self, request, response):
        d = request.design
        try:
            query = queries.reliability_query([d.hub_inertia, d.thickness, d.width], request.method, request.samples,
                                              request.seed, request.fidelity, request.uncertainty,
                                              defaults=self.defaults, params=self.params,
                                              seconds_per_run=self.seconds_per_run)
        except queries.RequestError as exc:
            self._refused("evaluate_reliability", str(exc))
            return fill(response, answers.refusal_reliability_fields(str(exc), request.method))
        self._log_if_long("evaluate_reliability", query)
        try:
            fields, elapsed_s = await self._compute(evaluate_reliability, query, self.params)
            self._observed(query, elapsed_s)
        except Exception as exc:  # the library refused (ValueError) or failed: answer, keep serving
            self._refused("evaluate_reliability", f"{type(exc).__name__}: {exc}")
            return fill(response, answers.refusal_reliability_fields(f"evaluation failed: {exc}", query.method))
        return fill(response, fields)

    async def _on_evaluate_designs(self, request, response):
        try:
            designs = [[d.hub_inertia, d.thickness, d.width] for d in request.designs]
            query = queries.designs_query(
                designs if designs else [], bool(request.compute_reliability), request.method, request.samples,
                request.seed, request.fidelity, request.uncertainty, request.sigma_samples, request.sigma_seed,
                list(request.quantities), bool(request.skip_infeasible_reliability),
                defaults=self.defaults, params=self.params, seconds_per_run=self.seconds_per_run)
        except queries.RequestError as exc:
            self._refused("evaluate_designs", str(exc))
            response.success = False
            response.message = str(exc)
            return response
        if query.compute_reliability:
            self._log_if_long("evaluate_designs", query.reliability)
        try:
            records, elapsed_s = await self._compute(evaluate_designs, query, self.params)
        except Exception as exc:
            self._refused("evaluate_designs", f"{type(exc).__name__}: {exc}")
            response.success = False
            response.message = f"evaluation failed: {exc}"
            return response
        response.objectives = [fill(Objectives(), r) for r in records]
        response.success = True
        response.elapsed_s = elapsed_s
        what = "objectives" + (f" and {query.reliability.method} reliability" if query.compute_reliability else "")
        response.message = f"{len(records)} designs: {what} in {response.elapsed_s:.3f} s"
        self.get_logger().debug(response.message)
        return response

    def prepare_shutdown(self, executor=None) -> None:
        """Computations in flight are abandoned (their answers could not be sent)."""
        self._closing.set()
        self._pool.shutdown(wait=False, cancel_futures=True)

    def destroy_node(self) -> None:
        self.prepare_shutdown()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    # executor threads: the coroutines only validate and await, so a few threads suffice
    code = spin_node(ReliabilityNode, threads=4, args=args)
    # the node and rclpy are shut down; a computation still running in the pool (a long
    # MCS) would hold the interpreter's exit until it ends, for an answer nobody can get
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    sys.exit(main())
