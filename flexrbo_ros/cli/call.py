"""``flexrbo call``: call a service or action of the running suite (``ros2 service call`` /
``ros2 action send_goal`` for users without ros2cli), through the client library
(:class:`flexrbo_ros.client.SuiteClient`).

Examples::

    flexrbo call reliability --design 2e-5 0.002 0.028 --method form --json
    flexrbo call designs --design 2e-5 0.002 0.028 --design 3e-5 0.0025 0.027 --reliability
    flexrbo call optimise --problem II-d --population 45 --generations 100 --out results/II-d
    flexrbo call start_manoeuvre
    flexrbo call reset

The reliability and designs calls go to ``--server`` or to the first EvaluateDesigns
server found; fields left out take the server's defaults. ``optimise`` prints the same
JSON as ``flexrbo optimise --json`` (with a progress bar from the action's feedback).
Model parameters (``--params``/``--set``) and the FORM budget are the servers' own: they
are node parameters, not request fields. A refused request exits with status 1 and the
node's message; no answer within ``--timeout`` exits with status 3. docs/cli.md lists
the JSON of each call.
"""

from __future__ import annotations

import argparse
import json
import sys

from flexrbo_ros.cli.common import (CLIError, add_design_argument, check_form_samples, print_json, print_table,
                                    reliability_rows, seconds)
from flexrbo_ros.cli.options import add_option, given

REFUSED = 1
NO_ANSWER = 3


def _common(p: argparse.ArgumentParser, timeout: float) -> None:
    from flexrbo_ros.service.declarations import NAMESPACE

    p.add_argument("--json", action="store_true", help="print the answer as JSON (strict; NaN as null)")
    p.add_argument("--timeout", type=seconds, default=timeout, metavar="S",
                   help=f"give up after S seconds without an answer (default {timeout:g}"
                   + ("; 0: no limit)" if timeout == 0 else ")"))
    p.add_argument("--namespace", default=NAMESPACE, help=f"namespace of the suite (default {NAMESPACE})")


def _request_options(p: argparse.ArgumentParser, options) -> None:
    for opt in options:
        add_option(p, opt, server_default=True)
    p.add_argument("--server", default="", metavar="NAME",
                   help="reliability server (node name such as reliability_2, or a service name); default: the first found")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from flexrbo_ros.service.declarations import DESIGNS_REQUEST as D
    from flexrbo_ros.service.declarations import OPTIMISE_GOAL as G
    from flexrbo_ros.service.declarations import RELIABILITY_REQUEST as R

    sub = parser.add_subparsers(dest="target", metavar="TARGET", required=True)
    p = sub.add_parser("reliability", help="EvaluateReliability of one design",
                       description="EvaluateReliability of one design (as 'flexrbo reliability', over ROS)")
    add_design_argument(p)
    _request_options(p, R)
    _common(p, 120.0)

    p = sub.add_parser("designs", help="EvaluateDesigns of a batch of designs",
                       description="objectives (and reliability) of designs (as 'flexrbo evaluate', over ROS)")
    add_design_argument(p, action="append", help="a design [I_m1 kg m^2, h m, b m] (repeatable)")
    add_option(p, D["compute_reliability"], flag="--reliability")
    add_option(p, D["quantities"], metavar="Q")
    _request_options(p, D.without("compute_reliability", "quantities", "skip_infeasible_reliability"))
    _common(p, 300.0)

    p = sub.add_parser("optimise", help="the Optimise action (as 'flexrbo optimise', over ROS)",
                       description="send an Optimise goal; progress from its feedback; the result JSON of "
                       "'flexrbo optimise'")
    p.add_argument("--problem", required=True, metavar="NAME", help=G["problem"].help)
    add_option(p, G["min_reliability"], default=None, nargs="+", metavar="R",
               help="R(l) of types I and III; several values send one goal after the other")
    for opt in G.without("problem", "min_reliability", "output_dir", "resume", "no_plots"):
        add_option(p, opt, **({"default": opt.unset} if opt.name in ("generations", "samples") else {}),
                   **({"flag": "--reliability-seed"} if opt.name == "reliability_seed" else {}))
    p.add_argument("--out", metavar="DIR", default="", dest="output_dir",
                   help="results folder inside the optimiser's results root (its output_root), a relative one taken "
                   "from it (default: output_root/<problem>)")
    add_option(p, G["resume"])
    add_option(p, G["no_plots"])
    _common(p, 0.0)

    for name, what in (("start_manoeuvre", "start a new run of the manoeuvre"),
                       ("reset", "put the link back at rest at hub angle 0")):
        p = sub.add_parser(name, help=f"simulator: {what}", description=f"simulator: {what} (std_srvs/Trigger)")
        _common(p, 30.0)


# ----------------------------------------------------------------------------- targets
def _reliability(args, suite) -> int:
    from flexrbo_ros.service.declarations import RELIABILITY_REQUEST

    check_form_samples(args.method, bool(args.samples))  # 0: the field left empty
    rec, server = suite.evaluate_reliability(args.design, server=args.server, timeout=args.timeout,
                                             **given(args, RELIABILITY_REQUEST))
    if args.json:
        print_json(rec)
        return 0
    rows = [("server", server)] + reliability_rows(rec)
    rows.insert(2, ("method", rec["method"]))
    print_table(rows)
    return 0


