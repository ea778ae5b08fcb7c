"""The reliability servers of the graph as one evaluator of populations.

- :class:`ServerPool` finds every server of type ``flexrbo_interfaces/srv/EvaluateDesigns``
  (by type, not by name: ``reliability_1``, ``reliability_2``, ... on this machine or others
  in the domain), cuts a population into chunks and gathers the answers in design order. A
  call that fails, times out or whose server vanishes is sent again to another server; a
  straggler gets a backup call on an idle server (the bookkeeping is :mod:`.work_split`).
- :class:`RemoteEvaluator` is the optimisation library's population evaluator over that
  pool: it shares with the in-process evaluator the quantities a problem needs and the
  rule that leaves out the reliability of designs violating h1/h2
  (:class:`~flexrbo_ros.optimisation.evaluation.PopulationEvaluator`).

The requests carry every evaluation setting explicitly (method, samples, seeds, n_s,
fidelity, uncertainty), so the servers' own defaults never change a result. The library's
answer for a design does not depend on the other designs of its batch (common random
numbers, a per-sample peak search), so however a generation is split, and whichever
server answers, a run equals the in-process run with the same seed.
"""

from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from flexrbo_interfaces.msg import Design
from flexrbo_interfaces.srv import EvaluateDesigns
from flexrbo_ros.optimisation.evaluation import PopulationEvaluator
from flexrbo_ros.reliability.limit_state import DEFAULT_SAMPLES
from flexrbo_ros.service.answers import quantities_of
from flexrbo_ros.service.declarations import EVALUATE_DESIGNS_TYPE, QUANTITIES

from .rosutil import fill, to_dict
from .work_split import Assignment, BatchFailed, Gather

#: [s] between graph checks (servers gone or back), timeouts and straggler checks of a batch
GRAPH_CHECK = 0.2
#: [s] between two liveness probes of a server (a parameter request to its node)
PROBE_PERIOD = 1.0
#: [s] a server that answered nothing, neither a probe nor a request, this long is taken as
#: dead: its service name may stay in the graph long after (held by this node's clients,
#: and by the middleware until its lease ends)
DEAD_AFTER = 5.0
#: [s] between two "waiting for a server" reports while no server is alive
WAIT_REPORT = 5.0


class Liveness:
    """Which servers answer, told within seconds: each server's node is asked for a
    parameter (``~/get_parameters``, which a worker answers while it computes) every
    PROBE_PERIOD; one that answers nothing for DEAD_AFTER is dead until it answers again
    (a worker restarted under its name does, and is used again)."""

    def __init__(self, node: Node, group):
        self.node, self.group = node, group
        self._clients: dict[str, Any] = {}
        self._probes: dict[str, tuple[float, Any]] = {}  #: server -> (sent at, future)
        self.last_seen: dict[str, float] = {}
        self.dead: set[str] = set()
        self._back: list[str] = []

    def seen(self, server: str, now: float) -> bool:
        """``server`` answered: True when it was dead (it is back)."""
        self.last_seen[server] = now
        back = server in self.dead
        self.dead.discard(server)
        if back:
            self._back.append(server)
        return back

    def grace(self, servers, now: float) -> None:
        """A batch starts with ``servers``: the silence of each counts from now, unless a
        probe to it is still unanswered (a server cut off between two short batches must
        not look fresh again at every batch)."""
        for server in servers:
            sent = self._probes.get(server)
            if sent is None or sent[1].done():
                self.last_seen[server] = now

    def came_back(self) -> list[str]:
        """Events ``"<node> back"`` of the servers found back since the last call."""
        back, self._back = self._back, []
        return [f"{server.rsplit('/', 1)[0]} back" for server in back]

    def probe(self, servers, now: float) -> None:
        """Ask each of ``servers`` not asked in the last PROBE_PERIOD (a live one: nor with a
        probe in flight for less than DEAD_AFTER)."""
        from rcl_interfaces.srv import GetParameters

        for server in servers:
            sent = self._probes.get(server)
            client = self._client(server)
            if server in self.dead:  # asked again every period, once matched: a restart answers at once
                if not client.service_is_ready() or (sent is not None and now - sent[0] < PROBE_PERIOD):
                    continue
            elif sent is not None and (now - sent[0] < PROBE_PERIOD or (not sent[1].done() and now - sent[0] < DEAD_AFTER)):
                continue
            if sent is not None and not sent[1].done():
                client.remove_pending_request(sent[1])  # unanswered: no leak of pending futures
            fut = client.call_async(GetParameters.Request(names=[]))
            fut.add_done_callback(lambda f, s=server: f.cancelled() or f.exception() or self.seen(s, time.monotonic()))
            self._probes[server] = (now, fut)

    def silent(self, server: str, now: float) -> bool:
        """No answer from ``server`` for DEAD_AFTER (it is then counted dead)."""
        if now - self.last_seen.setdefault(server, now) > DEAD_AFTER:
            self.dead.add(server)
            return True
        return False

    def _client(self, server: str):
        from rcl_interfaces.srv import GetParameters

        if server not in self._clients:
            self._clients[server] = self.node.create_client(GetParameters, f"{server.rsplit('/', 1)[0]}/get_parameters",
                                                            callback_group=self.group)
        return self._clients[server]


