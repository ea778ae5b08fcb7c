"""Reliability speed (issue 4), measured side by side in one run.

1. MCS (Latin hypercube) with 15,000 samples of one design: wall time (target < 1 s),
   next to one tip_vibration call on the same 15,000 points (the model's share).
2. FORM for one design: wall time (target < 50 ms), model runs and calls.
3. FORM for a population of 45 designs: one batched design_reliability call against
   45 separate calls (no target: issue 18 retired the 10x of issue 4 after measuring its
   ceiling, printed here), with the largest difference in R between them,
   and the same split for the time spent inside the model (tip_vibration) and outside it
   (the engine): the model's cost per run in big calls bounds what batching can gain.
4. The batched FORM engine against the generator engine it replaced (frozen in
   tests/reliability/_form_reference.py), on the same 45 designs: its own cost per round
   (the time outside g_batch, with the rounds' values replayed) and the whole batched
   FORM call with the model, both side by side in interleaved repeats (median and
   spread of the per-repeat ratios). No target: evidence for issue 18.

    python bench/bench_reliability.py [--repeat 3]

Exit status 1 if a target is missed (the lines say which).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

from _timing import best_of, keep_freed_memory  # bench/ is on sys.path when run as a script
from flexrbo_ros.model import manoeuvre as mv
from flexrbo_ros.model import parallel
from flexrbo_ros.model.dynamics import build_system, linear_response, tip_vibration
from flexrbo_ros.model.parameters import DESIGN_LOWER, DESIGN_UPPER, ManipulatorParameters
from flexrbo_ros.reliability import ManipulatorLimitState, design_reliability, form_batch
from flexrbo_ros.reliability.sampling import _lhs_normal

DESIGN = np.array([2e-5, 0.002, 0.029])  # R about 0.14: a design point well inside the domain
POPULATION = 45


def line(name, value, target, good, extra=""):
    print(f"{name:52s} {value:>14s}   target {target:<10s} {'OK' if good else 'MISSED'}{('   ' + extra) if extra else ''}")
    return good


class RecordingLimitState(ManipulatorLimitState):
    """The limit state, keeping the (designs, u) rows of every model call."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.recorded: list[tuple[np.ndarray, np.ndarray]] = []

    def delta(self, u, k_index=None):
        k = np.zeros(len(u), dtype=int) if k_index is None else np.asarray(k_index, dtype=int)
        self.recorded.append((self.designs[k], np.array(u, dtype=float)))
        return super().delta(u, k_index)


def without_peak_search(calls, params, repeat) -> float:
    """Wall time [s] of the model calls ``calls`` up to, not including, the peak search."""
    def run():
        for d, u in calls:
            linear_response(build_system(d, params, u))
    return best_of(run, repeat)[0]


def peak_search_alone(calls, params, repeat) -> float:
    """Wall time [s] of the peak searches of ``calls`` (responses built beforehand)."""
    t0, t1 = mv.window(params.manoeuvre)
    responses = [linear_response(build_system(d, params, u)) for d, u in calls]
    return best_of(lambda: [r.peak_abs_tip(t0, t1) for r in responses], repeat)[0]


