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
    parser.add_argument("--population", type=int, default=45, help="population (default 45, the paper's)")
    parser.add_argument("--generations", type=int, default=100, help="generations (default 100, the paper's)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the optimiser (default 1)")
    parser.add_argument("--domain-id", type=int, default=None, help="ROS domain (default: a free one, 2..101)")
    parser.add_argument("--verbose", action="store_true", help="echo the nodes' output")


_BATCH = re.compile(r"batch \d+: (\d+) designs in ([0-9.]+) s \(([^)]*)\)")


def run(args: argparse.Namespace) -> int:
    from flexrbo_interfaces.action import Optimise
    from flexrbo_interfaces.msg import TipState

    from flexrbo_ros.cli.call import _FeedbackBar, send_goal
    from flexrbo_ros.cli.common import CLIError
    from flexrbo_ros.cli.up import Suite, free_domain_id
    from flexrbo_ros.nodes.rosutil import Session

    if args.workers < 1:
        raise CLIError("--workers must be >= 1")
    out = os.path.abspath(args.out)
    domain = args.domain_id if args.domain_id is not None else free_domain_id()
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.pop("ROS_STATIC_PEERS", None)
    os.environ.update({"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    os.environ.pop("ROS_STATIC_PEERS", None)

    shares: dict[str, int] = {}
    eval_time = [0.0, 0]
    lock = threading.Lock()

    def echo(line: str) -> None:
        m = _BATCH.search(line)
        if m:
            with lock:
                eval_time[0] += float(m.group(2))
                eval_time[1] += 1
                for part in m.group(3).split(","):
                    name, _, n = part.strip().rpartition(" ")
                    if name:
                        shares[name] = shares.get(name, 0) + int(n)
        if args.verbose:
            print(line, flush=True)

    print(f"flexrbo demo: starting the suite (simulator, {args.workers} reliability workers, optimiser) in ROS "
          f"domain {domain}, localhost only", flush=True)
    t_start = time.monotonic()
    suite = Suite(args.workers, env=env, echo=echo)
    try:
        suite.start()
        if not suite.wait_for_discovery(30.0):
            print("flexrbo demo: warning: the optimiser has not found every worker yet", file=sys.stderr)
        print(f"flexrbo demo: {', '.join(n.name for n in suite.nodes)} serving after "
              f"{time.monotonic() - t_start:.1f} s", flush=True)
        with Session("flexrbo_demo") as s:
            got = []
            s.node.create_subscription(TipState, "tip_state", lambda m: got.append(m), 10)
            deadline = time.monotonic() + 20
            while not got and time.monotonic() < deadline:
                s.spin_once(0.1)
            if got:
                m = got[0]
                print(f"flexrbo demo: simulator: t={m.time_from_start:.3f} s into the manoeuvre, tip deflection "
                      f"{m.tip_deflection * 1e3:+.4f} mm, hub angle {m.hub_angle:+.4f} rad", flush=True)
            goal = Optimise.Goal(problem=args.problem, population=args.population, generations=args.generations,
                                 seed=args.seed, method="form", output_dir=out)
            print(f"flexrbo demo: optimising {args.problem} ({args.population} x {args.generations}, FORM) through "
                  f"/flexrbo/optimiser/optimise ...", flush=True)
            bar = _FeedbackBar(args.problem, args.generations)
            last = {"t": 0.0}

            def feedback(fb) -> None:
                if bar.bar.tty:  # a terminal: the progress bar; a log: a line every 10 generations
                    bar(fb)
                elif fb.generation % 10 == 0 or fb.generation == 1:
                    print(f"  generation {fb.generation}/{args.generations}: {fb.evaluations} designs, "
                          f"{fb.non_dominated} non-dominated, hypervolume {fb.hypervolume:.4f}, {fb.elapsed_s:.1f} s",
                          flush=True)
                last["t"] = fb.elapsed_s

            t0 = time.monotonic()
            try:
                status, result = send_goal(s, goal, on_feedback=feedback)
            finally:
                bar.close()
            wall = time.monotonic() - t0
        if result is None or not result.success:
            print(f"flexrbo demo: the optimisation failed: {result.message if result else 'goal rejected'}",
                  file=sys.stderr)
            return 1
        res = json.loads(result.result_json)
    finally:
        codes = suite.stop()
    _summary(res, result, shares, eval_time, wall, codes, out)
    return 0


def _summary(res: dict, result, shares: dict, eval_time, wall: float, codes: dict, out: str) -> None:
    sols = res["solutions"]
    total = sum(shares.values()) or 1
    rows = [
        ("problem", f"{res['problem']['name']}: {res['problem']['description']}"),
        ("settings", f"population {res['settings']['optimiser']['population']}, generations "
                     f"{res['settings']['optimiser']['generations']}, seed {res['settings']['optimiser']['seed']}, "
                     f"{res['settings']['evaluation']['method']}"),
        ("designs evaluated", f"{res['evaluations']} ({res['model_runs']} model runs of the limit state)"),
        ("wall time", f"{wall:.1f} s for the action ({res['evaluations'] / max(wall, 1e-9):.0f} designs/s), "
                      f"{eval_time[0]:.1f} s in {eval_time[1]} distributed evaluations"),
        ("workers", ", ".join(f"{k} {v} designs ({100 * v / total:.0f} %)" for k, v in sorted(shares.items()))),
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
        print(f"{d[0]:14.4e} {d[1]:9.5f} {d[2]:9.5f} {sol['actuator_power']:9.4f} {sol['reliability']:8.4f} "
              f"{sol['mass']:8.4f} {sol['static_tip_deflection']:10.3e}")
    print()
    print("files: " + ", ".join(os.path.basename(f) for f in result.output_files))
    print("stopped: " + ", ".join(f"{k} ({v})" for k, v in codes.items()))