class Cancelled(RuntimeError):
    """The goal was cancelled (or the node stopped) while a generation waited for servers."""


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
        self.include = include  #: optional filter of the service names (e.g. one namespace)
        self.group = ReentrantCallbackGroup()
        self._clients: dict[str, Any] = {}
        self._lock = threading.Lock()
        self.slow: set[str] = set()  #: overtaken by a backup in the last batch: not first in the next
        self.liveness = Liveness(node, self.group)
        self.time_per_design: float | None = None  #: running estimate [s]
        self.last_report: BatchReport | None = None
        #: set when the node shuts down: a batch in flight stops at once (Cancelled)
        self.stopping = threading.Event()

    def check_stopping(self) -> None:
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
        """Servers in the graph whose client has matched them (requests get through), but
        those found dead (see :class:`Liveness`)."""
        return [n for n in self.names_in_graph() if n not in self.liveness.dead and self.client(n).service_is_ready()]

    def wait_for_servers(self, timeout: float, cancel: Callable[[], bool] | None = None,
                         settle: float = 0.0) -> list[str]:
        """The ready servers, once there is at least one. With ``settle`` > 0, also wait
        up to that long for every server in the graph to become ready (a client matches
        its server a moment after the server shows up), so that a run starting right
        after the servers does not see only some of them."""
        deadline = time.monotonic() + timeout
        while True:
            self.check_stopping()
            self.liveness.probe([n for n in self.names_in_graph() if n in self.liveness.dead], time.monotonic())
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
                 cancel: Callable[[], bool] | None = None,
                 on_wait: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
        """Objectives fields of every design, gathered from the servers (design order);
        ``on_wait(text)`` is told every WAIT_REPORT while no server is alive."""
        servers = self.wait_for_servers(self.settings.discovery_timeout, cancel)
        batch = _Batch(self, designs, request, servers, n_chunks, cancel, on_wait)
        try:
            batch.run()
        finally:
            batch.abandon_outstanding()
        self.last_report = batch.report()
        if batch.gather.failed:
            raise BatchFailed(batch.gather.error)
        self.slow = batch.gather.slow_servers()
        rate = batch.gather.time_per_item()
        if rate is not None:
            self.time_per_design = rate if self.time_per_design is None else 0.5 * (self.time_per_design + rate)
        return [item for part in batch.gather.results() for item in part]


class _Batch:
    """One population sent to the pool: its calls in flight and the answers coming back."""

    def __init__(self, pool: ServerPool, designs: np.ndarray, request: Mapping[str, Any], servers: list[str],
                 n_chunks: int | None, cancel: Callable[[], bool] | None, on_wait: Callable[[str], None] | None):
        s = pool.settings
        self.pool, self.designs, self.cancel, self.on_wait = pool, designs, cancel, on_wait
        self.template = {k: v for k, v in request.items() if k != "designs"}
        self.t0 = time.monotonic()
        self.gather = Gather(len(designs), servers, now=self.t0, n_chunks=n_chunks, max_attempts=s.max_attempts,
                             call_timeout=s.call_timeout, slack=s.slack, min_wait=s.min_wait,
                             prior_time_per_item=pool.time_per_design)
        self.answers: queue.Queue = queue.Queue()
        self.futures: dict[int, tuple[Any, Any, int]] = {}
        self.server_s: list[float] = []
        self.waiting_since: float | None = None
        self.reported = 0.0
        pool.liveness.grace(servers, self.t0)
        self.gather.events.extend(pool.liveness.came_back())

    def send(self, a: Assignment) -> None:
        req = fill(EvaluateDesigns.Request(), self.template)
        req.designs = [Design(hub_inertia=float(x[0]), thickness=float(x[1]), width=float(x[2]))
                       for x in self.designs[a.lo:a.hi]]
        client = self.pool.client(a.server)
        fut = client.call_async(req)
        self.futures[a.token] = (client, fut, a.size)
        fut.add_done_callback(lambda f, tok=a.token: self.answers.put((tok, f)))

    def run(self) -> None:
        for a in self.gather.start(self.t0, avoid=self.pool.slow):
            self.send(a)
        next_check = self.t0 + GRAPH_CHECK
        while not self.gather.complete and not self.gather.failed:
            self.pool.check_stopping()
            try:
                token, fut = self.answers.get(timeout=0.05)
            except queue.Empty:
                token = None
            now = time.monotonic()
            if token is not None:
                self.on_answer(token, fut, now)
            elif now >= next_check:
                next_check = now + GRAPH_CHECK
                self.check_graph(now)

    def on_answer(self, token: int, fut: Any, now: float) -> None:
        g = self.gather
        server = next((a.server for a in g.outstanding() if a.token == token), None)
        try:
            res, err = fut.result(), None
        except Exception as exc:  # transport failure of this call
            res, err = None, f"{type(exc).__name__}: {exc}"
        if res is None and err is None:
            err = "no response"
        if server is not None:
            self.pool.slow.discard(server)
            self.pool.liveness.seen(server, now)
        if err is not None:
            retries = g.on_failure(token, err, now)
        elif not res.success:
            g.refuse(f"a reliability server refused the request: {res.message}")
            retries = []
        elif len(res.objectives) != self.futures[token][2]:
            retries = g.on_failure(token, f"{len(res.objectives)} answers for the chunk", now)
        else:
            if g.on_result(token, [to_dict(o) for o in res.objectives], now):
                self.server_s.append(float(res.elapsed_s))
            retries = []
        for a in retries:
            self.send(a)

    def check_graph(self, now: float) -> None:
        """Servers gone (out of the graph, or silent) or back, timeouts, stragglers; and how
        long no server has been up."""
        g, pool, live = self.gather, self.pool, self.pool.liveness
        present = set(pool.names_in_graph())
        live.probe(present, now)
        g.events.extend(live.came_back())
        for server in list(g.alive):
            if server not in present or live.silent(server, now):
                why = "out of the graph" if server not in present else f"silent for {DEAD_AFTER:g} s"
                g.events.append(f"{server.rsplit('/', 1)[0]} lost ({why})")
                for a in g.server_lost(server, now):
                    self.send(a)
        for server in present:
            if server not in g.alive and server not in live.dead and pool.client(server).service_is_ready():
                g.add_server(server)  # new, or back (restarted under the same name)
                pool.slow.discard(server)
        for a in g.poll(now):
            self.send(a)
        self._check_waiting(now)

    def _check_waiting(self, now: float) -> None:
        """While no server is alive: report the wait, and fail after discovery_timeout."""
        g, timeout = self.gather, self.pool.settings.discovery_timeout
        if not g.waiting_for_server:
            self.waiting_since = None
            return
        self.waiting_since = self.waiting_since or now
        if self.cancel is not None and self.cancel():
            raise Cancelled("cancelled while waiting for a reliability server")
        if self.on_wait is not None and now - self.reported >= WAIT_REPORT:
            self.reported = now
            self.on_wait(f"waiting for a reliability server: none alive for {now - self.waiting_since:.0f} s "
                         f"(the goal fails after {timeout:g} s)")
        if now - self.waiting_since > timeout:
            g.error = f"every reliability server vanished and none came back within {timeout:g} s"

    def abandon_outstanding(self) -> None:
        """Calls still outstanding (superseded or lost): no leak of pending futures."""
        for client, fut, _ in self.futures.values():
            if not fut.done():
                try:
                    client.remove_pending_request(fut)
                except Exception:  # already answered in between
                    pass

    def report(self) -> BatchReport:
        return BatchReport(len(self.designs), time.monotonic() - self.t0, self.gather.answered_by(),
                           list(self.gather.events), self.server_s)


