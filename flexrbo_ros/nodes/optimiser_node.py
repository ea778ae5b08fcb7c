"""``optimiser`` node: reliability-based optimisation as an action, evaluated by the
reliability servers it discovers.

- Action server ``~/optimise`` (flexrbo_interfaces/action/Optimise): one goal runs one
  Table 3 problem through the project's run pipeline (:class:`flexrbo_ros.optimisation.run.Run`:
  the same algorithm, seeds, checkpoints and result files as ``flexrbo optimise``);
  feedback after every generation; cancel stops after the current generation
  (checkpointed). Goals are accepted and then validated: a refused goal ends at once,
  aborted, with ``success: false`` and the reason in ``message``. One goal runs at a time:
  a goal sent meanwhile is rejected.
- The evaluator is :class:`~.server_pool.RemoteEvaluator`: each generation is split among
  every EvaluateDesigns server of its namespace (parameter ``server_namespace``: empty, the
  default, for the optimiser's own namespace, ``/`` for the whole graph). The number of
  chunks is fixed for a run (``chunks``, default: the servers found when it starts).
- Headless: with the ``problem`` parameter set, the node runs that problem once with its
  parameters, writes the results, prints a summary and exits 0 (1 on failure, 130 when
  stopped by SIGINT or SIGTERM first).
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time
import traceback
from typing import Any, Callable, Mapping

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from flexrbo_interfaces.action import Optimise
from flexrbo_interfaces.msg import Objectives
from flexrbo_ros.optimisation.output import result_json
from flexrbo_ros.optimisation.problems import REPORTED
from flexrbo_ros.optimisation.run import Run, RunOutcome
from flexrbo_ros.service.answers import solution_fields
from flexrbo_ros.service.declarations import NAMESPACE, OPTIMISE, OPTIMISE_GOAL, OPTIMISER, OPTIMISER_NODE
from flexrbo_ros.service.queries import OptimiseJob, RequestError, optimise_job

from .rosutil import declare_options, fill, model_parameters, spin_node, spin_until_stopped
from .server_pool import BatchFailed, Cancelled, PoolSettings, RemoteEvaluator, ServerPool

#: the failures a goal reports as its result (anything else is a bug, reported as one)
GOAL_FAILURES = (BatchFailed, Cancelled, ValueError, OSError)


class OptimiserNode(Node):
    """See the module docstring."""

    GOAL_FIELDS = OPTIMISE_GOAL.names

    def __init__(self, **kwargs: Any):
        super().__init__(OPTIMISER, namespace=NAMESPACE, **kwargs)
        values = declare_options(self, OPTIMISER_NODE)
        self.params = model_parameters(self)
        self.output_root = values["output_root"]
        ns = (values["server_namespace"] or self.get_namespace()).rstrip("/") + "/"
        if not ns.startswith("/"):
            raise ValueError(f"server_namespace must be absolute (start with '/'), got {ns.rstrip('/')!r}")
        self.pool = ServerPool(self, self._pool_settings(), values["service_type"],
                               include=lambda name: name.startswith(ns))
        self._busy = threading.Lock()  # held from a goal's acceptance to its result
        self._goal_ended = -math.inf  # time.monotonic() when the last goal's result was ready
        self._action = ActionServer(self, Optimise, f"~/{OPTIMISE}", execute_callback=self._execute,
                                    goal_callback=self._on_goal, cancel_callback=self._on_cancel,
                                    # reentrant: the cancel service must run while a goal executes
                                    callback_group=ReentrantCallbackGroup())
        self._known: list[str] = []
        self.create_timer(1.0, self._watch_servers, callback_group=ReentrantCallbackGroup())
        self.get_logger().info(f"action server {self.get_fully_qualified_name()}/{OPTIMISE} ready; evaluating on "
                               f"{values['service_type']} servers under {ns}")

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
        told at once). The lock is taken here, not when the goal executes, so that of two
        goals sent at once one is rejected; anything else is validated when it executes,
        so that a refusal carries its reason (a rejection cannot)."""
        stopping = self.pool.stopping.is_set()
        if stopping or not self._busy.acquire(blocking=False):
            why = "the optimiser is shutting down" if stopping else "busy with another optimisation (one goal at a time)"
            self.get_logger().warning(f"goal ({goal_request.problem!r}) rejected: {why}")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_cancel(self, goal_handle) -> CancelResponse:
        self.get_logger().info("cancel requested: stopping after the current generation")
        return CancelResponse.ACCEPT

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

    def job_from(self, fields: Mapping[str, Any]) -> OptimiseJob:
        return optimise_job(**{k: fields[k] for k in self.GOAL_FIELDS}, output_root=self.output_root)

    def run_job(self, job: OptimiseJob, *, progress: Callable | None = None,
                cancel: Callable[[], bool] | None = None,
                on_wait: Callable[[str], None] | None = None) -> tuple[Run, RunOutcome]:
        """Run a validated job on the reliability servers through the run pipeline;
        ``on_wait(text)`` is told what a generation waits for, every few seconds."""
        log = self.get_logger().info
        wait_log = self.get_logger().warning

        def waiting(text: str) -> None:
            wait_log(f"{job.spec.label}: {text}")
            if on_wait is not None:
                on_wait(text)

        self.pool.settings = self._pool_settings()
        chunks = int(self.get_parameter("chunks").value)
        if chunks == 0:
            chunks = len(self.pool.wait_for_servers(self.pool.settings.discovery_timeout, cancel, settle=3.0))
        common = dict(spec=job.spec, params=self.params, settings=job.evaluation, pool=self.pool, cancel=cancel, log=log,
                      on_wait=waiting)
        evaluator = RemoteEvaluator(**common, n_chunks=chunks)
        final = RemoteEvaluator(**common, quantities=REPORTED, skip_infeasible_reliability=False, n_chunks=1)
        log(f"{job.spec.label}: population {job.settings.population}, {job.settings.generations} generations, seed "
            f"{job.settings.seed}, {job.evaluation.method}; {chunks} chunk(s) per generation; output {job.output_dir}")
        run = self.current_run = Run(job.spec, job.output_dir, resume=job.resume, plots=job.plots, note=log,
                                     root=self.output_root)
        outcome = run.execute(params=self.params, evaluation=job.evaluation, settings=job.settings,
                              evaluator=evaluator, final_evaluator=final, resume_generations=job.resume_generations,
                              progress=progress, cancel=cancel)
        return run, outcome

    def _execute(self, goal_handle):
        try:
            return self._execute_goal(goal_handle)
        finally:  # taken by _on_goal
            self._goal_ended = time.monotonic()
            self._busy.release()

    def _execute_goal(self, goal_handle):
        result = Optimise.Result()
        try:
            job = self.job_from({k: getattr(goal_handle.request, k) for k in self.GOAL_FIELDS})
        except RequestError as exc:
            self.get_logger().warning(f"goal refused: {exc}")
            goal_handle.abort()
            result.success, result.message = False, str(exc)
            return result

        last = [Optimise.Feedback(), time.monotonic()]  # the last generation's feedback, and when it was sent

        def feedback(rec) -> None:
            last[:] = [Optimise.Feedback(generation=int(rec.generation), evaluations=int(rec.evaluations),
                                         non_dominated=int(rec.n_nondominated), hypervolume=float(rec.hypervolume),
                                         elapsed_s=float(rec.elapsed_s)), time.monotonic()]
            goal_handle.publish_feedback(last[0])

        def waiting(text: str) -> None:  # the last generation's numbers, and what it waits for
            fb, sent = last
            goal_handle.publish_feedback(Optimise.Feedback(
                generation=fb.generation, evaluations=fb.evaluations, non_dominated=fb.non_dominated,
                hypervolume=fb.hypervolume, elapsed_s=fb.elapsed_s + time.monotonic() - sent, status=text))

        self.current_run = None
        try:
            run, outcome = self.run_job(job, progress=feedback, cancel=lambda: goal_handle.is_cancel_requested,
                                        on_wait=waiting)
        except GOAL_FAILURES as exc:
            return self._stopped(goal_handle, job, exc, result)
        except Exception as exc:  # a bug: the client still gets a reason, and the node serves on
            self.get_logger().error(f"{job.spec.label} failed: {type(exc).__name__}: {exc}\n{traceback.format_exc()}")
            goal_handle.abort()
            result.success = False
            result.message = f"internal error: {type(exc).__name__}: {exc} (see the optimiser's log)"
            return result
        return self._finish(goal_handle, outcome, result)

    @staticmethod
    def _public(message: str) -> str:
        """``message`` without the path of the checkpoint key (the one path outside the
        results root a run's errors name): remote clients learn nothing of the node's files."""
        from flexrbo_ros.optimisation.checkpoint import key_path

        return message.replace(str(key_path()), "the optimiser's checkpoint key").replace(
            " (FLEXRBO_CHECKPOINT_KEY)", "")

    def _stopped(self, goal_handle, job: OptimiseJob, exc: BaseException, result):
        """The result of a goal that stopped before its end (it keeps its checkpoint)."""
        # two calls, not one with a chosen method: rclpy fixes a call site's severity
        if self.pool.stopping.is_set():
            self.get_logger().warning(f"{job.spec.label} stopped: {exc}")
        else:
            self.get_logger().error(f"{job.spec.label} stopped: {exc}")
        goal_handle.canceled() if goal_handle.is_cancel_requested else goal_handle.abort()
        run = self.current_run
        kept = run is not None and run.checkpoint_kept and not isinstance(exc, OSError)
        result.success = False
        result.message = (f"{exc} (the checkpoint in {job.output_dir} keeps the generations done: resume=true)"
                          if kept else f"{exc}")
        if self.pool.stopping.is_set():
            result.message = f"the optimiser is shutting down: {result.message}"
        result.message = self._public(result.message)
        return result

    def _finish(self, goal_handle, outcome: RunOutcome, result):
        res = outcome.result
        result.solutions = [fill(Objectives(), solution_fields(s)) for s in res.solutions]
        result.output_files = outcome.files
        result.evaluations = int(res.evaluations)
        result.elapsed_s = float(res.elapsed_s)
        result.result_json = json.dumps(result_json(res), allow_nan=False)
        if res.status == "cancelled":
            goal_handle.canceled()
            result.success = False
            result.message = (f"cancelled after {len(res.history)} generations; the checkpoint in "
                              f"{outcome.folder} resumes it" if outcome.files else
                              "cancelled before its first generation: nothing written (an earlier run's files in "
                              "its folder are left as they were)")
        else:
            goal_handle.succeed()
            result.success = True
            result.message = res.summary()
        if outcome.notes:
            result.message += f"\n({'; '.join(outcome.notes)})"
        self.get_logger().info(result.message.splitlines()[0])
        return result

    # -- headless ------------------------------------------------------------------------
    def headless(self, executor) -> int:
        """Run the ``problem`` parameter's job once while ``executor`` spins in a thread."""
        spinner = threading.Thread(target=executor.spin, daemon=True, name="spin")
        spinner.start()
        self.current_run = None
        try:
            job = self.job_from({k: self.get_parameter(k).value for k in self.GOAL_FIELDS})
            _, outcome = self.run_job(job)
        except (RequestError, BatchFailed, ValueError, OSError) as exc:
            print(f"optimiser_node: error: {exc}", file=sys.stderr, flush=True)
            return 1
        except (KeyboardInterrupt, Cancelled):  # SIGINT or SIGTERM: no result, like the CLI's Ctrl-C
            run = self.current_run
            kept = run is not None and run.checkpoint_kept
            print("optimiser_node: stopped before the run finished; no result written"
                  + (f"; the checkpoint {run.checkpoint} keeps the generations done (-p resume:=true continues)"
                     if kept else ""), file=sys.stderr, flush=True)
            return 130
        finally:
            # stop spinning before the node and the context go away: a spin thread still
            # inside rcl at interpreter exit aborts the process ("terminate called ...")
            executor.shutdown(timeout_sec=5.0)
            spinner.join(timeout=5.0)
        print(outcome.result.summary(), flush=True)
        print("wrote " + ", ".join(outcome.files), flush=True)
        return 0


def main(args: list[str] | None = None) -> int:
    headless_run = [False]

    def after(node: OptimiserNode, executor) -> int:
        if node.get_parameter("problem").value:
            headless_run[0] = True
            return node.headless(executor)
        spin_until_stopped(executor)
        return 0

    code = spin_node(OptimiserNode, threads=6, args=args, after=after)
    if headless_run[0]:
        # the results are on disk (written atomically) and the node is shut down: leave
        # without the interpreter's teardown, where DDS threads of the middleware have
        # been seen to abort a finished run (exit status -6 instead of 0)
        import os

        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


if __name__ == "__main__":
    sys.exit(main())
