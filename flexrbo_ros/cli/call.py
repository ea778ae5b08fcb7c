"""``flexrbo call``: call a service or action of the running suite (``ros2 service call`` /
``ros2 action send_goal`` for users without ros2cli).

Examples::

    flexrbo call reliability --design 2e-5 0.002 0.028 --method form --json
    flexrbo call designs --design 2e-5 0.002 0.028 --design 3e-5 0.0025 0.027 --reliability
    flexrbo call optimise --problem II-d --population 45 --generations 100 --out results/II-d
    flexrbo call start_manoeuvre
    flexrbo call reset

Full-ROS equivalents::

    ros2 service call /flexrbo/reliability_1/evaluate_reliability flexrbo_interfaces/srv/EvaluateReliability \\
        "{design: {hub_inertia: 2.0e-5, thickness: 0.002, width: 0.028}, method: form}"
    ros2 action send_goal --feedback /flexrbo/optimiser/optimise flexrbo_interfaces/action/Optimise \\
        "{problem: II-d, population: 45, generations: 100, seed: 1}"
    ros2 service call /flexrbo/simulator/start_manoeuvre std_srvs/srv/Trigger

The reliability and designs calls go to ``--server`` or to the first EvaluateDesigns
server found; ``optimise`` prints the same JSON as ``flexrbo optimise --json`` (with a
progress bar from the action's feedback on a terminal); ``reliability --json`` prints the
keys of ``flexrbo reliability --json`` that the service carries (all but
importance_factors, iterations, samples, variable_names). Model parameters
(``--params``/``--set``) and the FORM budget (``--max-evaluations``) are the servers'
own: they are node parameters, not request fields. A refused request exits with status
1 and the node's message; no answer within ``--timeout`` exits with status 3.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

from flexrbo_ros.cli.common import (CLIError, add_design_argument, add_fidelity_argument, add_uncertainty_argument,
                                     print_json, print_table, reliability_rows, seconds)

NAMESPACE = "/flexrbo"
REFUSED = 1
NO_ANSWER = 3
#: [s] longest wait for a server to show up in the graph (discovery takes about a second)
DISCOVERY_WAIT = 15.0
#: [s] an action server absent from the graph this long while a goal runs is taken as gone
SERVER_GONE_S = 3.0


class ServerGone(ConnectionError):
    """The server of a running request left the ROS graph."""


def _common(p: argparse.ArgumentParser, timeout: float) -> None:
    p.add_argument("--json", action="store_true", help="print the answer as JSON (strict; NaN as null)")
    p.add_argument("--timeout", type=seconds, default=timeout, metavar="S",
                   help=f"give up after S seconds without an answer (default {timeout:g}"
                   + ("; 0: no limit)" if timeout == 0 else ")"))
    p.add_argument("--namespace", default=NAMESPACE, help="namespace of the suite (default /flexrbo)")


def _reliability_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--method", default="", choices=["form", "mcs", "lhs", "is"],
                   help="reliability method (default: the server's, form)")
    p.add_argument("--samples", type=int, default=0, metavar="N",
                   help="samples of mcs/lhs/is (default: the server's, else 15000 for mcs/lhs, 2000 for is)")
    p.add_argument("--seed", type=int, default=-1, help="seed of every random draw (default: the server's, 0)")
    add_fidelity_argument(p, server_default=True)
    add_uncertainty_argument(p, server_default=True)
    p.add_argument("--server", default="", metavar="NAME",
                   help="reliability server (node name such as reliability_2, or a service name); default: the first found")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="target", metavar="TARGET", required=True)
    p = sub.add_parser("reliability", help="EvaluateReliability of one design",
                       description="EvaluateReliability of one design (as 'flexrbo reliability', over ROS)")
    add_design_argument(p)
    _reliability_options(p)
    _common(p, 120.0)

    p = sub.add_parser("designs", help="EvaluateDesigns of a batch of designs",
                       description="objectives (and reliability) of designs (as 'flexrbo evaluate', over ROS)")
    p.add_argument("--design", nargs=3, type=float, action="append", required=True, metavar=("I_M1", "H", "B"),
                   help="a design [I_m1 kg m^2, h m, b m] (repeatable)")
    p.add_argument("--reliability", action="store_true", help="also compute the reliability of each design")
    p.add_argument("--quantities", nargs="+", default=[], metavar="Q",
                   help="only these quantities (mass, actuator_power, sigma_omega1, static_tip_deflection, "
                   "omega1, omega2, residual_vibration); default all")
    p.add_argument("--sigma-samples", type=int, default=0, help="n_s of sigma_omega1 (default: the server's, 100)")
    p.add_argument("--sigma-seed", type=int, default=-1, help="seed of the sigma_omega1 samples (default 0)")
    _reliability_options(p)
    _common(p, 300.0)

    p = sub.add_parser("optimise", help="the Optimise action (as 'flexrbo optimise', over ROS)",
                       description="send an Optimise goal; progress from its feedback; the result JSON of "
                       "'flexrbo optimise'")
    p.add_argument("--problem", required=True, metavar="NAME", help="Table 3 problem: I-a ... III-h")
    p.add_argument("--min-reliability", type=float, nargs="+", default=None, metavar="R",
                   help="R(l) of types I and III; several values send one goal after the other")
    p.add_argument("--population", type=int, default=45, help="population size (default 45)")
    p.add_argument("--generations", type=int, default=None,
                   help="generations (default 100; with --resume: the checkpoint's)")
    p.add_argument("--seed", type=int, default=1, help="seed of the optimiser (default 1)")
    p.add_argument("--method", default="form", choices=["form", "mcs", "lhs", "is"], help="reliability method")
    p.add_argument("--samples", type=int, default=None, help="samples per design of the sampling methods")
    p.add_argument("--reliability-seed", type=int, default=0, help="seed of the reliability samples (default 0)")
    add_uncertainty_argument(p)
    add_fidelity_argument(p)
    p.add_argument("--crossover-prob", type=float, default=0.8, help="SBX crossover probability (default 0.8)")
    p.add_argument("--out", metavar="DIR", default="",
                   help="results folder on the optimiser's machine, a relative one taken from this shell's folder "
                   "(default: the optimiser's output_root/<problem>)")
    p.add_argument("--resume", action="store_true", help="continue from the checkpoint in --out")
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")
    _common(p, 0.0)

    for name, what in (("start_manoeuvre", "start a new run of the manoeuvre"),
                       ("reset", "put the link back at rest at hub angle 0")):
        p = sub.add_parser(name, help=f"simulator: {what}", description=f"simulator: {what} (std_srvs/Trigger)")
        _common(p, 30.0)


# ----------------------------------------------------------------------------- helpers
def _find_server(session, wanted: str, timeout: float) -> str:
    """The EvaluateDesigns server's node path (``/flexrbo/reliability_1``)."""
    from flexrbo_ros.nodes.rosutil import EVALUATE_DESIGNS_TYPE

    ns = session.namespace.rstrip("/")
    wanted = wanted.rstrip("/")
    if wanted.endswith("/evaluate_designs") or wanted.endswith("/evaluate_reliability"):
        wanted = wanted.rsplit("/", 1)[0]  # a service name: its node
    deadline = time.monotonic() + min(max(timeout, 0.1), DISCOVERY_WAIT)
    while True:
        found = sorted(n for n, t in session.node.get_service_names_and_types() if EVALUATE_DESIGNS_TYPE in t)
        nodes = [n.rsplit("/", 1)[0] for n in found]
        if wanted.startswith("/"):  # a full node path, in any namespace
            match = [n for n in nodes if n == wanted]
        else:  # a node name (or a relative path) in --namespace
            match = [n for n in nodes if n == f"{ns}/{wanted}" or (not wanted and n.rsplit("/", 1)[0] == ns)]
        if match:
            return match[0]
        if time.monotonic() > deadline:
            where = f" in namespace {ns or '/'}" if not wanted.startswith("/") else ""
            raise TimeoutError("no reliability server" + (f" named {wanted!r}" if wanted else "") + where
                               + " found (is 'flexrbo up' running in this ROS domain?)")
        session.spin_once(0.1)


