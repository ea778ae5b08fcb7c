"""``optimiser`` node: reliability-based optimisation as an action, evaluated by the
reliability servers it discovers.

- Action server ``~/optimise`` (flexrbo_interfaces/action/Optimise): one goal runs one
  Table 3 problem with :func:`flexrbo_ros.optimisation.optimise` (the in-process driver:
  same algorithm, seeds, checkpoints and result JSON as ``flexrbo optimise``); feedback
  after every generation; cancel stops after the current generation (checkpointed).
  Goals are accepted and then validated: a refused goal ends at once, aborted, with
  ``success: false`` and the reason in ``message``. One goal runs at a time: a goal sent
  meanwhile is rejected.
- The driver's evaluator is :class:`RemoteEvaluator`: each generation's population is
  cut into chunks and sent to every server of type ``flexrbo_interfaces/srv/EvaluateDesigns``
  in its namespace (found by type, not by name: ``reliability_1``, ``reliability_2``,
  ... on this machine or others in the domain; parameter ``server_namespace``: empty,
  the default, for the optimiser's own namespace, ``/`` for the whole graph), the
  answers are gathered in design order.
  A call that fails, times out or whose server vanishes is sent again to another server;
  a straggler gets a backup call on an idle server (see :mod:`.work_split`). The number
  of chunks is fixed for a run (``chunks``, default: the servers found when it starts).
- Headless: with the ``problem`` parameter set, the node runs that problem once with
  its parameters, writes the results, prints a summary and exits 0 (1 on failure).

The requests carry every evaluation setting explicitly (method, samples, seeds, n_s,
fidelity, uncertainty), so the servers' own defaults never change a result, and ask only
for the quantities the problem needs, skipping the reliability of designs that violate
h1/h2 exactly where the in-process evaluator does. The library's answer for a design does
not depend on the other designs of its batch (common random numbers, a per-sample peak
search), so however a generation is split, and whichever server answers, a run equals
the in-process run with the same seed (the tests check it bit for bit).
"""

from __future__ import annotations

import json
import math
import os
import queue
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from flexrbo_interfaces.action import Optimise
from flexrbo_interfaces.msg import Design, Objectives
from flexrbo_interfaces.srv import EvaluateDesigns

from . import conversions as cv
from .rosutil import EVALUATE_DESIGNS_TYPE, NAMESPACE, declare, fill, model_parameters, spin_node, string_array, to_dict
from .work_split import Assignment, BatchFailed, Gather

NODE_NAME = "optimiser"
#: [s] between graph checks (servers gone or back), timeouts and straggler checks of a batch
GRAPH_CHECK = 0.2


class Cancelled(RuntimeError):
    """The goal was cancelled while a generation waited for servers."""


# ----------------------------------------------------------------------------- servers
@dataclass
class PoolSettings:
    call_timeout: float = 120.0  #: [s] hard limit of one call
    discovery_timeout: float = 30.0  #: [s] waiting for a first server (or a server again)
    max_attempts: int = 4  #: failed attempts of one chunk before the batch fails
    slack: float = 3.0  #: a call slower than slack x the median time per design ...
    min_wait: float = 2.0  #: ... plus this [s] gets a backup call on an idle server


@dataclass
class BatchReport:
    designs: int
    elapsed_s: float
    answered_by: dict[str, int]
    events: list[str] = field(default_factory=list)
    #: each used answer's own ``elapsed_s`` [s] (the server's time from request to
    #: response): what the batch spent computing, apart from transport and waiting
    server_s: list[float] = field(default_factory=list)