def reference_engine():
    """The frozen generator engine of tests/reliability/_form_reference.py."""
    path = Path(__file__).resolve().parents[1] / "tests" / "reliability" / "_form_reference.py"
    spec = importlib.util.spec_from_file_location("_form_reference", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


class Replay:
    """A limit state that returns recorded values call by call and keeps the CPU time
    spent in it."""

    def __init__(self, values):
        self.values, self.calls, self.seconds = values, 0, 0.0

    def __call__(self, u, k_index):
        t = time.process_time()
        v = self.values[self.calls]
        self.calls += 1
        self.seconds += time.process_time() - t
        return v


def engines_side_by_side(pop, params, repeat) -> None:
    """Section 4: the engine's own cost per round and the batched call, new against old."""
    engines = {"batched": form_batch, "generator": reference_engine().form_batch}
    ls = ManipulatorLimitState(pop, params)
    opts = ls.form_options
    values = []
    form_batch(lambda u, k: values.append(ls(u, k)) or values[-1], ls.K, ls.dim, **opts)
    per_round = {name: [] for name in engines}
    whole = {name: [] for name in engines}
    for _ in range(repeat):
        for name, engine in engines.items():
            replay = Replay(values)
            t = time.process_time()
            engine(replay, ls.K, ls.dim, **opts)
            per_round[name].append((time.process_time() - t - replay.seconds) / replay.calls)
            model = ManipulatorLimitState(pop, params)
            t = time.perf_counter()
            engine(model, ls.K, ls.dim, **opts)
            whole[name].append(time.perf_counter() - t)
    for label, times, unit, what in (
            ("engine per round: generator / batched", per_round, 1e3, "ms CPU outside g_batch, values replayed"),
            ("FORM call: generator / batched engine", whole, 1.0, "s wall, with the model")):
        new, old = np.array(times["batched"]), np.array(times["generator"])
        ratios = old / new
        print(f"{f'{len(pop)} designs, {label}':52s} {np.median(ratios):>13.2f}x   generator "
              f"{np.median(old) * unit:.3f}, batched {np.median(new) * unit:.3f} {what} (medians of {repeat} "
              f"interleaved repeats, {len(values)} rounds; ratio per repeat {ratios.min():.2f} to {ratios.max():.2f})")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="best of N repeats (default 3)")
    args = ap.parse_args()
    print(keep_freed_memory())
    params = ManipulatorParameters()
    ok = True
    print(f"model threads: {parallel.default_threads()} (flexrbo_ros.model.parallel; FLEXRBO_THREADS to change)")

    # warm-up (imports, caches)
    design_reliability(DESIGN, params)

    # 1. MCS 15,000 of one design
    t_mcs, mcs = best_of(lambda: design_reliability(DESIGN, params, method="lhs", samples=15000, seed=0)[0], args.repeat)
    u = _lhs_normal(np.random.default_rng(0), 15000, ManipulatorLimitState(DESIGN, params).dim)
    t_model, _ = best_of(lambda: tip_vibration(DESIGN[None], params, u), args.repeat)
    ok &= line("MCS (LHS) 15,000 samples, one design", f"{t_mcs:.3f} s", "< 1 s", t_mcs < 1.0,
               f"R = {mcs.reliability:.4f}; the model call alone {t_model:.3f} s ({t_model / t_mcs:.0%})")

    # 2. FORM one design
    t_form, form = best_of(lambda: design_reliability(DESIGN, params)[0], max(args.repeat, 5))
    ok &= line("FORM, one design", f"{t_form * 1e3:.1f} ms", "< 50 ms", t_form < 0.05,
               f"R = {form.reliability:.4f}, beta = {form.beta:.4f}, {form.evaluations} model runs in "
               f"{form.calls} calls, converged={form.converged}")

    # 3. FORM for 45 designs: batched against separate calls, side by side
    rng = np.random.default_rng(0)
    pop = DESIGN_LOWER + (DESIGN_UPPER - DESIGN_LOWER) * rng.random((POPULATION, 3))
    def batched():  # (results, the limit states): model time and calls of the same run
        ls = ManipulatorLimitState(pop, params)
        return design_reliability(pop, params, limit_state=ls), [ls]

    def separate():
        lss = [ManipulatorLimitState(x, params) for x in pop]
        return [design_reliability(x, params, limit_state=ls)[0] for x, ls in zip(pop, lss)], lss

    t_batch, (batch, ls_b) = best_of(batched, args.repeat)
    m_batch = sum(ls.model_seconds for ls in ls_b)
    t_sep, (sep, ls_s) = best_of(separate, args.repeat)
    m_sep = sum(ls.model_seconds for ls in ls_s)
    ratio = t_sep / t_batch
    d_r = max(abs(a.reliability - b.reliability) for a, b in zip(batch, sep))
    runs_b = ls_b[0].evaluations
    calls_b = ls_b[0].calls
    calls_s = sum(ls.calls for ls in ls_s)
    print(f"{f'FORM, {POPULATION} designs: 45 separate calls / 1 batched':52s} {f'{ratio:.1f}x':>14s}   "
          f"batched {t_batch:.3f} s, separate {t_sep:.3f} s; max |R_batched - R_separate| = {d_r:.1e}")
    ok &= line("  the same answers, batched and separate", f"{d_r:.1e}", "== 0", d_r == 0.0)
    print(f"{'  of which in the model':52s} {m_sep / m_batch:>13.1f}x   batched: {m_batch:.3f} s in {calls_b} calls "
          f"({runs_b} runs, {m_batch / runs_b * 1e3:.3f} ms/run); separate: {m_sep:.3f} s in {calls_s} calls "
          f"({m_sep / calls_s * 1e3:.2f} ms/call); engine overhead {t_batch - m_batch:.3f} s / {t_sep - m_sep:.3f} s")
    threads = parallel.default_threads()
    if threads > 1:  # what batching gains without the threads it can use
        parallel.set_threads(1)
        t_b1, _ = best_of(batched, args.repeat)
        t_s1, _ = best_of(separate, args.repeat)
        parallel.set_threads(None)
        print(f"{'  the same in one thread':52s} {t_s1 / t_b1:>13.1f}x   batched {t_b1:.3f} s, separate {t_s1:.3f} s "
              f"(separate calls are too small to be cut among threads)")
    # the ceiling of a free peak search (per row) and a free batched engine, from the same calls
    rec_b = RecordingLimitState(pop, params)
    design_reliability(pop, params, limit_state=rec_b)
    rec_s = [RecordingLimitState(x, params) for x in pop]
    for x, ls in zip(pop, rec_s):
        design_reliability(x, params, limit_state=ls)
    calls_sep = [c for ls in rec_s for c in ls.recorded]
    one_row = [(pop[:1], np.zeros((1, rec_b.dim)))]
    p1 = peak_search_alone(one_row, params, max(args.repeat, 20))
    peak_b = peak_search_alone(rec_b.recorded, params, args.repeat)
    peak_s = peak_search_alone(calls_sep, params, args.repeat)
    floor_b = without_peak_search(rec_b.recorded, params, args.repeat)
    # separate calls keep everything but their peak searches' per-row cost; the batched
    # run keeps its model calls' floor and a 1-row peak search per call
    per_row_b = peak_b - p1 * len(rec_b.recorded)  # the peak searches' per-row cost [s]
    per_row_s = peak_s - p1 * len(calls_sep)
    t_sep_free = t_sep - per_row_s
    t_batch_free = floor_b + p1 * len(rec_b.recorded)
    engine_b = t_batch - m_batch
    print(f"{'  ceiling: peak search free per row':52s} {t_sep_free / (t_batch_free + engine_b):>13.1f}x   "
          f"separate {t_sep_free:.3f} s, batched {t_batch_free + engine_b:.3f} s: the batched model without its "
          f"peak search {floor_b * 1e3:.1f} ms ({floor_b / runs_b * 1e6:.1f} us/run: assembly, eigen-decomposition, "
          f"modal fit) + {len(rec_b.recorded)} x {p1 * 1e3:.2f} ms (a 1-row peak search) + the engine "
          f"{engine_b * 1e3:.1f} ms; the peak searches took {peak_b * 1e3:.1f} ms batched, {peak_s * 1e3:.1f} ms separate")
    print(f"{'  ceiling: the same with the batched engine free':52s} {t_sep_free / t_batch_free:>13.1f}x")
    # the fraction lam of the peak searches' per-row cost at which the ratio is 10 (engine free)
    denom = 10 * per_row_b - per_row_s
    lam = (t_sep_free - 10 * t_batch_free) / denom if denom > 0 else 1.0
    if lam <= 0:
        need = "is out of reach even with both free"
    elif lam >= 1:
        need = "is within reach of a cheaper batched engine alone"
    else:
        need = (f"needs the batched engine free AND the peak search {1 / lam:.1f}x cheaper per row "
                f"({per_row_b / runs_b * 1e6:.0f} -> {lam * per_row_b / runs_b * 1e6:.1f} us/run)")
    print(f"{'  so 10x (the retired target)':52s} {'':>14s}   {need}")

    # 4. the batched engine against the generator engine it replaced
    engines_side_by_side(pop, params, max(args.repeat, 15))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
