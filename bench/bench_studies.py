"""Paper-scale studies in seconds (issue 18), measured in one run.

1. II-d (45 x 100, FORM) in process, end to end as ``flexrbo optimise`` runs it (a
   checkpoint after every generation), against its limit: the model runs it did times the
   linear model's cost per run in a 15,000-row call (random designs inside Table 6's
   bounds, u ~ N(0, I), the default threads), measured right before each run. Target:
   end to end within 1.5x of the limit. ``--rounds`` runs, each with an empty cache of
   answers; the limit is the best of 3 calls. Also where the run's time goes.
2. ``flexrbo paper`` (paper scale) end to end in a fresh folder, target < 90 s: its
   sections and runs as it reports them, and the peak resident memory (VmHWM) of each of
   its processes (the command and its worker processes).
3. The peak resident memory of each node of ``flexrbo up --workers 2`` (simulator,
   reliability_1, reliability_2, optimiser) over an II-d goal of 45 x 100, target < 400 MB
   each (private ROS domain, discovery on localhost).

    python bench/bench_studies.py [--rounds 2] [--skip-paper] [--skip-nodes]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from _timing import best_of, design_mix, keep_freed_memory  # bench/ is on sys.path when run as a script

LIMIT_ROWS = 15_000
RATIO_TARGET = 1.5
PAPER_TARGET_S = 90.0
NODE_TARGET_MB = 400.0


def per_run_cost(params) -> float:
    """[s] the linear model's cost per run in one call of LIMIT_ROWS rows (best of 3)."""
    from flexrbo_ros.model.dynamics import tip_vibration

    X, U = design_mix(LIMIT_ROWS, params)
    return best_of(lambda: tip_vibration(X, params, U), 3)[0] / LIMIT_ROWS


def iid_run(generations: int):
    """II-d end to end with an empty cache: (result, wall [s], model runs done, evaluator timings)."""
    from flexrbo_ros.optimisation import evaluation
    from flexrbo_ros.optimisation.driver import OptimiserSettings, optimise
    from flexrbo_ros.optimisation.problems import problem_spec

    spec = problem_spec("II-d")
    evaluation.DESIGN_CACHE.clear()
    ev = evaluation.InProcessEvaluator(spec)
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        res = optimise(spec, evaluator=ev, settings=OptimiserSettings(generations=generations),
                       checkpoint=Path(tmp) / "checkpoint.pkl")
        wall = time.perf_counter() - t
    return res, wall, res.model_runs, ev.timings  # the cache is empty at the start: no hits within a run


def part_iid(rounds: int, generations: int) -> bool:
    from flexrbo_ros.model import parallel
    from flexrbo_ros.model.parameters import ManipulatorParameters

    params = ManipulatorParameters()
    print(f"1. II-d (45 x {generations}, FORM) in process against its limit ({LIMIT_ROWS} rows per call, "
          f"{parallel.default_threads()} model threads)")
    ratios = []
    for k in range(rounds):
        c = per_run_cost(params)
        res, wall, runs, tm = iid_run(generations)
        limit = runs * c
        ratios.append(wall / limit)
        t = res.timings
        print(f"  round {k + 1}: end to end {wall:6.2f} s, {runs} model runs x {c * 1e6:.1f} us = limit {limit:5.2f} s, "
              f"ratio {wall / limit:.2f}")
        print(f"    where: reliability {tm['reliability_s']:.2f} s, objectives {tm['model_s']:.2f} s, "
              f"pymoo {t['pymoo_s']:.2f} s, checkpoint {t['checkpoint_s']:.2f} s, set-up {t['setup_s']:.2f} s, "
              f"final solutions {t['final_s']:.2f} s; hypervolume {res.hypervolume:.6f}")
    best = min(ratios)
    ok = best <= RATIO_TARGET
    print(f"  II-d / limit: best {best:.2f}, rounds {min(ratios):.2f}-{max(ratios):.2f} (target <= {RATIO_TARGET:g}) "
          f"{'met' if ok else 'NOT met'}")
    return ok


def _status_kb(pid: int, field: str) -> int:
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return 0
    m = re.search(rf"^{field}:\s+(\d+) kB", text, re.M)
    return int(m.group(1)) if m else 0