class ServerPool:
    """The EvaluateDesigns servers of the graph, and the gathering of one batch."""

    def __init__(self, node: Node, settings: PoolSettings, service_type: str = EVALUATE_DESIGNS_TYPE,
                 include: Callable[[str], bool] | None = None):
        self.node = node
        self.settings = settings
        self.service_type = service_type
        self.include = include  #: optional filter of the service names (e.g. one server only)
        self.group = ReentrantCallbackGroup()
        self._clients: dict[str, Any] = {}
        self._lock = threading.Lock()
        self.slow: set[str] = set()  #: overtaken by a backup, not heard of since
        self.time_per_design: float | None = None  #: running estimate [s]
        self.last_report: BatchReport | None = None
        #: set when the node shuts down: a batch in flight stops at once (Cancelled)
        self.stopping = threading.Event()

    def _check_stopping(self) -> None:
        if self.stopping.is_set():
            raise Cancelled("the optimiser is shutting down")

    # -- discovery ------------------------------------------------------------------------
    def names_in_graph(self) -> list[str]:
        return sorted(name for name, types in self.node.get_service_names_and_types()
                      if self.service_type in types and (self.include is None or self.include(name)))

    def client(self, name: str):
        with self._lock:
            c = self._clients.get(name)
            if c is None:
                c = self.node.create_client(EvaluateDesigns, name, callback_group=self.group)
                self._clients[name] = c
            return c

    def ready(self) -> list[str]:
        """Servers in the graph whose client has matched them (requests get through)."""
        return [n for n in self.names_in_graph() if self.client(n).service_is_ready()]

    def wait_for_servers(self, timeout: float, cancel: Callable[[], bool] | None = None,
                         settle: float = 0.0) -> list[str]:
        """The ready servers, once there is at least one. With ``settle`` > 0, also wait
        up to that long for every server in the graph to become ready (a client matches
        its server a moment after the server shows up), so that a run starting right
        after the servers does not see only some of them."""
        deadline = time.monotonic() + timeout
        while True:
            self._check_stopping()
            found = self.ready()
            if found and settle > 0:
                t_settle = time.monotonic() + settle
                while time.monotonic() < t_settle:
                    time.sleep(0.1)
                    in_graph, found = self.names_in_graph(), self.ready()
                    if len(found) >= len(in_graph):
                        break
            if found:
                return found
            if cancel is not None and cancel():
                raise Cancelled("cancelled while waiting for a reliability server")
            if time.monotonic() > deadline:
                raise BatchFailed(f"no {self.service_type} server found within {timeout:g} s "
                                  "(start one: reliability_node, or 'flexrbo up')")
            time.sleep(0.1)

    # -- one batch ------------------------------------------------------------------------
    def evaluate(self, designs: np.ndarray, request: Mapping[str, Any], *, n_chunks: int | None = None,
                 cancel: Callable[[], bool] | None = None) -> list[dict[str, Any]]:
        """Objectives fields of every design, gathered from the servers (design order)."""
        K = len(designs)
        s = self.settings
        servers = self.wait_for_servers(s.discovery_timeout, cancel)
        t0 = time.monotonic()
        g = Gather(K, servers, now=t0, n_chunks=n_chunks, max_attempts=s.max_attempts, call_timeout=s.call_timeout,
                   slack=s.slack, min_wait=s.min_wait, prior_time_per_item=self.time_per_design)
        answers: queue.Queue = queue.Queue()
        futures: dict[int, tuple[Any, Any]] = {}
        server_s: list[float] = []

        def send(a: Assignment) -> None:
            req = fill(EvaluateDesigns.Request(), {k: v for k, v in request.items() if k != "designs"})
            req.designs = [Design(hub_inertia=float(x[0]), thickness=float(x[1]), width=float(x[2]))
                           for x in designs[a.lo:a.hi]]
            client = self.client(a.server)
            fut = client.call_async(req)
            futures[a.token] = (client, fut, a.size)
            fut.add_done_callback(lambda f, tok=a.token: answers.put((tok, f)))

        for a in g.start(t0, avoid=self.slow):
            send(a)
        waiting_since = None
        next_check = t0 + GRAPH_CHECK
        while not g.complete:
            if g.failed:
                break
            self._check_stopping()
            try:
                token, fut = answers.get(timeout=0.05)
            except queue.Empty:
                token = None
            now = time.monotonic()
            if token is not None:
                server = next((a.server for a in g.outstanding() if a.token == token), None)
                try:
                    res = fut.result()
                except Exception as exc:  # transport failure of this call
                    res, err = None, f"{type(exc).__name__}: {exc}"
                else:
                    err = None if res is not None else "no response"
                if server is not None:
                    self.slow.discard(server)
                if err is not None:
                    for a in g.on_failure(token, err, now):
                        send(a)
                elif not res.success:
                    g.refuse(f"a reliability server refused the request: {res.message}")
                elif len(res.objectives) != futures[token][2]:
                    for a in g.on_failure(token, f"{len(res.objectives)} answers for the chunk", now):
                        send(a)
                elif g.on_result(token, [to_dict(o) for o in res.objectives], now):
                    server_s.append(float(res.elapsed_s))
                continue
            if now < next_check:
                continue
            next_check = now + GRAPH_CHECK
            # servers gone or back, timeouts, stragglers
            present = set(self.names_in_graph())
            for server in list(g.alive):
                if server not in present:
                    for a in g.server_lost(server, now):
                        send(a)
            for server in present:
                if server not in g.alive and server not in g.lost and self.client(server).service_is_ready():
                    g.add_server(server)
                elif server in g.lost and self.client(server).service_is_ready():
                    g.add_server(server)  # came back (restarted under the same name)
            for a in g.poll(now):
                send(a)
            if g.waiting_for_server:
                waiting_since = waiting_since or now
                if cancel is not None and cancel():
                    raise Cancelled("cancelled while waiting for a reliability server")
                if now - waiting_since > s.discovery_timeout:
                    g.error = (f"every reliability server vanished and none came back within "
                               f"{s.discovery_timeout:g} s")
            else:
                waiting_since = None
        # abandon the calls still outstanding (superseded or lost): no leak of pending futures
        for token, (client, fut, _) in futures.items():
            if not fut.done():
                try:
                    client.remove_pending_request(fut)
                except Exception:  # already answered in between
                    pass
        report = BatchReport(K, time.monotonic() - t0, g.answered_by(), list(g.events), server_s)
        self.last_report = report
        if g.failed:
            raise BatchFailed(g.error)
        self.slow |= g.slow_servers()
        rate = g.time_per_item()
        if rate is not None:
            self.time_per_design = rate if self.time_per_design is None else 0.5 * (self.time_per_design + rate)
        return [item for part in g.results() for item in part]


