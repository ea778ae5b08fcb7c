"""``flexrbo demo`` (what ``make demo`` runs): the whole product, end to end, over ROS.

1. starts the suite (simulator, two reliability workers, optimiser) in a private ROS
   domain with discovery on this machine only;
2. shows that the simulator publishes (one ``tip_state`` sample);
3. sends the paper-scale ``II-d`` (45 x 100, FORM) to the optimiser's action, with a
   progress bar from its feedback; the optimiser splits every generation between the
   two workers;
4. the optimiser writes ``result.json``, ``solutions.csv``, ``history.csv``, the
   Pareto-front and hypervolume plots and its checkpoint into ``--out``;
5. prints a short summary table (run, workers' shares, the front) and stops every
   process it started (also on Ctrl-C).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import threading
import time


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="results/demo/II-d", metavar="DIR",
                        help="folder of the results and plots (default results/demo/II-d)")
    parser.add_argument("--problem", default="II-d", help="Table 3 problem (default II-d)")
    parser.add_argument("--workers", type=int, default=2, help="reliability workers (default 2)")
    from flexrbo_ros.cli.options import add_options
    from flexrbo_ros.optimisation.settings import OPTIMISER_OPTIONS as O

    add_options(parser, [O["population"], O["generations"], O["seed"]])
    parser.add_argument("--domain-id", type=int, default=None,
                        help="ROS domain (default: ROS_DOMAIN_ID, else a free one in 2..101)")
    parser.add_argument("--verbose", action="store_true", help="echo the nodes' output")


_BATCH = re.compile(r"batch \d+: (\d+) designs in ([0-9.]+) s \(([^)]*)\)")


def _domain(args) -> tuple[int, str]:
    """The ROS domain of the demo and where it comes from: --domain-id, ROS_DOMAIN_ID, or
    a free one."""
    from flexrbo_ros.cli.common import CLIError
    from flexrbo_ros.cli.up import free_domain_id

    if args.domain_id is not None:
        domain, why = args.domain_id, "--domain-id"
    elif os.environ.get("ROS_DOMAIN_ID", "").strip():
        text = os.environ["ROS_DOMAIN_ID"].strip()
        if not text.isdigit():
            raise CLIError(f"ROS_DOMAIN_ID must be a number in 0..232, got {text!r}")
        domain, why = int(text), "ROS_DOMAIN_ID"
    else:
        return free_domain_id(), "a free one (set ROS_DOMAIN_ID or DOMAIN= to choose)"
    if not 0 <= domain <= 232:
        raise CLIError(f"the ROS domain must be in 0..232, got {domain} ({why})")
    return domain, why


class _Shares:
    """The workers' shares of the designs, read from the optimiser's batch log lines."""

    def __init__(self, verbose: bool):
        self.verbose = verbose
        self.by_worker: dict[str, int] = {}
        self.seconds, self.batches = 0.0, 0
        self.lock = threading.Lock()

    def __call__(self, line: str) -> None:
        m = _BATCH.search(line)
        if m:
            with self.lock:
                self.seconds += float(m.group(2))
                self.batches += 1
                for part in m.group(3).split(","):
                    name, _, n = part.strip().rpartition(" ")
                    if name:
                        self.by_worker[name] = self.by_worker.get(name, 0) + int(n)
        if self.verbose:
            print(line, flush=True)


def _show_simulator(suite) -> None:
    from flexrbo_interfaces.msg import TipState

    got = []
    suite.messages(TipState, "tip_state", got.append, count=1, idle_timeout=20.0)
    if got:
        m = got[0]
        print(f"flexrbo demo: simulator: t={m.time_from_start:.3f} s into a run of the repeated slew, tip deflection "
              f"{m.tip_deflection * 1e3:+.4f} mm, hub angle {m.hub_angle:+.4f} rad (the angle accumulates over the "
              f"repeated slews: it is not wrapped)", flush=True)


def _optimise(args, suite, out: str):
    from flexrbo_ros.cli.call import _FeedbackBar
    from flexrbo_ros.cli.optimise import ProgressBar

    goal = dict(problem=args.problem, population=args.population, generations=args.generations, seed=args.seed,
                method="form", output_dir=".")  # the optimiser's results root is the demo's folder
    print(f"flexrbo demo: optimising {args.problem} ({args.population} x {args.generations}, FORM) through "
          f"{suite.name('optimiser', 'optimise')} ...", flush=True)
    bar = _FeedbackBar(ProgressBar(args.problem), args.generations)

    def feedback(fb) -> None:
        if bar.bar.tty:  # a terminal: the progress bar; a log: a line every 10 generations
            bar(fb)
        elif fb.generation % 10 == 0 or fb.generation == 1:
            print(f"  generation {fb.generation}/{args.generations}: {fb.evaluations} designs, "
                  f"{fb.non_dominated} non-dominated, hypervolume {fb.hypervolume:.4f}, {fb.elapsed_s:.1f} s",
                  flush=True)

    t0 = time.monotonic()
    try:
        _, result = suite.optimise(goal, on_feedback=feedback)
    finally:
        bar.close()
    return result, time.monotonic() - t0


def run(args: argparse.Namespace) -> int:
    from flexrbo_ros.cli.common import CLIError
    from flexrbo_ros.cli.up import Suite
    from flexrbo_ros.client import Refused, SuiteClient

    if args.workers < 1:
        raise CLIError("--workers must be >= 1")
    out = os.path.abspath(args.out)
    domain, why = _domain(args)
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS")}
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    shares = _Shares(args.verbose)
    print(f"flexrbo demo: starting the suite (simulator, {args.workers} reliability workers, optimiser) in ROS "
          f"domain {domain} ({why}), localhost only", flush=True)
    t_start = time.monotonic()
    suite = Suite(args.workers, env=env, echo=shares, node_args={"optimiser": ["-p", f"output_root:={out}"]})
    try:
        suite.start()
        if not suite.wait_for_discovery(30.0):
            print("flexrbo demo: warning: the optimiser has not found every worker yet", file=sys.stderr)
        print(f"flexrbo demo: {', '.join(n.name for n in suite.nodes)} serving after "
              f"{time.monotonic() - t_start:.1f} s", flush=True)
        with SuiteClient(name="flexrbo_demo", domain_id=domain) as client:
            _show_simulator(client)
            try:
                result, wall = _optimise(args, client, out)
            except Refused as exc:
                result, wall = None, 0.0
                print(f"flexrbo demo: the optimisation failed: {exc.message}", file=sys.stderr)
        if result is not None and not result.success:
            print(f"flexrbo demo: the optimisation failed: {result.message}", file=sys.stderr)
        if result is None or not result.success:
            return 1
        res = json.loads(result.result_json)
    finally:
        codes = suite.stop()
    _summary(res, result, shares, wall, codes, out)
    return 0


def _summary(res: dict, result, shares: _Shares, wall: float, codes: dict, out: str) -> None:
    from flexrbo_ros.optimisation.driver import probability_text

    sols = res["solutions"]
    total = sum(shares.by_worker.values()) or 1
    rows = [
        ("problem", f"{res['problem']['name']}: {res['problem']['description']}"),
        ("settings", f"population {res['settings']['optimiser']['population']}, generations "
                     f"{res['settings']['optimiser']['generations']}, seed {res['settings']['optimiser']['seed']}, "
                     f"{res['settings']['evaluation']['method']}"),
        ("designs evaluated", f"{res['evaluations']} ({res['model_runs']} model runs of the limit state)"),
        ("wall time", f"{wall:.1f} s for the action ({res['evaluations'] / max(wall, 1e-9):.0f} designs/s), "
                      f"{shares.seconds:.1f} s in {shares.batches} distributed evaluations"),
        ("workers", ", ".join(f"{k} {v} designs ({100 * v / total:.0f} %)" for k, v in sorted(shares.by_worker.items()))),
        ("final hypervolume", f"{res['hypervolume'][-1]:.4f}" if res["hypervolume"] else "-"),
        ("Pareto front", f"{len(sols)} designs, {sum(1 for s in sols if s['feasible'])} feasible"),
        ("output", out),
    ]
    width = max(len(r[0]) for r in rows)
    print()
    for k, v in rows:
        print(f"{k:<{width}}  {v}")
    print()
    print(f"{'I_m1 [kg m^2]':>14} {'h [m]':>9} {'b [m]':>9} {'Pot [W]':>9} {'R_f':>8} {'m [kg]':>8} {'y_t [m]':>10}")
    step = max(1, len(sols) // 8)
    for sol in sols[::step]:
        d = sol["design"]
        print(f"{d[0]:14.4e} {d[1]:9.5f} {d[2]:9.5f} {sol['actuator_power']:9.4f} {probability_text(sol['reliability']):>8} "
              f"{sol['mass']:8.4f} {sol['static_tip_deflection']:10.3e}")
    print()
    print("files: " + ", ".join(os.path.basename(f) for f in result.output_files))
    print("stopped: " + ", ".join(f"{k} ({v})" for k, v in codes.items()))