def _call(session, srv_type, name: str, request, timeout: float):
    client = session.node.create_client(srv_type, name)
    deadline = time.monotonic() + (timeout if timeout > 0 else 1e9)
    while not client.service_is_ready():
        if time.monotonic() > deadline:
            raise TimeoutError(f"service {name} not available")
        session.spin_once(0.1)
    fut = client.call_async(request)
    gone_since = None
    while not session.wait(fut, min(0.5, max(0.1, deadline - time.monotonic()))):
        if time.monotonic() > deadline:
            raise TimeoutError(f"no answer from {name} within {timeout:g} s")
        if client.service_is_ready():
            gone_since = None
        elif gone_since is None:
            gone_since = time.monotonic()
        elif time.monotonic() - gone_since > SERVER_GONE_S:
            client.remove_pending_request(fut)
            raise ServerGone(f"the server of {name} is gone (it stopped before answering)")
    return fut.result()


UINT32_MAX = 2**32 - 1
INT64_MAX = 2**63 - 1


def _check_int(flag: str, value: int, lo: int, hi: int) -> int:
    """``value`` if ``lo <= value <= hi`` (the request field's range), else a CLIError: a
    message field would otherwise wrap it silently or fail with a traceback."""
    if not lo <= value <= hi:
        raise CLIError(f"{flag} must be between {lo} and {hi}, got {value}")
    return value


