"""Figs. 6-7 of the paper: convergence of the Monte Carlo simulation with the number of
samples (Eq. 29 on the FRF), and the envelopes of the tip deflection and of the FRF over
n_s = 100 samples of the stochastic FE model (KL fields, D10), against the limit delta_u."""

from __future__ import annotations

import numpy as np

from flexrbo_ros.plotting import mark_delta, mark_paper_count, mark_vibration_limit, mark_window, pyplot

from . import paper_values as paper
from .document import Context, Heading, Text

#: the largest n_s of the convergence study (FRFs only: cheap at both scales)
MAX_SAMPLES = 400
#: "converged": the median RMS stays within this fraction of its value at MAX_SAMPLES
TOLERANCE = 0.10
#: the frequency grid of Figs. 6-7 [rad/s]
OMEGA_GRID = np.linspace(5.0, 900.0, 900)


def rms_by_samples(dB: np.ndarray, dB0: np.ndarray, ns: np.ndarray) -> np.ndarray:
    """Eq. 29 per frequency on the amplitude in dB over the first n samples, for each n
    of ``ns``: (len(ns), frequencies)."""
    return np.array([np.sqrt(np.mean((dB[:n] - dB0) ** 2, axis=0)) for n in ns])


def converged_from(ns: np.ndarray, med: np.ndarray, tol: float = TOLERANCE) -> int:
    """The least n_s from which the median stays within ``tol`` of its last value."""
    ref = med[-1]
    return next((int(n) for n in ns if np.all(np.abs(med[ns >= n] - ref) <= tol * ref)), int(ns[-1]))


def _plot_convergence(ctx: Context, ns, rms, conv):
    lo, hi, med = rms.min(axis=1), rms.max(axis=1), np.median(rms, axis=1)
    plt = pyplot()
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10.5, 3.9))
    ax0.plot(ns, hi, "^-", ms=3, color="C3", label="maximum over the frequency grid")
    ax0.plot(ns, med, "o-", ms=3, color="C0", label="median over the frequency grid")
    ax0.plot(ns, lo, "v-", ms=3, color="C2", label="minimum over the frequency grid")
    ax0.set_xscale("log")
    ax0.set_yscale("log")
    ax0.set_ylabel("RMS of the FRF amplitude (Eq. 29) [dB]")
    ax0.set_title("(a) Lower and upper limits of the RMS, as in the paper", fontsize=10)
    ax1.axhspan(1 - TOLERANCE, 1 + TOLERANCE, color="C0", alpha=0.12,
                label=f"within {TOLERANCE:.0%} of the value at $n_s$ = {ns[-1]}")
    ax1.plot(ns, med / med[-1], "o-", ms=3, color="C0", label="median RMS")
    ax1.axvline(conv, color="C0", lw=1.2, label=f"this model: converged for $n_s \\geq$ {conv}")
    ax1.set_xscale("log")
    ax1.set_ylabel(f"median RMS / median RMS at $n_s$ = {ns[-1]} [-]")
    ax1.set_title("(b) The median, relative to its last value", fontsize=10)
    mark_paper_count((ax0, ax1), paper.MCS_CONVERGED_SAMPLES, "$n_s$", "number of samples $n_s$")
    fig.tight_layout()
    return ctx.figure(fig, "fig6_mcs_convergence.png", "Fig. 6: RMS of the FRF amplitude (Eq. 29, in dB) against "
                      "the number of samples: its limits over the frequency grid (a) and the median relative to its "
                      "last value with the convergence criterion (b).")


def convergence(ctx: Context, x, um, nominal) -> list:
    from flexrbo_ros.model.dynamics import build_system
    from flexrbo_ros.model.modal import frf
    from flexrbo_ros.model.uncertainty import standard_normal_samples

    p = ctx.params
    u = standard_normal_samples(MAX_SAMPLES, um.dim, seed=0)
    H0 = np.abs(frf(nominal.matrices, OMEGA_GRID)["tip"][0])
    H = np.abs(frf(build_system(np.repeat(x, MAX_SAMPLES, 0), p, u, "field").matrices, OMEGA_GRID)["tip"])
    ns = np.unique(np.concatenate([np.round(np.geomspace(5, MAX_SAMPLES, 18)).astype(int),
                                   [paper.MCS_CONVERGED_SAMPLES, paper.MCS_SAMPLES]]))
    rms = rms_by_samples(20 * np.log10(H), 20 * np.log10(H0), ns)
    med = np.median(rms, axis=1)
    conv = converged_from(ns, med)
    off = abs(med[ns == paper.MCS_SAMPLES][0] / med[-1] - 1)
    ctx.differs("MCS convergence (Fig. 6)", f"n_s >= {paper.MCS_CONVERGED_SAMPLES}",
                f"n_s >= {conv} ({TOLERANCE:.0%} criterion on the median RMS in dB)",
                "Eq. 29 on the undamped FRF needs a robust measure (dB); the paper's exact criterion is not stated.")
    return [Heading("Fig. 6: convergence of the Monte Carlo simulation"),
            Text(f"Stochastic FE (KL fields of E and rho per element, l_cor = {p.uncertainty.correlation_length:g} m = "
                 f"the element length, n_KL = {p.uncertainty.n_kl}, plus m_p; D10), Latin-hypercube samples, nominal "
                 "design. Eq. 29 per frequency, on the amplitude in dB (the undamped FRF is unbounded at the "
                 "resonances, so the linear amplitude's RMS would be dominated by the grid points nearest them)."),
            _plot_convergence(ctx, ns, rms, conv),
            Text(f"The median RMS stays within {TOLERANCE:.0%} of its {ns[-1]}-sample value from n_s = {conv} on (at "
                 f"n_s = {paper.MCS_SAMPLES} it is {off:.1%} off); the paper reports convergence for n_s >= "
                 f"{paper.MCS_CONVERGED_SAMPLES} and uses n_s = {paper.MCS_SAMPLES}. The RMS converges to the spread "
                 "of the amplitude, not to zero.")]