@dataclass
class RemoteEvaluator(PopulationEvaluator):
    """``evaluator(X) -> {quantity: (K,)}`` through the reliability services: the same
    quantities and the same skipping as the in-process evaluator (see
    :class:`~flexrbo_ros.optimisation.evaluation.PopulationEvaluator`)."""

    pool: ServerPool | None = None
    n_chunks: int | None = None
    cancel: Callable[[], bool] | None = None
    log: Callable[[str], None] | None = None
    on_wait: Callable[[str], None] | None = None
    batches: int = 0

    def request(self, want, skip: bool) -> dict[str, Any]:
        e = self.settings
        samples = 0 if e.method == "form" else int(e.samples or DEFAULT_SAMPLES[e.method])
        return {"compute_reliability": "reliability" in want, "method": e.method, "samples": samples,
                "seed": int(e.seed), "fidelity": e.fidelity, "uncertainty": e.uncertainty,
                "sigma_samples": int(e.sigma_samples), "sigma_seed": int(e.sigma_seed),
                "quantities": [q for q in want if q != "reliability"] or ["static_tip_deflection"],
                "skip_infeasible_reliability": bool(skip)}

    def compute(self, X: np.ndarray, want: tuple[str, ...], skip: bool) -> dict[str, np.ndarray]:
        q = quantities_of(self.pool.evaluate(X, self.request(want, skip), n_chunks=self.n_chunks,
                                             cancel=self.cancel, on_wait=self.on_wait))
        # what was asked for, and whatever else came back computed (h1/h2 inputs)
        out = {name: q[name] for name in QUANTITIES if name in want or np.all(np.isfinite(q[name]))}
        if "reliability" in want:
            out.update(reliability=q["reliability"], beta=q["beta"], reliability_evaluations=q["model_evaluations"],
                       reliability_converged=q["reliability_converged"])
        self.batches += 1
        self._log_batch()
        return out

    def _log_batch(self) -> None:
        rep = self.pool.last_report
        if self.log is None or rep is None:
            return
        shares = ", ".join(f"{name.rsplit('/', 2)[-2]} {n}" for name, n in sorted(rep.answered_by.items()))
        slowest = f", slowest worker {max(rep.server_s):.3f} s" if rep.server_s else ""
        self.log(f"batch {self.batches}: {rep.designs} designs in {rep.elapsed_s:.3f} s ({shares}){slowest}"
                 + (f"; {'; '.join(rep.events)}" if rep.events else ""))
