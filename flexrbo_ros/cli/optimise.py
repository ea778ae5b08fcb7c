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
``DIR/fronts.png`` (type III, Fig. 10 style) or ``DIR/optima.png`` (type I). The run is
:class:`flexrbo_ros.optimisation.run.Run`, as over ROS; this module only presents it.
"""

from __future__ import annotations

import argparse
import sys
import time

from flexrbo_ros.cli.common import CLIError, add_model_arguments, model_parameters, print_json
from flexrbo_ros.cli.options import add_option, add_options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from flexrbo_ros.optimisation.settings import EVALUATION_OPTIONS as E
    from flexrbo_ros.optimisation.settings import OPTIMISER_OPTIONS as O
    from flexrbo_ros.service.declarations import OPTIMISE_GOAL as G

    parser.add_argument("--problem", required=True, metavar="NAME", help=G["problem"].help)
    add_option(parser, G["min_reliability"], default=None, nargs="+", metavar="R",
               help="reliability bound R(l) of types I and III (default 0); several values run one after the other "
                    "(paper: 0 0.33 0.66 1)")
    add_option(parser, O["population"])
    add_option(parser, O["generations"], default=None,
               help=O["generations"].describe(default=False) + f" (default {O['generations'].default}; with --resume: "
               "the checkpoint's)")
    add_option(parser, O["seed"])
    add_option(parser, E["method"], help=E["method"].describe() + "; FORM costs about 27 model runs per design, "
               "the sampling methods --samples runs per design")
    add_options(parser, E.only("samples"))
    add_option(parser, E["seed"], flag="--reliability-seed", dest="reliability_seed")
    add_options(parser, E.only("uncertainty", "fidelity"))
    add_option(parser, O["crossover_prob"])
    parser.add_argument("--out", metavar="DIR", help="write result.json, solutions.csv, history.csv, "
                        "plots and the per-generation checkpoint into DIR")
    parser.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.pkl, to the run's own "
                        "number of generations or to --generations (more than the run had extends it; needs --out; "
                        "only checkpoints signed with your key, see flexrbo_ros.optimisation.checkpoint)")
    parser.add_argument("--json", action="store_true", help="print the result JSON on stdout")
    parser.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")
    add_model_arguments(parser)


class ProgressBar:
    """Progress of a run on a stream: a tqdm bar on a terminal; elsewhere (a log file, a
    pipe) a plain line at the first generation, then at most every ``log_every_s``
    seconds, and at the last. Feed it GenerationRecords (or anything with their fields)."""

    def __init__(self, label: str, stream=None, log_every_s: float = 10.0):
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.label = label
        self.log_every_s = log_every_s
        self._logged = -float("inf")
        self._bar = None

    def _text(self, rec) -> str:
        best = f" best {rec.best[0]:.5g}" if rec.best else f" nd {rec.n_nondominated:2d} HV {rec.hypervolume:.4f}"
        known = rec.generations > 0  # 0: a total this caller does not know (a resumed goal)
        return f"gen {rec.generation}{f'/{rec.generations}' if known else ''} evals {rec.evaluations}{best}"

    def __call__(self, rec) -> None:
        if self.tty:
            self._draw(rec)
            return
        known = rec.generations > 0
        now = time.monotonic()
        if now - self._logged < self.log_every_s and (not known or rec.generation < rec.generations):
            return
        self._logged = now
        eta = rec.elapsed_s / max(1, rec.generation) * (rec.generations - rec.generation) if known else 0.0
        self.stream.write(f"{self.label} {self._text(rec)} {rec.elapsed_s:.1f}s"
                          + (f" eta {eta:.0f}s" if known else "") + "\n")
        self.stream.flush()

    def _draw(self, rec) -> None:
        from tqdm import tqdm

        if self._bar is None:
            self._bar = tqdm(total=rec.generations or None, initial=rec.generation, file=self.stream, desc=self.label,
                             unit="gen", mininterval=0, miniters=1, postfix=self._text(rec),
                             bar_format="{desc} [{bar:24}] {postfix} {elapsed} eta {remaining}")
            return
        self._bar.set_postfix_str(self._text(rec), refresh=False)
        self._bar.update(rec.generation - self._bar.n)

    def note(self, text: str) -> None:
        """A line of its own, on a new line when the bar is drawn."""
        self.stream.write(("\n" if self._bar is not None else "") + f"{self.label}: {text}\n")
        self.stream.flush()

    @property
    def drawing(self) -> bool:
        """A bar is on the terminal's current line (a note must start on a new one)."""
        return self._bar is not None

    def close(self) -> None:
        if self._bar is not None:
            self._bar.disable = True  # its last line stays as drawn
            self._bar = None
            self.stream.write("\n")
            self.stream.flush()


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from flexrbo_ros.optimisation.output import result_json
    from flexrbo_ros.optimisation.problems import problem_spec
    from flexrbo_ros.optimisation.run import Run, run_bounds
    from flexrbo_ros.optimisation.settings import EvaluationSettings, OptimiserSettings

    if args.resume and not args.out:
        raise CLIError("--resume needs --out DIR (the checkpoint lives there)")
    spec = problem_spec(args.problem)
    options = dict(params=model_parameters(args), resume_generations=args.generations is None,
                   settings=OptimiserSettings(population=args.population, generations=args.generations or OptimiserSettings().generations,
                                              seed=args.seed, crossover_prob=args.crossover_prob),
                   evaluation=EvaluationSettings(method=args.method, samples=args.samples, seed=args.reliability_seed,
                                                 uncertainty=args.uncertainty, fidelity=args.fidelity))
    bounds = args.min_reliability if args.min_reliability is not None else [0.0]
    view = _Presenter()
    try:
        if args.out and len(bounds) > 1:
            outcomes = run_bounds(spec, bounds, args.out, resume=args.resume, plots=not args.no_plots,
                                  note=view.note, start=view.start, **options)
        else:
            job = Run(spec.with_min_reliability(bounds[0]), Path(args.out) if args.out else None, resume=args.resume,
                      plots=not args.no_plots, note=lambda text: view.note(job.spec.label, text), what="--out")
            outcomes = [job.execute(progress=view.start(job), **options)]
    except KeyboardInterrupt:
        view.interrupted()
        raise
    finally:
        view.close()
    results = [o.result for o in outcomes]
    if args.json:
        print_json(result_json(results[0]) if len(results) == 1 else [result_json(r) for r in results])
    else:
        for r in results:
            print(r.summary())
    return 0


class _Presenter:
    """What the user sees of the runs: a progress bar each, the pipeline's notes on stderr,
    and where the checkpoint is when Ctrl-C stops a run."""

    def __init__(self):
        self.bar: ProgressBar | None = None
        self.current = None

    def note(self, label: str, text: str) -> None:
        hint = "; --resume continues a run instead" if text.startswith("removed the results") else ""
        newline = "\n" if self.bar is not None and self.bar.drawing else ""
        print(f"{newline}flexrbo: {label}: {text}{hint}", file=sys.stderr)

    def start(self, run) -> ProgressBar:
        self.close()
        self.current, self.bar = run, ProgressBar(run.spec.label)
        return self.bar

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def interrupted(self) -> None:
        self.close()
        if self.current is not None and self.current.checkpoint_kept:
            print(f"flexrbo: {self.current.spec.label} stopped; the last finished generation is in "
                  f"{self.current.checkpoint}: run the same command with --resume to continue", file=sys.stderr)