def _plot_envelopes(ctx: Context, t, uu, u_nom, H100, H0, window, delta, delta_nom):
    delta_u = ctx.params.limits.vibration
    n = len(uu)
    plt = pyplot()
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    mark_window(axs[0], window, t[-1])
    axs[0].fill_between(t, 1e3 * uu.min(0), 1e3 * uu.max(0), alpha=0.3,
                        label=f"envelope of {n} samples: $\\delta$ {1e3 * delta.min():.3g}..{1e3 * delta.max():.3g} mm, "
                        f"{np.mean(delta <= delta_u):.0%} within the limit")
    axs[0].plot(t, 1e3 * u_nom, lw=0.8, color="k", label="nominal inputs")
    mark_vibration_limit(axs[0], delta_u)
    mark_delta(axs[0], t, u_nom, window, label=r"$\delta$ at the nominal inputs", delta=delta_nom)
    axs[0].set_xlabel("time t [s]")
    axs[0].set_ylabel(r"tip deflection $u_{tip}$ [mm]")
    axs[0].set_title("(a) Tip deflection against the limit", fontsize=10)
    axs[1].fill_between(OMEGA_GRID, H100.min(0), H100.max(0), alpha=0.3, label=f"envelope of {n} samples")
    axs[1].semilogy(OMEGA_GRID, H0, lw=0.8, color="k", label="nominal inputs")
    axs[1].set_xlabel(r"angular frequency $\omega$ [rad/s]")
    axs[1].set_ylabel(r"$|H_{tip}(\omega)|$, torque to tip deflection [m/(N m)]", fontsize=9)
    axs[1].set_title("(b) Frequency response function (Eq. 12)", fontsize=10)
    for a in axs:
        a.grid(alpha=0.3)
        a.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    fig.tight_layout()
    return ctx.figure(fig, "fig7_envelopes.png", f"Fig. 7: envelopes over {n} samples of the tip deflection, with "
                      "the limit delta_u and the measured delta (a), and of the FRF (b).")


def envelopes(ctx: Context, x, um, nominal) -> list:
    """Fig. 7 over the paper's n_s = 100 samples: a Latin hypercube of its own (the first
    100 points of Fig. 6's larger hypercube are not one)."""
    from flexrbo_ros.model import manoeuvre as mv
    from flexrbo_ros.model.dynamics import build_system, linear_response, window_peak
    from flexrbo_ros.model.modal import frf
    from flexrbo_ros.model.uncertainty import standard_normal_samples

    p, n_s = ctx.params, paper.MCS_SAMPLES
    window = mv.window(p.manoeuvre)
    t = np.linspace(0.0, window[1], 1501)
    sys100 = build_system(np.repeat(x, n_s, 0), p, standard_normal_samples(n_s, um.dim, seed=0), "field")
    H100 = np.abs(frf(sys100.matrices, OMEGA_GRID)["tip"])
    H0 = np.abs(frf(nominal.matrices, OMEGA_GRID)["tip"][0])
    r100, r_nom = linear_response(sys100), linear_response(nominal)
    uu, u_nom = r100.evaluate(t)["u"], r_nom.evaluate(t)["u"][0]
    delta = window_peak(r100, p)  # the delta R_f is about (D8), not the plotted grid's maximum
    delta_nom = window_peak(r_nom, p)[0]
    return [Heading("Fig. 7: dynamic response with uncertainties (envelopes)"),
            _plot_envelopes(ctx, t, uu, u_nom, H100, H0, window, delta, delta_nom),
            Text(f"Over {n_s} samples delta ranges {1e3 * delta.min():.3f}..{1e3 * delta.max():.3f} mm (nominal "
                 f"{1e3 * delta_nom:.3f} mm) against the limit delta_u = {1e3 * p.limits.vibration:g} mm: "
                 "small input dispersions move the vibration amplitude noticeably, and the resonances spread, as the "
                 "paper observes.")]


def section(ctx: Context) -> list:
    from flexrbo_ros.model.dynamics import build_system
    from flexrbo_ros.model.uncertainty import UncertaintyModel

    x = ctx.params.design.to_array()[None]
    um = UncertaintyModel(ctx.params, "field")
    nominal = build_system(x, ctx.params)
    return convergence(ctx, x, um, nominal) + envelopes(ctx, x, um, nominal)