def _check_request_ints(args) -> None:
    """The integer options of the reliability and designs requests."""
    if args.method == "form" and args.samples:
        raise CLIError("--samples is for --method mcs, lhs or is; FORM does not sample")
    _check_int("--samples", args.samples, 0, UINT32_MAX)
    _check_int("--seed", args.seed, -1, INT64_MAX)
    if hasattr(args, "sigma_samples"):
        _check_int("--sigma-samples", args.sigma_samples, 0, UINT32_MAX)
        _check_int("--sigma-seed", args.sigma_seed, -1, INT64_MAX)


def _design_msg(x):
    from flexrbo_interfaces.msg import Design

    return Design(hub_inertia=float(x[0]), thickness=float(x[1]), width=float(x[2]))


def _refused(message: str, as_json: bool = False) -> int:
    """A refusal: the node's message on stderr and, with --json, ``{"success": false,
    "message": ...}`` on stdout (a script parsing the JSON gets an answer)."""
    print(f"flexrbo: refused: {message}", file=sys.stderr)
    if as_json:
        print_json({"success": False, "message": message})
    return REFUSED


# ----------------------------------------------------------------------------- targets
def _reliability(args, s) -> int:
    from flexrbo_interfaces.srv import EvaluateReliability

    from flexrbo_ros.nodes import conversions as cv
    from flexrbo_ros.nodes.rosutil import to_dict

    _check_request_ints(args)
    server = _find_server(s, args.server, args.timeout)
    req = EvaluateReliability.Request(design=_design_msg(args.design), method=args.method, samples=args.samples,
                                      seed=args.seed, fidelity=args.fidelity, uncertainty=args.uncertainty)
    res = _call(s, EvaluateReliability, f"{server}/evaluate_reliability", req, args.timeout)
    if not res.success:
        return _refused(res.message, args.json)
    rec = cv.reliability_record(to_dict(res), args.design)
    if args.json:
        print_json(rec)
        return 0

    rows = [("server", server)] + reliability_rows(rec)
    rows.insert(2, ("method", rec["method"]))
    print_table(rows)
    return 0


def _designs(args, s) -> int:
    from flexrbo_interfaces.srv import EvaluateDesigns

    from flexrbo_ros.nodes import conversions as cv
    from flexrbo_ros.nodes.rosutil import to_dict

    _check_request_ints(args)
    server = _find_server(s, args.server, args.timeout)
    req = EvaluateDesigns.Request(designs=[_design_msg(x) for x in args.design], compute_reliability=args.reliability,
                                  method=args.method, samples=args.samples, seed=args.seed, fidelity=args.fidelity,
                                  uncertainty=args.uncertainty, sigma_samples=args.sigma_samples,
                                  sigma_seed=args.sigma_seed, quantities=list(args.quantities))
    res = _call(s, EvaluateDesigns, f"{server}/evaluate_designs", req, args.timeout)
    if not res.success:
        return _refused(res.message, args.json)
    recs = [cv.objectives_record(to_dict(o), with_reliability=args.reliability) for o in res.objectives]
    if args.json:
        print_json(recs)
        return 0
    names = [q for q in cv.QUANTITIES if q in (args.quantities or cv.QUANTITIES)]
    cols = ["I_m1", "h", "b"] + names + ["h1", "h2", "feasible"] + (["reliability", "beta"] if args.reliability else [])
    print("  ".join(f"{c:>12}" for c in cols))
    for r in recs:
        vals = list(r["design"]) + [r[q] for q in names] + [r["constraints"]["h1"], r["constraints"]["h2"]]
        row = [f"{v:12.5g}" for v in vals] + [f"{'n/a' if r['feasible'] is None else str(r['feasible']):>12}"]
        if args.reliability:
            row += [f"{(r.get('reliability') if r.get('reliability') is not None else float('nan')):12.5g}",
                    f"{(r.get('beta') if r.get('beta') is not None else float('nan')):12.5g}"]
        print("  ".join(row))
    print(f"# {res.message} ({server})")
    return 0