# ----------------------------------------------------------------------------- evaluator
class RemoteEvaluator:
    """``evaluator(X) -> {quantity: (K,)}`` through the reliability services.

    Mirrors :class:`flexrbo_ros.optimisation.evaluation.InProcessEvaluator`: the same
    quantities, the same skipping of the reliability of infeasible designs for type II
    problems (0 in the value pymoo sees, flagged in ``reliability_skipped``), the same
    ``reliability_evaluations``."""

    def __init__(self, pool: ServerPool, spec: Any, evaluation: Any, *, quantities: Sequence[str] | None = None,
                 skip_infeasible_reliability: bool = True, n_chunks: int | None = None,
                 cancel: Callable[[], bool] | None = None, log: Callable[[str], None] | None = None):
        self.pool = pool
        self.spec = spec
        self.evaluation = evaluation
        self.quantities = tuple(quantities) if quantities is not None else None
        self.skip_infeasible_reliability = skip_infeasible_reliability
        self.n_chunks = n_chunks
        self.cancel = cancel
        self.log = log
        self.model_runs = 0
        self.batches = 0

    def request(self, want: Sequence[str], skip: bool) -> dict[str, Any]:
        from flexrbo_ros.reliability.limit_state import DEFAULT_SAMPLES

        e = self.evaluation
        samples = 0 if e.method == "form" else int(e.samples or DEFAULT_SAMPLES[e.method])
        return {"compute_reliability": "reliability" in want, "method": e.method, "samples": samples,
                "seed": int(e.seed), "fidelity": e.fidelity, "uncertainty": e.uncertainty,
                "sigma_samples": int(e.sigma_samples), "sigma_seed": int(e.sigma_seed),
                "quantities": [q for q in want if q != "reliability"] or ["static_tip_deflection"],
                "skip_infeasible_reliability": bool(skip)}

    def __call__(self, X) -> dict[str, np.ndarray]:
        X = np.asarray(X, dtype=float)
        want = self.quantities if self.quantities is not None else tuple(self.spec.required)
        skip = (self.skip_infeasible_reliability and "reliability" in want and self.quantities is None
                and self.spec.operational_constraints and not self.spec.reliability_constraint)
        fields = self.pool.evaluate(X, self.request(want, skip), n_chunks=self.n_chunks, cancel=self.cancel)
        q = cv.quantities_of(fields)
        # what was asked for, and whatever else came back computed (h1/h2 inputs)
        out: dict[str, np.ndarray] = {name: q[name] for name in cv.QUANTITIES
                                      if name in want or np.all(np.isfinite(q[name]))}
        if "reliability" in want:
            rel = q["reliability"]
            skipped = np.isnan(rel) if skip else np.zeros(len(X), bool)
            out["reliability"] = np.where(skipped, 0.0, rel)
            out["beta"] = q["beta"]
            out["reliability_evaluations"] = q["model_evaluations"]
            out["reliability_converged"] = q["reliability_converged"]
            if skip:
                out["reliability_skipped"] = skipped.astype(float)
            self.model_runs += int(np.nansum(q["model_evaluations"]))
        self.batches += 1
        rep = self.pool.last_report
        if self.log is not None and rep is not None:
            shares = ", ".join(f"{name.rsplit('/', 2)[-2]} {n}" for name, n in sorted(rep.answered_by.items()))
            slowest = f", slowest worker {max(rep.server_s):.3f} s" if rep.server_s else ""
            self.log(f"batch {self.batches}: {rep.designs} designs in {rep.elapsed_s:.3f} s ({shares}){slowest}"
                     + (f"; {'; '.join(rep.events)}" if rep.events else ""))
        return out


