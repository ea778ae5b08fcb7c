"""Model speed (issues 3 and 18), measured side by side in one run.

1. Batched delta against a per-sample solve_ivp loop, for the linear (exact modal) and
   nonlinear (implicit midpoint) paths: the batched wall time of the target sample
   count, the per-sample time of a straightforward ``scipy.integrate.solve_ivp`` loop on
   the same samples (Radau, the tolerance below, delta = max |u_tip| on a 0.1 ms grid),
   the speed-up ratio per sample, and the largest relative difference of delta.
   Targets: 15,000 linear samples < 1 s, 100 nonlinear samples < 10 s; speed-up >= 100x
   (linear) and >= 10x (nonlinear), delta equal to 1 %.
2. Cost per run at 10, 45, 300 and 15,000 rows of one design mix (random designs inside
   Table 6's bounds, u ~ N(0, I)): the peak search alone (``peak_abs_tip`` on responses
   built beforehand, one thread) and the whole linear model (``tip_vibration``), and the
   ratio small/large. Target (issue 18): the peak search's cost per run at 10 and 45 rows
   within 1.5x of its cost per run at 15,000 rows. Sizes are timed in interleaved rounds
   (so that a change of machine load hits all of them); each figure is the best round,
   and the ratio's spread over the rounds is printed too.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from _timing import best_of, design_mix, keep_freed_memory  # bench/ is on sys.path when run as a script
from flexrbo_ros.model import manoeuvre as mv
from flexrbo_ros.model.dynamics import build_system, linear_response, tip_vibration
from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.model.uncertainty import UncertaintyModel, standard_normal_samples

DESIGN = np.array([[2e-5, 0.0025, 0.029]])
RTOL, ATOL = 1e-6, 1e-9  # delta ~ 1e-3 m: atol is 1e-6 of it
LOOP_SAMPLES = 1  # solve_ivp (Radau) needs tens of seconds per sample: the stiff FE modes
SIZES = (10, 45, 300, 15000)  #: rows per call of the per-run costs (part 2)
SMALL_RATIO = 1.5  #: target: per-run cost at 10 and 45 rows / at 15,000 rows (issue 18)
ROUNDS = 5


def solve_ivp_loop(params, u, nonlinear):
    """delta of each sample by solve_ivp, one sample at a time (the baseline)."""
    system = build_system(np.repeat(DESIGN, len(u), axis=0), params, u)
    man = params.manoeuvre
    t0, t1 = mv.window(man)
    t_eval = np.linspace(0.0, t1, int(round(t1 / 1e-4)) + 1)
    ti = system.matrices.mesh.tip_index
    segments = mv.segments(man)

    def unit_torque(t):
        for seg in segments:
            if seg.t0 <= t < seg.t1:
                return float(seg.value(np.array([t]))[0])
        return 0.0

    out = np.empty(len(u))
    for s in range(len(u)):
        M0, K, Mpp = system.matrices.M[s], system.matrices.K[s], system.matrices.M_elastic[s]
        scale = system.torque_scale[s]
        d = M0.shape[0]
        Minv = np.linalg.inv(M0)

        def rhs(t, y):
            q, v = y[:d], y[d:]
            f = -K @ q
            f[0] += scale * unit_torque(t)
            if not nonlinear:
                return np.concatenate([v, Minv @ f])
            psi, psid = q[1:], v[1:]
            Mpsi = Mpp @ psi
            M = M0.copy()
            M[0, 0] += psi @ Mpsi
            f[0] -= 2 * v[0] * (psid @ Mpsi)
            f[1:] += v[0] ** 2 * Mpsi
            return np.concatenate([v, np.linalg.solve(M, f)])

        jac = np.block([[np.zeros((d, d)), np.eye(d)], [-Minv @ K, np.zeros((d, d))]])
        sol = solve_ivp(rhs, (0.0, t1), np.zeros(2 * d), method="Radau", jac=jac, rtol=RTOL, atol=ATOL, t_eval=t_eval)
        sel = t_eval >= t0
        out[s] = np.max(np.abs(sol.y[ti, sel]))
    return out


def main() -> int:
    from flexrbo_ros.model import parallel

    print(keep_freed_memory())

    params = ManipulatorParameters()
    ok = True
    print(f"model threads: {parallel.default_threads()} for the batched calls (FLEXRBO_THREADS to change); "
          "the solve_ivp loop runs in one")
    for fidelity, n, target_s, target_ratio in (("linear", 15000, 1.0, 100.0), ("nonlinear", 100, 10.0, 10.0)):
        u = standard_normal_samples(n, UncertaintyModel(params).dim, seed=1)
        t_batch, delta = best_of(lambda: tip_vibration(DESIGN, params, u, fidelity=fidelity), 3 if fidelity == "linear" else 1)
        t_loop, delta_loop = best_of(lambda: solve_ivp_loop(params, u[:LOOP_SAMPLES], fidelity == "nonlinear"), 1)
        per_batch = t_batch / n
        per_loop = t_loop / LOOP_SAMPLES
        ratio = per_loop / per_batch
        diff = np.max(np.abs(delta[:LOOP_SAMPLES] / delta_loop - 1))
        good = t_batch < target_s and ratio >= target_ratio and diff < 0.01
        ok &= good
        print(f"{fidelity:9s} batched {n:6d} samples: {t_batch:7.3f} s (target < {target_s:g} s) | "
              f"solve_ivp loop: {per_loop * 1e3:8.1f} ms/sample over {LOOP_SAMPLES} | "
              f"speed-up {ratio:8.0f}x (target >= {target_ratio:g}x) | max |delta diff| {diff:.2e} | "
              f"{'OK' if good else 'MISSED'}")
    return 0 if ok & per_run_costs(params) else 1


def per_run_costs(params) -> bool:
    """Part 2: per-run cost of the peak search and of the linear model at SIZES; True if
    the peak search meets the small/large target."""
    X, U = design_mix(SIZES[-1], params)
    t0, t1 = mv.window(params.manoeuvre)
    responses = {n: linear_response(build_system(X[:n], params, U[:n])) for n in SIZES}
    calls = {"peak search": lambda n: responses[n].peak_abs_tip(t0, t1),
             "linear model": lambda n: tip_vibration(X[:n], params, U[:n])}
    rounds = {name: [] for name in calls}
    for _ in range(ROUNDS):
        for name, f in calls.items():
            rounds[name].append({n: best_of(lambda: f(n), max(1, 3000 // n))[0] / n for n in SIZES})
    ok = True
    for name in calls:
        best = {n: min(r[n] for r in rounds[name]) for n in SIZES}
        cells = " | ".join(f"{n:5d} rows {best[n] * 1e6:6.1f} us" for n in SIZES)
        ratios = []
        for n in SIZES[:2]:
            spread = [r[n] / r[SIZES[-1]] for r in rounds[name]]
            ratios.append(f"{n}/{SIZES[-1]}: {best[n] / best[SIZES[-1]]:.2f} (rounds {min(spread):.2f}-{max(spread):.2f})")
        line = f"{name:12s} per run: {cells} | small/large {', '.join(ratios)}"
        if name == "peak search":
            good = all(best[n] / best[SIZES[-1]] <= SMALL_RATIO for n in SIZES[:2])
            ok &= good
            line += f" (target <= {SMALL_RATIO:g}) {'OK' if good else 'MISSED'}"
        print(line)
    return ok


if __name__ == "__main__":
    raise SystemExit(main())