def _designs(args, suite) -> int:
    from flexrbo_ros.service.declarations import DESIGNS_REQUEST, QUANTITIES

    check_form_samples(args.method, bool(args.samples))  # 0: the field left empty
    fields = given(args, DESIGNS_REQUEST.without("skip_infeasible_reliability"))
    recs, message, server = suite.evaluate_designs(args.design, server=args.server, timeout=args.timeout, **fields)
    if args.json:
        print_json(recs)
        return 0
    names = [q for q in QUANTITIES if q in (args.quantities or QUANTITIES)]
    rel = ["reliability", "beta"] if args.compute_reliability else []
    print("  ".join(f"{c:>12}" for c in ["I_m1", "h", "b", *names, "h1", "h2", "feasible", *rel]))
    for r in recs:
        vals = list(r["design"]) + [r[q] for q in names] + [r["constraints"]["h1"], r["constraints"]["h2"]]
        row = [f"{v:12.5g}" for v in vals] + [f"{'n/a' if r['feasible'] is None else str(r['feasible']):>12}"]
        row += [f"{(r.get(k) if r.get(k) is not None else float('nan')):12.5g}" for k in rel]
        print("  ".join(row))
    print(f"# {message} ({server})")
    return 0


def _goals(args):
    """One goal's fields per reliability bound (several bounds: ``--out``/R<value> each)."""
    from flexrbo_ros.optimisation.run import bound_folder
    from flexrbo_ros.service.declarations import OPTIMISE_GOAL

    if not 0 < args.crossover_prob <= 1:  # the goal reserves 0 for "the default" (0.8)
        raise CLIError(f"--crossover-prob must be in (0, 1] over ROS (0 means the default in an Optimise goal), "
                       f"got {args.crossover_prob:g}")
    bounds = args.min_reliability if args.min_reliability is not None else [0.0]
    out = args.output_dir  # a folder inside the optimiser's results root (a relative one is taken from it)
    for r in bounds:
        fields = given(args, OPTIMISE_GOAL.without("min_reliability"))
        fields.update(min_reliability=float(r),
                      output_dir=str(bound_folder(out, r)) if out and len(bounds) > 1 else out)
        yield r, fields


def _optimise(args, suite) -> int:
    from flexrbo_ros.client import Refused

    from .optimise import ProgressBar

    results = []
    several = args.min_reliability is not None and len(args.min_reliability) > 1
    for r, goal in _goals(args):
        label = args.problem + (f" R(l)={r:g}" if args.min_reliability else "")
        # the total is not known to this client when a resumed run keeps its checkpoint's
        bar = _FeedbackBar(ProgressBar(label), args.generations or (0 if args.resume else 100))
        try:
            _, result = _send(args, suite, goal, bar)
        except Refused as exc:
            if args.json and several:  # the bounds done so far are not lost
                print_json(results + [{"success": False, "message": exc.message}])
                args.json = False
            raise
        finally:
            bar.close()
        if not result.success:
            if args.json and several:
                print_json(results + [{"success": False, "message": result.message}])
                args.json = False
            raise Refused(result.message)
        results.append(json.loads(result.result_json))
        if not args.json:
            print(result.message)
            if result.output_files:
                print("wrote " + ", ".join(result.output_files))
    if args.json:
        print_json(results[0] if len(results) == 1 else results)
    return 0


def _send(args, suite, goal, bar):
    """The goal, cancelled on Ctrl-C (the optimiser keeps its checkpoint)."""
    handle = []
    try:
        return suite.optimise(goal, timeout=args.timeout, on_feedback=bar, on_accepted=handle.append)
    except KeyboardInterrupt:
        what = "interrupted (Ctrl-C) before the goal was accepted"
        if handle:
            what = ("interrupted (Ctrl-C): goal cancelled" if suite.cancel_goal(handle[0]) else
                    "interrupted (Ctrl-C): the optimiser did not acknowledge the cancel request within 5 s")
        print(f"flexrbo: {what}", file=sys.stderr)
        if args.json:
            print_json({"success": False, "message": what})
        raise


class _FeedbackBar:
    """A run's ProgressBar fed by the action's feedback (which carries no total)."""

    def __init__(self, bar, generations: int):
        self.bar, self.generations = bar, generations

    def __call__(self, fb) -> None:
        from types import SimpleNamespace

        if fb.status:  # what the optimiser waits for: a line of its own
            self.bar.note(fb.status)
            return
        self.bar(SimpleNamespace(generation=fb.generation, generations=self.generations, evaluations=fb.evaluations,
                                 n_nondominated=fb.non_dominated, hypervolume=fb.hypervolume, elapsed_s=fb.elapsed_s,
                                 best=()))

    def close(self) -> None:
        self.bar.close()


def _trigger(args, suite) -> int:
    res = suite.trigger(args.target, args.timeout)
    if args.json:
        print_json({"success": res.success, "message": res.message})
    else:
        print(res.message)
    return 0 if res.success else REFUSED


def run(args: argparse.Namespace) -> int:
    from flexrbo_ros.client import NoAnswer, Refused, SuiteClient

    handler = {"reliability": _reliability, "designs": _designs, "optimise": _optimise,
               "start_manoeuvre": _trigger, "reset": _trigger}[args.target]
    with SuiteClient(args.namespace, name="flexrbo_call") as suite:
        try:
            return handler(args, suite)
        except Refused as exc:
            print(f"flexrbo: refused: {exc.message}", file=sys.stderr)
            if args.json:  # a script parsing the JSON gets an answer
                print_json({"success": False, "message": exc.message})
            return REFUSED
        except NoAnswer as exc:
            print(f"flexrbo: error: {exc}", file=sys.stderr)
            if args.json:  # a script parsing stdout gets an answer here too
                print_json({"success": False, "message": str(exc)})
            return NO_ANSWER