def _tree(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        for task in Path(f"/proc/{p}/task").glob("*/children") if Path(f"/proc/{p}").exists() else ():
            try:
                todo += [int(c) for c in task.read_text().split()]
            except OSError:
                pass
    return out


class PeakMemory:
    """Samples VmHWM (peak resident size) of the process trees of ``pids`` every 0.2 s."""

    def __init__(self, pids: dict[str, int]):
        self.pids, self.peak_kb, self.names = pids, {}, {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(0.2):
            self.sample()

    def sample(self) -> None:
        for name, root in self.pids.items():
            for k, pid in enumerate(_tree(root)):
                kb = _status_kb(pid, "VmHWM")
                if kb:
                    self.names.setdefault(pid, name if k == 0 else f"{name} child {pid}")
                    self.peak_kb[pid] = max(self.peak_kb.get(pid, 0), kb)

    def stop(self) -> dict[str, float]:
        """{process: peak MB}, sampled once more first."""
        self.sample()
        self._stop.set()
        self._thread.join()
        return {self.names[pid]: kb / 1024 for pid, kb in self.peak_kb.items()}


def part_paper() -> bool:
    print("2. flexrbo paper (paper scale) end to end, in a fresh folder")
    flexrbo = Path(sys.executable).with_name("flexrbo")
    with tempfile.TemporaryDirectory() as out:
        t = time.perf_counter()
        proc = subprocess.Popen([str(flexrbo), "paper", "--out", out], stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)
        mem = PeakMemory({"flexrbo paper": proc.pid})
        lines = proc.stderr.read().splitlines()
        proc.wait()
        wall = time.perf_counter() - t
        peaks = mem.stop()
    done = [ln.removeprefix("flexrbo paper: ") for ln in lines if " done in " in ln or " designs in " in ln]
    runs = [float(m.group(1)) for ln in done if (m := re.search(r"designs in ([\d.]+) s", ln))]
    print("  " + "; ".join(ln for ln in done if "section" in ln))
    print(f"  {len(runs)} optimisation runs, {sum(runs):.1f} s together, the longest {max(runs, default=0):.1f} s")
    print("  peak resident memory: " + ", ".join(f"{name} {mb:.0f} MB" for name, mb in peaks.items()))
    ok = proc.returncode == 0 and wall < PAPER_TARGET_S
    print(f"  flexrbo paper end to end {wall:.1f} s (exit {proc.returncode}; target < {PAPER_TARGET_S:g} s) "
          f"{'met' if ok else 'NOT met'}")
    return ok


def part_nodes(generations: int) -> bool:
    from flexrbo_ros.cli.up import Suite, free_domain_id
    from flexrbo_ros.client import SuiteClient

    print(f"3. the nodes' peak resident memory over an II-d goal (45 x {generations}), 2 reliability workers")
    domain = free_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    with tempfile.TemporaryDirectory() as root:
        suite = Suite(2, env=env, node_args={"optimiser": ["-p", f"output_root:={root}"]})
        suite.start()
        try:
            mem = PeakMemory({n.name: n.proc.pid for n in suite.nodes})
            t = time.perf_counter()
            with SuiteClient(domain_id=domain) as client:
                status, result = client.optimise({"problem": "II-d", "generations": generations, "no_plots": True})
            wall = time.perf_counter() - t
            peaks = mem.stop()
        finally:
            suite.stop()
    own = {name: mb for name, mb in peaks.items() if " child " not in name}
    print(f"  goal: {'succeeded' if result.success else 'FAILED: ' + result.message} in {wall:.1f} s")
    print("  peak resident memory: " + ", ".join(f"{name} {mb:.0f} MB" for name, mb in own.items()))
    ok = result.success and max(own.values()) < NODE_TARGET_MB
    print(f"  largest node {max(own.values()):.0f} MB (target < {NODE_TARGET_MB:g} MB) {'met' if ok else 'NOT met'}")
    return ok


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2, help="II-d runs, each against a limit measured before it")
    ap.add_argument("--generations", type=int, default=100, help="generations of the II-d runs and goal (paper: 100)")
    ap.add_argument("--skip-paper", action="store_true", help="leave out part 2 (flexrbo paper)")
    ap.add_argument("--skip-nodes", action="store_true", help="leave out part 3 (the nodes)")
    args = ap.parse_args(argv)
    print(keep_freed_memory())
    ok = part_iid(args.rounds, args.generations)
    if not args.skip_paper:
        ok &= part_paper()
    if not args.skip_nodes:
        ok &= part_nodes(args.generations)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
