"""``flexrbo simulate``: the manoeuvre over parameter samples, CSV time series and plots
(tip deflection envelope, Fig. 7a; FRF envelope, Fig. 7b), in-process."""

from __future__ import annotations

import argparse
import contextlib
import os

from flexrbo_ros.options import SEED_MAX

from .options import add_option, integer
from .common import (CLIError, add_design_argument, add_model_arguments,
                     design_from_args, model_parameters, print_json, write_atomic)

MAX_SAMPLES = 100000
#: most time steps of a history, and most values (samples x times) of one history array
MAX_STEPS = 1_000_000
MAX_VALUES = 3_000_000  # the linear path's (samples, times, modes) temporaries stay near 1.5 GB
#: the plots ``simulate`` writes (removed with --no-plots, so none of an earlier run stays)
PLOTS = ("tip_deflection.png", "frf.png")
FRF_MAX_OMEGA = 4000.0  #: [rad/s] upper end of the FRF grid (covers omega_1 and omega_2)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_design_argument(p)
    p.add_argument("--samples", type=integer(0, MAX_SAMPLES), default=0, metavar="N",
                   help="random parameter samples (LHS) simulated beside the mean inputs, whose envelope the "
                   "outputs show (default 0: the mean inputs only)")
    p.add_argument("--seed", type=integer(0, SEED_MAX), default=0, help="seed of the LHS samples")
    from flexrbo_ros.optimisation.settings import EVALUATION_OPTIONS as E

    add_option(p, E["fidelity"], default="nonlinear")
    add_option(p, E["uncertainty"])
    p.add_argument("--dt", type=float, default=2.5e-4, help="output (and integration) time step [s], shortened so that whole steps fill the window")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for simulation.csv, frf.csv and the plots")
    p.add_argument("--no-plots", action="store_true", help="write the CSV files only")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    add_model_arguments(p)


def _histories(x, params, u, fidelity, dt, uncertainty):
    import numpy as np

    from flexrbo_ros.model import manoeuvre as mv
    from flexrbo_ros.model.dynamics import build_system, hub_torque, linear_response
    from flexrbo_ros.model.nonlinear_response import integrate

    system = build_system(x, params, u, uncertainty)
    t_end = mv.window(params.manoeuvre)[1]
    if fidelity == "nonlinear":
        r = integrate(system, dt=dt, t_end=t_end)
        return system, r.t, {"phi": r.phi, "phi_dot": r.phid, "tau": r.tau, "u_tip": r.u}, r
    t = np.linspace(0.0, t_end, int(np.ceil(t_end / dt)) + 1)
    response = linear_response(system)
    r = response.evaluate(t, hub=True)
    # the applied torque, or for a prescribed hub the one its motion takes
    tau = hub_torque(system, response, t)
    return system, t, {"phi": r["phi"], "phi_dot": r["phid"], "tau": tau, "u_tip": r["u"]}, response


def _csv(header, columns) -> str:
    import io

    import numpy as np

    buf = io.StringIO()
    np.savetxt(buf, np.column_stack(columns), delimiter=",", header=",".join(header), comments="", fmt="%.9e")
    return buf.getvalue()


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from flexrbo_ros.model import manoeuvre as mv
    from flexrbo_ros.model.dynamics import window_peak
    from flexrbo_ros.model.uncertainty import UncertaintyModel, standard_normal_samples

    if not (np.isfinite(args.dt) and 0 < args.dt <= 0.01):
        raise CLIError(f"--dt must be in (0, 0.01] s, got {args.dt}")
    params = model_parameters(args)
    x = design_from_args(args)
    steps = int(np.ceil(mv.window(params.manoeuvre)[1] / args.dt))
    if steps > MAX_STEPS or (args.samples + 1) * (steps + 1) > MAX_VALUES:
        raise CLIError(f"--dt {args.dt:g} s gives {steps} time steps for {args.samples} sample(s): at most "
                       f"{MAX_STEPS} steps and {MAX_VALUES:.0e} values per history; use a larger --dt or fewer --samples")
    os.makedirs(args.out, exist_ok=True)  # before the computation: a bad --out fails at once
    dim = UncertaintyModel(params, args.uncertainty).dim
    u = np.zeros((1, dim))
    if args.samples > 0:
        u = np.vstack([u, standard_normal_samples(args.samples, dim, args.seed)])
    X = np.repeat(x, len(u), axis=0)
    system, t, h, response = _histories(X, params, u, args.fidelity, args.dt, args.uncertainty)
    # mean-input history first, then the envelope (min, max) of u_tip over the samples
    uu = h["u_tip"]
    header = ["t", "phi", "phi_dot", "tau", "u_tip", "u_tip_min", "u_tip_max"]
    cols = [t, h["phi"][0], h["phi_dot"][0], h["tau"][0], uu[0], uu[1:].min(0) if len(u) > 1 else uu[0],
            uu[1:].max(0) if len(u) > 1 else uu[0]]
    files = [os.path.join(args.out, "simulation.csv"), os.path.join(args.out, "frf.csv")]
    write_atomic(files[0], _csv(header, cols))
    w, mag, hub = _write_frf(files[1], system, params, len(u))
    t0, t1 = mv.window(params.manoeuvre)
    delta = window_peak(response, params)  # the delta R_f is about (D8), not the sampled history's maximum
    if not args.no_plots:
        files += _plots(args.out, t, uu, w, mag, hub, (t0, t1), params.limits.vibration, delta)
    else:  # no plots of an earlier run beside these results
        for name in PLOTS:
            with contextlib.suppress(FileNotFoundError):
                os.remove(os.path.join(args.out, name))
    summary = {
        "design": x[0], "fidelity": args.fidelity, "samples": int(args.samples), "seed": args.seed,
        "delta_mean_inputs": delta[0], "delta_min": delta[1:].min() if len(u) > 1 else delta[0],
        "delta_max": delta[1:].max() if len(u) > 1 else delta[0],
        "reliability_of_samples": float(np.mean(delta[1:] <= params.limits.vibration)) if len(u) > 1 else None,
        "files": files,
    }
    if args.json:
        print_json(summary)
    else:
        print(f"delta at the mean inputs: {summary['delta_mean_inputs']:.6g} m "
              f"(limit {params.limits.vibration:g} m); wrote {', '.join(files)}")
    return 0