class _FeedbackBar:
    """The progress bar of ``flexrbo optimise``, fed by the action's feedback."""

    def __init__(self, label: str, generations: int):
        from flexrbo_ros.cli.optimise import ProgressBar

        self.bar = ProgressBar(label)
        self.generations = generations

    def __call__(self, fb) -> None:
        class Rec:  # the attributes ProgressBar reads
            pass

        r = Rec()
        r.generation, r.generations = fb.generation, self.generations
        r.evaluations, r.n_nondominated = fb.evaluations, fb.non_dominated
        r.hypervolume, r.elapsed_s, r.best = fb.hypervolume, fb.elapsed_s, ()
        self.bar(r)

    def close(self) -> None:
        self.bar.close()


def send_goal(session, goal, *, timeout: float = 0.0, on_feedback=None, on_accepted=None,
              cancel_after_generation: int = 0):
    """Send an Optimise goal; returns ``(status, result)``. ``timeout`` 0: no limit."""
    from rclpy.action import ActionClient

    from flexrbo_interfaces.action import Optimise

    name = f"{session.namespace.rstrip('/')}/optimiser/optimise"
    client = ActionClient(session.node, Optimise, name)
    t0 = time.monotonic()
    deadline = t0 + timeout if timeout > 0 else float("inf")
    while not client.server_is_ready():
        if time.monotonic() - t0 > (timeout if timeout > 0 else 60.0):
            raise TimeoutError(f"action server {name} not available (is 'flexrbo up' running in this ROS domain?)")
        session.spin_once(0.1)
    state = {"cancelled": False, "handle": None}

    def feedback(msg) -> None:
        fb = msg.feedback
        if on_feedback is not None:
            on_feedback(fb)
        if cancel_after_generation and fb.generation >= cancel_after_generation and not state["cancelled"]:
            state["cancelled"] = True
            state["handle"].cancel_goal_async()

    fut = client.send_goal_async(goal, feedback_callback=feedback)
    if not session.wait(fut, min(60.0, max(0.1, deadline - time.monotonic()))):
        raise TimeoutError("the optimiser did not answer the goal")
    handle = fut.result()
    if not handle.accepted:
        return None, None
    state["handle"] = handle
    if on_accepted is not None:
        on_accepted(handle)
    rf = handle.get_result_async()
    gone_since = None
    while not rf.done():
        if time.monotonic() > deadline:
            handle.cancel_goal_async()
            raise TimeoutError(f"no result within {timeout:g} s (goal cancelled)")
        session.spin_once(0.1)
        # the optimiser vanished from the graph (killed, or its 'flexrbo up' stopped)
        if client.server_is_ready():
            gone_since = None
        elif gone_since is None:
            gone_since = time.monotonic()
        elif time.monotonic() - gone_since > SERVER_GONE_S:
            raise ServerGone(f"the action server {name} is gone (the optimiser stopped before answering); "
                             f"a checkpoint, if one was written, is in the goal's output folder")
    out = rf.result()
    return out.status, out.result


def cancel_goal(session, handle, timeout: float = 5.0) -> bool:
    """Ask the optimiser to cancel ``handle``'s goal; True if it acknowledged in time."""
    fut = handle.cancel_goal_async()
    if not session.wait(fut, timeout):
        return False
    return bool(fut.result().goals_canceling)