# ----------------------------------------------------------------------------- node
class OptimiserNode(Node):
    """See the module docstring."""

    GOAL_FIELDS = ("problem", "min_reliability", "population", "generations", "seed", "method", "fidelity",
                   "output_dir", "resume", "samples", "reliability_seed", "uncertainty", "crossover_prob", "no_plots")

    def __init__(self, **kwargs: Any):
        super().__init__(NODE_NAME, namespace=NAMESPACE, **kwargs)
        # headless run: the goal fields as parameters
        declare(self, "problem", "", "headless: run this Table 3 problem once, write the results and exit",
                read_only=True)
        declare(self, "min_reliability", 0.0, "headless: R(l) of types I and III", read_only=True, lo=0.0, hi=1.0)
        declare(self, "population", 45, "headless: population size", read_only=True, lo=4, hi=100_000)
        declare(self, "generations", 100, "headless: generations (the initial population counts)", read_only=True,
                lo=1, hi=1_000_000)
        declare(self, "seed", 1, "headless: seed of the optimiser", read_only=True, lo=0)
        declare(self, "method", "form", "headless: reliability method form | mcs | lhs | is", read_only=True)
        declare(self, "samples", 0, "headless: samples of the sampling methods (0: library default)",
                read_only=True, lo=0)
        declare(self, "reliability_seed", 0, "headless: seed of the reliability samples", read_only=True, lo=0)
        declare(self, "uncertainty", "lumped", "headless: lumped | field", read_only=True)
        declare(self, "fidelity", "linear", "headless: linear | nonlinear", read_only=True)
        declare(self, "crossover_prob", 0.8, "headless: SBX crossover probability", read_only=True, lo=0.0, hi=1.0)
        declare(self, "output_dir", "", "headless: folder of the results (empty: output_root/<problem>)",
                read_only=True)
        declare(self, "resume", False, "headless: continue from the checkpoint in output_dir", read_only=True)
        declare(self, "no_plots", False, "headless: do not write the PNG plots", read_only=True)
        # every run
        self.output_root = declare(self, "output_root", "results", "folder of the results of goals that name none",
                                   read_only=True)
        declare(self, "chunks", 0, "chunks per generation (0: the servers found when a run starts); fixed "
                "for a run", lo=0, hi=10_000)
        declare(self, "call_timeout", 120.0, "[s] hard limit of one EvaluateDesigns call", lo=0.1, hi=86400.0)
        declare(self, "discovery_timeout", 30.0, "[s] waiting for a reliability server", lo=0.1, hi=86400.0)
        declare(self, "max_attempts", 4, "failed attempts of one chunk before the run fails", lo=1, hi=100)
        declare(self, "straggler_slack", 3.0, "a call slower than this x the median time per design ...",
                lo=1.0, hi=1000.0)
        declare(self, "straggler_min_wait", 2.0, "... plus this [s] gets a backup call on an idle server",
                lo=0.0, hi=3600.0)
        self.service_type = declare(self, "service_type", EVALUATE_DESIGNS_TYPE,
                                    "service type of the reliability servers", read_only=True)
        model_file = declare(self, "model_file", "", "YAML file of model parameters (as --params)", read_only=True)
        declare(self, "model_overrides", [], "model parameter overrides group.name=value (as --set)",
                read_only=True)
        self.params = model_parameters(model_file, string_array(self, "model_overrides"))
        ns = declare(self, "server_namespace", "", "namespace of the reliability servers used (empty: this node's "
                     "own; '/': every server of the graph)", read_only=True)
        ns = (ns or self.get_namespace()).rstrip("/") + "/"
        if not ns.startswith("/"):
            raise ValueError(f"server_namespace must be absolute (start with '/'), got {ns.rstrip('/')!r}")
        self.server_prefix = ns

        self.pool = ServerPool(self, self._pool_settings(), self.service_type,
                               include=lambda name: name.startswith(ns))
        self._busy = threading.Lock()  # held from a goal's acceptance to its result
        self._goal_ended = -math.inf  # time.monotonic() when the last goal's result was ready
        self._action = ActionServer(self, Optimise, "~/optimise", execute_callback=self._execute,
                                    goal_callback=self._on_goal, cancel_callback=self._on_cancel,
                                    # reentrant: the cancel service must run while a goal executes
                                    callback_group=ReentrantCallbackGroup())
        self._known: list[str] = []
        self.create_timer(1.0, self._watch_servers, callback_group=ReentrantCallbackGroup())
        self.get_logger().info(f"action server {self.get_fully_qualified_name()}/optimise ready; evaluating on "
                               f"{self.service_type} servers under {ns}")

    def _watch_servers(self) -> None:
        """Log the reliability servers as they come and go (and match their clients early)."""
        ready = self.pool.ready()
        if ready != self._known:
            self._known = ready
            names = [r.rsplit('/', 1)[0] for r in ready]
            self.get_logger().info(f"reliability servers ({len(ready)}): {', '.join(names) or 'none'}")

    def _pool_settings(self) -> PoolSettings:
        p = lambda n: self.get_parameter(n).value  # noqa: E731
        return PoolSettings(call_timeout=p("call_timeout"), discovery_timeout=p("discovery_timeout"),
                            max_attempts=p("max_attempts"), slack=p("straggler_slack"),
                            min_wait=p("straggler_min_wait"))

    # -- goals ---------------------------------------------------------------------------
    def _on_goal(self, goal_request) -> GoalResponse:
        """One goal at a time: rejected while one runs (the ROS convention: the client is
        told at once). Anything else is validated in _execute, so that a refusal carries
        its reason (a rejection cannot)."""
        # the lock is taken here, not in _execute: two goals sent at once were both
        # accepted (the second then aborted as busy); _execute releases it
        if self.pool.stopping.is_set() or not self._busy.acquire(blocking=False):
            self.get_logger().warning(f"goal ({goal_request.problem!r}) rejected: busy with another optimisation "
                                      f"(one goal at a time)" if not self.pool.stopping.is_set() else
                                      f"goal ({goal_request.problem!r}) rejected: the optimiser is shutting down")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def prepare_shutdown(self, wait_s: float = 5.0, executor=None) -> None:
        """Stop a goal in flight (its batch raises Cancelled; the checkpoint keeps the
        generations done), wait up to ``wait_s`` for it, and spin ``executor`` a little
        longer so that its result reaches the client (rclpy sends it from a callback the
        executor runs), before the handles go."""
        self.pool.stopping.set()
        spin = (lambda: executor.spin_once(timeout_sec=0.05)) if executor is not None else (lambda: time.sleep(0.05))
        deadline = time.monotonic() + wait_s
        while self._busy.locked() and time.monotonic() < deadline:
            spin()
        if executor is not None and time.monotonic() - self._goal_ended < 5.0:
            end = time.monotonic() + 0.5
            while time.monotonic() < end:
                spin()

    def _on_cancel(self, goal_handle) -> CancelResponse:
        self.get_logger().info("cancel requested: stopping after the current generation")
        return CancelResponse.ACCEPT

    def job_from(self, fields: Mapping[str, Any]) -> cv.OptimiseJob:
        return cv.optimise_job(**{k: fields[k] for k in self.GOAL_FIELDS}, output_root=self.output_root)

    def run_job(self, job: cv.OptimiseJob, *, progress: Callable | None = None,
                cancel: Callable[[], bool] | None = None):
        """Run a validated job; returns (result, output paths)."""
        from flexrbo_ros.optimisation.driver import optimise
        from flexrbo_ros.optimisation.output import (BOUND_PLOTS, RUN_FILES, checkpoint_path, clear_on_first_generation,
                                                     write_outputs)
        from flexrbo_ros.optimisation.problems import REPORTED

        self.pool.settings = self._pool_settings()
        chunks = int(self.get_parameter("chunks").value)
        if chunks == 0:
            chunks = len(self.pool.wait_for_servers(self.pool.settings.discovery_timeout, cancel, settle=3.0))
        try:
            os.makedirs(job.output_dir, exist_ok=True)
        except OSError as exc:
            raise OSError(f"output_dir {job.output_dir} cannot be created: {exc.strerror or exc}") from None
        ckpt = checkpoint_path(job.output_dir)
        log = self.get_logger().info
        self.removed_note = ""  # said in the goal's result message too, not only in this log
        if job.resume and not ckpt.exists():
            self.removed_note = f"resume: no checkpoint in {job.output_dir}, so the run started afresh"
            log(self.removed_note)

        def removed(paths) -> None:
            self.removed_note = ((self.removed_note + "; " if self.removed_note else "")
                                 + f"removed the results of an earlier run in {job.output_dir}: "
                                 f"{', '.join(p.name for p in paths)}")
            log(self.removed_note)

        if not (job.resume and ckpt.exists()):
            # a fresh run: once it has its first generation (a refused or failing run
            # leaves them), nothing of an earlier run stays beside it
            progress = clear_on_first_generation(progress, job.output_dir, removed,
                                                 names=RUN_FILES[:-1] + BOUND_PLOTS, keep_folders=())
        evaluator = RemoteEvaluator(self.pool, job.spec, job.evaluation, n_chunks=chunks, cancel=cancel, log=log)
        final = RemoteEvaluator(self.pool, job.spec, job.evaluation, quantities=REPORTED,
                                skip_infeasible_reliability=False, n_chunks=1, cancel=cancel, log=log)
        self.get_logger().info(f"{job.spec.label}: population {job.settings.population}, {job.settings.generations} "
                               f"generations, seed {job.settings.seed}, {job.evaluation.method}; {chunks} chunk(s) "
                               f"per generation; output {job.output_dir}")
        res = optimise(job.spec, params=self.params, evaluation=job.evaluation, settings=job.settings,
                       evaluator=evaluator, final_evaluator=final, checkpoint=ckpt, resume=job.resume,
                       resume_generations=job.resume_generations,
                       progress=progress, cancel=cancel)
        if res.status == "cancelled" and not res.history:
            return res, []  # cancelled before its first generation: nothing of it to write, nor to remove
        paths = write_outputs(res, job.output_dir, plots=job.plots)
        files = [str(p) for p in paths.values()] + ([str(ckpt)] if ckpt.exists() else [])
        return res, files

    def _execute(self, goal_handle):
        try:
            return self._execute_locked(goal_handle)
        finally:  # taken by _on_goal
            self._goal_ended = time.monotonic()
            self._busy.release()

    def _execute_locked(self, goal_handle):
        goal = goal_handle.request
        result = Optimise.Result()
        try:
            job = self.job_from({k: getattr(goal, k) for k in self.GOAL_FIELDS})
        except cv.RequestError as exc:
            self.get_logger().warning(f"goal refused: {exc}")
            goal_handle.abort()
            result.success, result.message = False, str(exc)
            return result
        started = time.time()
        try:
            def progress(rec) -> None:
                fb = Optimise.Feedback(generation=int(rec.generation), evaluations=int(rec.evaluations),
                                       non_dominated=int(rec.n_nondominated), hypervolume=float(rec.hypervolume),
                                       elapsed_s=float(rec.elapsed_s))
                goal_handle.publish_feedback(fb)

            res, files = self.run_job(job, progress=progress, cancel=lambda: goal_handle.is_cancel_requested)
        except (BatchFailed, Cancelled, ValueError, OSError) as exc:  # OSError: e.g. output_dir not writable
            # two calls, not one with a chosen method: rclpy fixes a call site's severity
            if self.pool.stopping.is_set():
                self.get_logger().warning(f"{job.spec.label} stopped: {exc}")
            else:
                self.get_logger().error(f"{job.spec.label} stopped: {exc}")
            if goal_handle.is_cancel_requested:
                goal_handle.canceled()
            else:
                goal_handle.abort()
            result.success = False
            ckpt = os.path.join(job.output_dir, "checkpoint.pkl")  # this goal's, not an earlier run's
            kept = os.path.exists(ckpt) and os.path.getmtime(ckpt) >= started and not isinstance(exc, OSError)
            result.message = (f"{exc} (the checkpoint in {job.output_dir} keeps the generations done: resume=true)"
                              if kept else f"{exc}")
            if self.pool.stopping.is_set():
                result.message = f"the optimiser is shutting down: {result.message}"
            return result
        except Exception as exc:  # a bug: the client still gets a reason, and the node serves on
            self.get_logger().error(f"{job.spec.label} failed: {type(exc).__name__}: {exc}\n{traceback.format_exc()}")
            goal_handle.abort()
            result.success = False
            result.message = f"internal error: {type(exc).__name__}: {exc} (see the optimiser's log)"
            return result
        return self._finish(goal_handle, res, files, result)

    def _finish(self, goal_handle, res, files, result):
        from flexrbo_ros.optimisation.output import result_json

        result.solutions = [fill(Objectives(), cv.solution_fields(s)) for s in res.solutions]
        result.output_files = files
        result.evaluations = int(res.evaluations)
        result.elapsed_s = float(res.elapsed_s)
        result.result_json = json.dumps(result_json(res), allow_nan=False)
        if res.status == "cancelled":
            goal_handle.canceled()
            result.success = False
            result.message = (f"cancelled after {len(res.history)} generations; the checkpoint in "
                              f"{os.path.dirname(files[0])} resumes it" if files else
                              "cancelled before its first generation: nothing written (an earlier run's files in "
                              "its folder are left as they were)")
        else:
            goal_handle.succeed()
            result.success = True
            result.message = summary(res)
        if getattr(self, "removed_note", ""):
            result.message += f"\n({self.removed_note})"
        self.get_logger().info(result.message.splitlines()[0])
        return result

    # -- headless ------------------------------------------------------------------------
    def headless(self, executor) -> int:
        """Run the ``problem`` parameter's job once while ``executor`` spins in a thread."""
        spinner = threading.Thread(target=executor.spin, daemon=True, name="spin")
        spinner.start()
        job = None
        started = time.time()
        try:
            job = self.job_from({k: self.get_parameter(k).value for k in self.GOAL_FIELDS})
            res, files = self.run_job(job)
        except (cv.RequestError, BatchFailed, ValueError, OSError) as exc:
            print(f"optimiser_node: error: {exc}", file=sys.stderr, flush=True)
            return 1
        except (KeyboardInterrupt, Cancelled):  # SIGINT or SIGTERM: no result, like the CLI's Ctrl-C
            ckpt = os.path.join(job.output_dir, "checkpoint.pkl") if job is not None else ""
            kept = bool(ckpt) and os.path.exists(ckpt) and os.path.getmtime(ckpt) >= started
            print("optimiser_node: stopped before the run finished; no result written"
                  + (f"; the checkpoint {ckpt} keeps the generations done (-p resume:=true continues)" if kept else ""),
                  file=sys.stderr, flush=True)
            return 130
        finally:
            # stop spinning before the node and the context go away: a spin thread still
            # inside rcl at interpreter exit aborts the process ("terminate called ...")
            executor.shutdown(timeout_sec=5.0)
            spinner.join(timeout=5.0)
        print(summary(res), flush=True)
        print("wrote " + ", ".join(files), flush=True)
        return 0


def summary(res) -> str:
    """The short summary ``flexrbo optimise`` prints."""
    from flexrbo_ros.cli.optimise import _summary

    return _summary(res)


def main(args: list[str] | None = None) -> int:
    headless_run = [False]

    def after(node: OptimiserNode, executor) -> int:
        if node.get_parameter("problem").value:
            headless_run[0] = True
            return node.headless(executor)
        from .rosutil import spin_until_stopped

        spin_until_stopped(executor)
        return 0

    code = spin_node(OptimiserNode, threads=6, args=args, after=after)
    if headless_run[0]:
        # the results are on disk (written atomically) and the node is shut down: leave
        # without the interpreter's teardown, where DDS threads of the middleware have
        # been seen to abort a finished run (exit status -6 instead of 0)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


if __name__ == "__main__":
    sys.exit(main())