def _write_frf(path: str, system, params, n_rows: int):
    """frf.csv: the receptances (Eq. 12) at the mean inputs and their envelope over the
    samples; returns the grid [rad/s] and the tip and hub magnitudes."""
    import numpy as np

    from flexrbo_ros.model.modal import frf

    w = np.linspace(1.0, FRF_MAX_OMEGA, 4000)
    H = frf(system.matrices, w, params.damping)
    mag, hub = np.abs(H["tip"]), np.abs(H["hub"])
    cols, header = [w], ["omega"]
    for name, m in (("tip_receptance", mag), ("hub_receptance", hub)):
        header += [name, name + "_min", name + "_max"]
        cols += [m[0], m[1:].min(0) if n_rows > 1 else m[0], m[1:].max(0) if n_rows > 1 else m[0]]
    write_atomic(path, _csv(header, cols))
    return w, mag, hub


def _plots(out, t, uu, w, mag, hub, window, delta_u, delta) -> list[str]:
    """tip_deflection.png (the limit +-delta_u and the measured delta = max |u_tip| over
    the window, D8) and frf.png (Eq. 12); the first row of ``uu``, ``mag``, ``hub`` is the
    mean-input system, the others the samples."""
    import numpy as np

    from flexrbo_ros.plotting import mark_delta, mark_vibration_limit, mark_window, pyplot, save_png

    plt = pyplot()
    n = len(uu) - 1
    fig, ax = plt.subplots(figsize=(7.5, 4.3))
    mark_window(ax, window, t[-1])
    if n:
        share = np.mean(delta[1:] <= delta_u)
        ax.fill_between(t, uu[1:].min(0) * 1e3, uu[1:].max(0) * 1e3, color="tab:blue", alpha=0.3,
                        label=f"envelope of {n} samples: $\\delta$ {1e3 * delta[1:].min():.3g}..{1e3 * delta[1:].max():.3g} mm, "
                        f"{share:.0%} within the limit")
    ax.plot(t, uu[0] * 1e3, color="k", lw=1, label="mean inputs")
    mark_vibration_limit(ax, delta_u)
    mark_delta(ax, t, uu[0], window, label="$\\delta$ at the mean inputs", delta=delta[0])
    ax.set(xlabel="time t [s]", ylabel="tip deflection $u_{tip}$ [mm]",
           title="Tip deflection during the manoeuvre against the limit (cf. paper Fig. 7a)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    files = [os.path.join(out, name) for name in PLOTS]
    save_png(fig, files[0])
    fig, axes = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True)
    for ax, m, label, unit in ((axes[0], mag, "$|H_{tip}|$, torque to tip deflection", "m/(N m)"),
                               (axes[1], hub, "$|H_{hub}|$, torque to hub angle", "rad/(N m)")):
        if n:
            ax.fill_between(w, m[1:].min(0), m[1:].max(0), color="tab:orange", alpha=0.3, label=f"envelope of {n} samples")
        ax.semilogy(w, m[0], color="k", lw=1, label="mean inputs")
        ax.set_ylabel(f"{label} [{unit}]", fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    axes[0].set_title("Frequency response functions (Eq. 12; cf. paper Fig. 7b)")
    axes[1].set_xlabel("angular frequency $\\omega$ [rad/s]")
    save_png(fig, files[1])
    return files
