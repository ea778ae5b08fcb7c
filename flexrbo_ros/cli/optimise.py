"""``flexrbo optimise``: a Table 3 problem solved in-process (GA / NSGA-II, paper settings).

Examples::

    flexrbo optimise --problem II-d --out runs/II-d
    flexrbo optimise --problem I-b --min-reliability 0.33 --json
    flexrbo optimise --problem III-g --min-reliability 0 0.33 0.66 --out runs/III-g
    flexrbo optimise --problem II-d --out runs/II-d --resume     # continue after Ctrl-C
    flexrbo optimise --problem II-d --out runs/II-d --resume --generations 150   # extend a run

With ``--out DIR``: ``result.json``, ``solutions.csv``, ``history.csv`` (hypervolume per
generation), ``front.png``, ``hypervolume.png`` and ``checkpoint.pkl`` (rewritten
atomically after every generation; ``--resume`` continues from it and ends with
exactly the result of an uninterrupted run, also when ``--generations`` asks for more
than the run was started with). Several ``--min-reliability`` values run
one after the other, each into ``DIR/R<value>/``, plus the combined plot
``DIR/fronts.png`` (type III, Fig. 10 style) or ``DIR/optima.png`` (type I).
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from flexrbo_ros.cli.common import CLIError, add_fidelity_argument, add_model_arguments, add_uncertainty_argument, model_parameters, print_json
from flexrbo_ros.cli.common import MAX_SAMPLES, SEED_MAX, integer


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--problem", required=True, metavar="NAME",
                        help="Table 3 problem: I-a, I-b, I-c (GA), II-d, II-e, II-f, III-g, III-h (NSGA-II)")
    parser.add_argument("--min-reliability", type=float, nargs="+", default=None, metavar="R",
                        help="reliability bound R(l) of types I and III (default 0); several values run "
                        "one after the other (paper: 0 0.33 0.66 1)")
    parser.add_argument("--population", type=integer(4, 100_000), default=45, help="population size (default 45, the paper's)")
    parser.add_argument("--generations", type=integer(1, 1_000_000), default=None,
                        help="generations, the initial population counting as the first (default 100; with "
                        "--resume: the checkpoint's)")
    parser.add_argument("--seed", type=integer(0, SEED_MAX), default=1, help="seed of the optimiser's random generator (default 1)")
    parser.add_argument("--method", default="form", choices=["form", "mcs", "lhs", "is"],
                        help="reliability method (default form, about 27 model runs per design; mcs/lhs/is cost "
                        "--samples runs per design, e.g. 2000 x 4500 designs at paper scale is several minutes)")
    parser.add_argument("--samples", type=integer(2, MAX_SAMPLES), default=None,
                        help="samples per design of the sampling methods (default 15000 for mcs and lhs, 2000 for is)")
    parser.add_argument("--reliability-seed", type=integer(0, SEED_MAX), default=0,
                        help="seed of the reliability samples, common to all designs (default 0)")
    add_uncertainty_argument(parser)
    add_fidelity_argument(parser)
    parser.add_argument("--crossover-prob", type=float, default=0.8, help="SBX crossover probability (default 0.8)")
    parser.add_argument("--out", metavar="DIR", help="write result.json, solutions.csv, history.csv, "
                        "plots and the per-generation checkpoint into DIR")
    parser.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.pkl, to the run's own number of generations or "
                        "to --generations (more than the run had extends it; needs --out; only checkpoints signed with your key, see flexrbo_ros.optimisation.checkpoint)")
    parser.add_argument("--json", action="store_true", help="print the result JSON on stdout")
    parser.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")
    add_model_arguments(parser)


class ProgressBar:
    """Progress on stderr: one self-overwriting line on a terminal; elsewhere (a log
    file, a pipe) a plain line at the first generation, then at most every
    ``log_every_s`` seconds, and at the last."""

    def __init__(self, label: str, stream=None, width: int = 24, log_every_s: float = 10.0):
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.label = label
        self.width = width
        self.log_every_s = log_every_s
        self._logged = -math.inf
        self._open = False

    def __call__(self, rec) -> None:
        best = f" best {rec.best[0]:.5g}" if rec.best else f" nd {rec.n_nondominated:2d} HV {rec.hypervolume:.4f}"
        known = rec.generations > 0  # 0: a total this caller does not know (a resumed goal)
        eta = rec.elapsed_s / max(1, rec.generation) * (rec.generations - rec.generation) if known else 0.0
        text = (f"gen {rec.generation}{f'/{rec.generations}' if known else ''} evals {rec.evaluations}{best} "
                f"{rec.elapsed_s:.1f}s" + (f" eta {eta:.0f}s" if known else ""))
        if self.tty:
            done = int(self.width * rec.generation / max(1, rec.generations))
            self.stream.write(f"\r{self.label} [{'#' * done}{'.' * (self.width - done)}] {text} ")
            self._open = True
        else:
            now = time.monotonic()
            if now - self._logged < self.log_every_s and (not known or rec.generation < rec.generations):
                return
            self._logged = now
            self.stream.write(f"{self.label} {text}\n")
        self.stream.flush()

    def close(self) -> None:
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False


def _probability(p: float) -> str:
    """A probability to 4 digits, near 1 as ``1 - q`` (0.99999987 is not 'reliability=1')."""
    if 0.9999 < p < 1.0:
        return f"1 - {1.0 - p:.2g}"
    return f"{p:.4g}"


def _summary(result) -> str:
    spec = result.problem
    head = (f"{spec.label}: {result.status}, {len(result.solutions)} solution(s), {result.evaluations} designs, "
            f"{result.model_runs} model runs, {result.elapsed_s:.1f} s, hypervolume {result.hypervolume:.4f}")
    lines = [head]
    show = result.solutions if len(result.solutions) <= 6 else result.solutions[:: max(1, len(result.solutions) // 6)]
    for s in show:
        d = s["design"]
        objs = ", ".join(f"{q}={s[q]:.5g}" for q in spec.objectives)
        extra = "" if "reliability" in spec.objectives else f", reliability={_probability(s['reliability'])}"
        lines.append(f"  x_d=[{d[0]:.4e} {d[1]:.5f} {d[2]:.5f}]  {objs}{extra}{'' if s['feasible'] else '  (infeasible)'}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from flexrbo_ros.optimisation.driver import OptimiserSettings, optimise
    from flexrbo_ros.optimisation.evaluation import EvaluationSettings
    from flexrbo_ros.optimisation.output import (BOUND_PLOTS, RUN_FILES, bound_folder, checkpoint_path,
                                                 clear_on_first_generation, clear_run_files, plot_fronts_by_bound,
                                                 plot_optima, result_json, write_outputs)
    from flexrbo_ros.optimisation.problems import problem_spec

    spec = problem_spec(args.problem)
    bounds = args.min_reliability if args.min_reliability is not None else [0.0]
    specs = [spec.with_min_reliability(r) for r in bounds]
    if args.resume and not args.out:
        raise CLIError("--resume needs --out DIR (the checkpoint lives there)")
    params = model_parameters(args)
    settings = OptimiserSettings(population=args.population, generations=args.generations or 100, seed=args.seed,
                                 crossover_prob=args.crossover_prob)
    evaluation = EvaluationSettings(method=args.method, samples=args.samples, seed=args.reliability_seed,
                                    uncertainty=args.uncertainty, fidelity=args.fidelity)
    out = Path(args.out) if args.out else None
    if out is not None and out.exists() and not out.is_dir():
        raise CLIError(f"--out {out} is a file, not a folder")
    several = len(specs) > 1
    folders = [bound_folder(out, s.min_reliability) for s in specs] if (out is not None and several) else None
    if folders is not None and len(set(folders)) < len(folders):
        raise CLIError("--min-reliability values must differ (to 12 significant digits: each has its folder R<value>)")
    results = []
    for i, s in enumerate(specs):
        folder = None
        if out is not None:
            folder = folders[i] if several else out
            folder.mkdir(parents=True, exist_ok=True)
        ckpt = checkpoint_path(folder) if folder is not None else None
        if args.resume and ckpt is not None and not ckpt.exists():
            print(f"flexrbo: no checkpoint in {folder}; starting {s.label} afresh", file=sys.stderr)
        bar = ProgressBar(s.label)
        progress = bar
        if folder is not None and not (args.resume and ckpt.exists()):
            # a fresh run: once it has its first generation, nothing of an earlier run stays beside it
            def note(removed, s=s, folder=folder):
                print(f"\nflexrbo: {s.label}: removed the results of an earlier run in {folder} "
                      f"({', '.join(p.name for p in removed)}); --resume continues a run instead", file=sys.stderr)

            progress = clear_on_first_generation(bar, folder, note, names=RUN_FILES[:-1] + (() if several else BOUND_PLOTS),
                                                 keep_folders=None if several else ())
        try:
            res = optimise(s, params=params, evaluation=evaluation, settings=settings, checkpoint=ckpt,
                           resume=args.resume, resume_generations=args.generations is None, progress=progress)
        except KeyboardInterrupt:
            bar.close()
            if ckpt is not None and ckpt.exists():
                print(f"flexrbo: {s.label} stopped; the last finished generation is in {ckpt}: "
                      "run the same command with --resume to continue", file=sys.stderr)
            raise
        bar.close()
        results.append(res)
        if folder is not None:
            write_outputs(res, folder, plots=not args.no_plots)
        if not args.json:
            print(_summary(res))
    if out is not None and several:
        # all bounds done: the files of an earlier single run, the other R<value>/ of an
        # earlier run with other bounds, and its combined plots go; new ones are drawn
        clear_run_files(out, RUN_FILES + BOUND_PLOTS, keep_folders=folders)
        if not args.no_plots and spec.rbo_type == "III":
            plot_fronts_by_bound(results, out / "fronts.png")
        elif not args.no_plots and spec.rbo_type == "I":
            plot_optima(results, out / "optima.png")
    if args.json:
        print_json(result_json(results[0]) if len(results) == 1 else [result_json(r) for r in results])
    return 0