def _optimise(args, s) -> int:
    from flexrbo_interfaces.action import Optimise

    bounds = args.min_reliability if args.min_reliability is not None else [0.0]
    results = []
    if args.samples is not None:
        _check_int("--samples", args.samples, 2, UINT32_MAX)
    _check_int("--population", args.population, 1, UINT32_MAX)
    if args.generations is not None:
        _check_int("--generations", args.generations, 1, UINT32_MAX)
    _check_int("--seed", args.seed, 0, INT64_MAX)
    _check_int("--reliability-seed", args.reliability_seed, 0, INT64_MAX)
    if not 0 < args.crossover_prob <= 1:  # the goal reserves 0 for "the default" (0.8)
        raise CLIError(f"--crossover-prob must be in (0, 1] over ROS (0 means the default in an Optimise goal), "
                       f"got {args.crossover_prob:g}")
    for r in bounds:
        # a relative --out means this shell's folder (the optimiser node resolves paths
        # against its own working directory): sent absolute
        out = os.path.abspath(args.out) if args.out else args.out
        if out and len(bounds) > 1:
            out = f"{out.rstrip('/')}/R{float(r):.12g}"  # as flexrbo optimise names them
        goal = Optimise.Goal(problem=args.problem, min_reliability=float(r), population=args.population,
                             generations=args.generations or 0, seed=args.seed, method=args.method,
                             fidelity=args.fidelity,
                             output_dir=out, resume=args.resume, samples=args.samples or 0,
                             reliability_seed=args.reliability_seed, uncertainty=args.uncertainty,
                             crossover_prob=args.crossover_prob, no_plots=args.no_plots)
        # the total is not known to this client when a resumed run keeps its checkpoint's
        total = args.generations or (0 if args.resume else 100)
        bar = _FeedbackBar(f"{args.problem}" + (f" R(l)={r:g}" if args.min_reliability else ""), total)
        handle_holder = {}
        try:
            status, result = send_goal(s, goal, timeout=args.timeout, on_feedback=bar,
                                       on_accepted=lambda h: handle_holder.setdefault("h", h))
        except KeyboardInterrupt:
            h = handle_holder.get("h")
            what = "interrupted (Ctrl-C) before the goal was accepted"
            if h is not None:  # Ctrl-C cancels the goal (the optimiser keeps its checkpoint)
                what = ("interrupted (Ctrl-C): goal cancelled" if cancel_goal(s, h) else
                        "interrupted (Ctrl-C): the optimiser did not acknowledge the cancel request within 5 s")
            print(f"flexrbo: {what}", file=sys.stderr)
            if args.json:
                print_json({"success": False, "message": what})
            raise
        finally:
            bar.close()
        if result is None or not result.success:
            why = ("the optimiser rejected the goal: it is busy with another one (one goal at a time)"
                   if result is None else result.message)
            if args.json and len(bounds) > 1:  # the bounds done so far are not lost
                print_json(results + [{"success": False, "message": why}])
            return _refused(why, args.json and len(bounds) == 1)
        results.append(json.loads(result.result_json))
        if not args.json:
            print(result.message)
            if result.output_files:
                print("wrote " + ", ".join(result.output_files))
    if args.json:
        print_json(results[0] if len(results) == 1 else results)
    return 0


def _trigger(args, s) -> int:
    from std_srvs.srv import Trigger

    res = _call(s, Trigger, f"{args.namespace.rstrip('/')}/simulator/{args.target}", Trigger.Request(), args.timeout)
    if args.json:
        print_json({"success": res.success, "message": res.message})
    else:
        print(res.message)
    return 0 if res.success else REFUSED


def run(args: argparse.Namespace) -> int:
    from flexrbo_ros.nodes.rosutil import Session

    handler = {"reliability": _reliability, "designs": _designs, "optimise": _optimise,
               "start_manoeuvre": _trigger, "reset": _trigger}[args.target]
    with Session("flexrbo_call", namespace=args.namespace) as s:
        try:
            return handler(args, s)
        except (TimeoutError, ServerGone) as exc:
            print(f"flexrbo: error: {exc}", file=sys.stderr)
            if args.json:  # a script parsing stdout gets an answer here too
                print_json({"success": False, "message": str(exc)})
            return NO_ANSWER
