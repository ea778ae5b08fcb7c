"""``flexrbo paper --out DIR``: the paper's numerical results from this project's model.

Writes ``DIR/report.md`` with its figures (``DIR/fig*.png``) and the optimisation runs
(``DIR/runs/<problem>[/R<bound>]/``: result.json, solutions.csv, history.csv, plots and
a checkpoint, so an interrupted report resumes where it stopped; a run of another
scale, with other parameters or computed by other library code (``code.sha256`` beside
it) starts afresh). Sections follow the
paper: Fig. 4 (frequency convergence, manoeuvre and tip response, FRF), Fig. 5 (KL
eigenpairs), Fig. 6 (MCS convergence), Fig. 7 (envelopes), Table 2 (FORM vs MCS), Fig. 8
(reliability and objectives over (h, b)), Figs. 9-10 and Table 4 (the optimisations).
Each section puts the paper's numbers next to this model's and says where and why they
differ. ``--quick`` runs everything at a reduced scale (minutes instead of a quarter of
an hour); ``--sections`` picks some.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

from flexrbo_ros.atomic import atomic_write_text
from flexrbo_ros.cli.common import CLIError, add_model_arguments, model_parameters
from flexrbo_ros.cli.options import integer
from flexrbo_ros.optimisation.settings import MAX_SAMPLES
from flexrbo_ros.options import SEED_MAX

SECTIONS = ("model", "kl", "mcs", "table2", "fig8", "optimisation")

# ---- the paper's numbers (typed from the text) ---------------------------------------
PAPER_OMEGA = (69.06, 599.41)  # rad/s, Sect. 4.1
PAPER_TABLE4 = {  # (problem, R(l)) -> (design, objective value)
    ("I-a", 0.0): ((5.4130e-6, 0.0011, 0.0300), 0.1107),
    ("I-a", 0.33): ((2.8435e-5, 0.0023, 0.0280), 0.1180),
    ("I-a", 0.66): ((2.2932e-5, 0.0027, 0.0284), 0.1209),
    ("I-b", 0.0): ((5.1172e-6, 0.0011, 0.0295), 0.2903),
    ("I-b", 0.33): ((5.5506e-6, 0.0018, 0.0301), 0.3578),
    ("I-b", 0.66): ((5.4070e-6, 0.0023, 0.0299), 0.3945),
    ("I-c", 0.0): ((7.9813e-6, 0.0017, 0.0259), 4.4654),
    ("I-c", 0.33): ((4.2563e-5, 0.0030, 0.0259), 5.4665),
    ("I-c", 0.66): ((3.6548e-5, 0.0028, 0.0280), 5.8974),
}
TYPE1_BOUNDS = (0.0, 0.33, 0.66)
TYPE3_BOUNDS = (0.0, 0.33, 0.66, 1.0)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, metavar="DIR", help="folder of report.md, its figures and runs")
    parser.add_argument("--quick", action="store_true",
                        help="reduced scale: population 20, 20 generations, 3000 MCS samples, coarser grids")
    parser.add_argument("--population", type=integer(4, 100_000), default=None, help="optimiser population (default 45; quick 20)")
    parser.add_argument("--generations", type=integer(1, 1_000_000), default=None, help="optimiser generations (default 100; quick 20)")
    parser.add_argument("--mcs-samples", type=integer(2, MAX_SAMPLES), default=None,
                        help="Latin-hypercube samples per design for Table 2 (default 15000 as the paper; quick 3000)")
    parser.add_argument("--seed", type=integer(0, SEED_MAX), default=1, help="optimiser seed (default 1)")
    parser.add_argument("--sections", default=",".join(SECTIONS),
                        help=f"comma-separated subset of {','.join(SECTIONS)} (default all)")
    add_model_arguments(parser)


@dataclass
class Context:
    out: Path
    params: object
    quick: bool
    population: int
    generations: int
    mcs_samples: int
    seed: int
    differences: list
    omitted: list

    def fig(self, name: str) -> Path:
        return self.out / name


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> str:
    from flexrbo_ros.atomic import atomic_write_bytes
    from flexrbo_ros.optimisation.output import _png

    atomic_write_bytes(path, _png(fig))
    _plt().close(fig)
    return f"![{path.stem}]({path.name})"


def _table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _note(*lines: str) -> None:
    print("flexrbo paper: " + " ".join(lines), file=sys.stderr, flush=True)


# ---- Fig. 4 ----------------------------------------------------------------------------

def section_model(ctx: Context) -> str:
    import numpy as np

    from flexrbo_ros.model import manoeuvre as mv
    from flexrbo_ros.model import objectives as obj
    from flexrbo_ros.model.dynamics import build_system, linear_response
    from flexrbo_ros.model.modal import frf
    from flexrbo_ros.model.nonlinear_response import integrate

    plt = _plt()
    p = ctx.params
    x = p.design.to_array()[None]
    md = ["## Fig. 4: the nominal manipulator (Table 5)", "",
          f"Nominal design x_d = [I_m1, h, b] = {x[0].tolist()} (Table 5, h = 3 mm by b = 20 mm as the text says), "
          f"manoeuvre: {p.manoeuvre.profile} slew of {p.manoeuvre.angle:g} rad in {p.manoeuvre.duration:g} s, "
          f"then {p.manoeuvre.rest_time:g} s at rest (D7, the paper's torque of Fig. 4b is lost).", ""]
    # (a) convergence of omega_1 with the number of elements
    ns = list(range(1, 11))
    w_free, w_clamp = [], []
    for n in ns:
        q = replace(p, link=replace(p.link, n_elements=n))
        w_free.append(obj.natural_frequencies(x, q, n=2, hub="free")[0])
        w_clamp.append(obj.natural_frequencies(x, q, n=2, hub="clamped")[0])
    w_free, w_clamp = np.array(w_free), np.array(w_clamp)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(ns, w_free[:, 0], "o-", label="free hub (D4, default)")
    ax.plot(ns, w_clamp[:, 0], "s--", label="clamped hub")
    ax.axhline(PAPER_OMEGA[0], color="k", lw=0.8, ls=":", label="paper 69.06 rad/s")
    ax.set_xlabel("number of elements $n_{1j}$")
    ax.set_ylabel(r"$\omega_1$ [rad/s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    md += ["### (a) First natural frequency against the number of elements", "", _save(fig, ctx.fig("fig4a_frequency_convergence.png")), ""]
    md.append(_table(["elements", "omega_1 free [rad/s]", "omega_2 free [rad/s]", "omega_1 clamped [rad/s]"],
                     [(n, f"{a[0]:.3f}", f"{a[1]:.2f}", f"{c[0]:.3f}") for n, a, c in zip(ns, w_free, w_clamp)]))
    k4 = ns.index(p.link.n_elements) if p.link.n_elements in ns else 3
    rel = abs(w_free[k4, 0] - w_free[-1, 0]) / w_free[-1, 0]
    rel1 = abs(w_free[0, 0] - w_free[-1, 0]) / w_free[-1, 0]
    md += ["", f"With {ns[k4]} elements omega_1 is within {rel:.1e} of the 10-element value (the paper: converged "
           f"for n >= 4). At this design, whose hub (0.1 kg m^2) is heavy, even {ns[0]} element is within {rel1:.1e}; "
           f"designs inside Table 6's bounds converge more slowly (docs/model.md). omega_1 = {w_free[k4, 0]:.2f} rad/s "
           f"and omega_2 = {w_free[k4, 1]:.2f} rad/s here against the paper's {PAPER_OMEGA[0]} and {PAPER_OMEGA[1]} "
           f"rad/s.", ""]
    ctx.differences.append((
        "omega_1, omega_2 of the nominal design (Sect. 4.1)",
        f"{PAPER_OMEGA[0]} / {PAPER_OMEGA[1]} rad/s", f"{w_free[k4, 0]:.2f} / {w_free[k4, 1]:.2f} rad/s (clamped hub: {w_clamp[k4, 0]:.2f})",
        f"Not explained. The FE values are those of the exact frequency equation of this hub + beam + tip mass to "
        f"within 0.06 % (docs/model.md), and the element matrices come from Eq. 3 (the printed Eq. 4 lost factors, "
        f"D5). The paper's ratio omega_2 / omega_1 = {PAPER_OMEGA[1] / PAPER_OMEGA[0]:.2f} is near the clamped hub's "
        f"({w_clamp[k4, 1] / w_clamp[k4, 0]:.2f}), not the free hub's ({w_free[k4, 1] / w_free[k4, 0]:.2f}), but no hub "
        f"condition, hub inertia or section formula gives both printed values."))
    # (b, c) torque and tip response, linear exact and nonlinear (Eq. 9)
    t0, t1 = mv.window(p.manoeuvre)
    t = np.linspace(0.0, t1, 3001)
    sysm = build_system(x, p)
    lin = linear_response(sysm).evaluate(t, hub=True)
    tau = mv.torque(p.manoeuvre, t, sysm.torque_scale)[0]
    nl = integrate(sysm)
    fig, axs = plt.subplots(3, 1, figsize=(5.5, 6.5), sharex=True)
    axs[0].plot(t, tau)
    axs[0].set_ylabel(r"$\tau_1$ [N m]")
    axs[1].plot(t, lin["phi"][0], label="linear (exact modal)")
    axs[1].plot(nl.t, nl.phi[0], "--", label="nonlinear (Eq. 9)")
    axs[1].set_ylabel(r"$\phi_1$ [rad]")
    axs[1].legend(fontsize=8)
    axs[2].plot(t, 1e3 * lin["u"][0], label="linear")
    axs[2].plot(nl.t, 1e3 * nl.u[0], "--", label="nonlinear")
    axs[2].set_ylabel(r"tip deflection $u_{tip}$ [mm]")
    axs[2].set_xlabel("t [s]")
    for a in axs:
        a.grid(alpha=0.3)
    d_lin = obj.evaluate(x, p).residual_vibration[0]
    d_nl = nl.peak_abs_tip(t0, t1)[0][0]
    md += ["### (b, c) Torque, hub angle and tip deflection", "", _save(fig, ctx.fig("fig4bc_manoeuvre_response.png")), "",
           f"delta = max |u_tip| over [{t0:g}, {t1:g}] s (D8): {1e3 * d_lin:.4f} mm linear, {1e3 * d_nl:.4f} mm nonlinear "
           f"(relative difference {abs(d_nl - d_lin) / d_lin:.1e}; the nonlinear terms scale with "
           f"phi_dot^2/omega_1^2). delta_u = {1e3 * p.limits.vibration:g} mm.", ""]
    # (d) FRF
    wg = np.linspace(1.0, 1000.0, 4000)
    H = frf(sysm.matrices, wg)
    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    ax.semilogy(wg, np.abs(H["tip"][0]))
    for w in w_free[k4]:
        ax.axvline(w, color="C1", lw=0.6, ls=":")
    ax.set_xlabel(r"$\omega$ [rad/s]")
    ax.set_ylabel(r"$|H_{tip}(\omega)|$ [m/(N m)]")
    ax.grid(alpha=0.3, which="both")
    md += ["### (d) Frequency response function (Eq. 12), torque to tip deflection", "",
           _save(fig, ctx.fig("fig4d_frf.png")), "",
           f"Undamped (the paper's default); resonances at omega_1 = {w_free[k4, 0]:.2f} and omega_2 = {w_free[k4, 1]:.2f} rad/s.", ""]
    return "\n".join(md)


# ---- Fig. 5 ----------------------------------------------------------------------------

def section_kl(ctx: Context) -> str:
    import numpy as np

    from flexrbo_ros.model.random_field import kl_expansion, nystrom_eigenpairs

    plt = _plt()
    a = 0.25
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.5))
    rows = []
    for lc in (2.5, 0.25, 0.025):
        kl = kl_expansion(a, lc, 10)
        lam_n, _, _ = nystrom_eigenpairs(a, lc, 10)
        axs[0].semilogy(range(1, 11), kl.eigenvalues, "o-", label=f"$l_{{cor}}$ = {lc:g} m")
        rows.append((f"{lc:g}", ", ".join(f"{v:.4g}" for v in kl.eigenvalues[:5]),
                     f"{np.max(np.abs(kl.eigenvalues - lam_n) / lam_n):.1e}",
                     f"{kl_expansion(a, lc, 4).variance_fraction:.3f}"))
    axs[0].set_xlabel("r")
    axs[0].set_ylabel(r"$\lambda_r$ [m]")
    axs[0].legend(fontsize=8)
    kl4 = kl_expansion(a, 0.25, 4)
    xs = np.linspace(0, a, 200)
    f = kl4.eigenfunctions(xs)
    for r in range(4):
        axs[1].plot(xs, f[:, r], label=f"$f_{r + 1}$")
    axs[1].set_xlabel("x [m]")
    axs[1].set_ylabel("$f_r(x)$")
    axs[1].legend(fontsize=8)
    for ax in axs:
        ax.grid(alpha=0.3)
    md = ["## Fig. 5: Karhunen-Loeve eigenpairs of the exponential covariance (Eqs. 14-16)", "",
          f"Domain Omega_x = (0, {a:g}) m (one element, D10).", "", _save(fig, ctx.fig("fig5_kl_eigenpairs.png")), "",
          _table(["l_cor [m]", "lambda_1..5 [m] (analytic)", "max rel. diff. to Nystrom (10 terms)", "variance captured by 4 terms"], rows), "",
          "The analytic eigenpairs are solved for the centred domain and shifted (the printed Eqs. 15-16 have sign and "
          "half-length slips, D10) and agree with a numerical (Nystrom) solution of the Fredholm equation. As in the "
          "paper, for l_cor = 0.25 m the first four terms carry most of the variance.", ""]
    ctx.differences.append(("KL eigenpairs (Fig. 5, Eqs. 15-16)", "printed transcendental equations",
                            "centred-domain equations, verified numerically",
                            "Eqs. 15-16 as printed have sign/half-length slips (D10); values from the figure cannot be read."))
    return "\n".join(md)


# ---- Figs. 6-7 -------------------------------------------------------------------------

def section_mcs(ctx: Context) -> str:
    import numpy as np

    from flexrbo_ros.model import manoeuvre as mv
    from flexrbo_ros.model.dynamics import build_system, linear_response
    from flexrbo_ros.model.modal import frf
    from flexrbo_ros.model.uncertainty import UncertaintyModel, standard_normal_samples

    plt = _plt()
    p = ctx.params
    x = p.design.to_array()[None]
    um = UncertaintyModel(p, "field")
    n_max = 400  # both scales: the criterion below is relative to the largest n_s (cheap: FRFs only)
    u = standard_normal_samples(n_max, um.dim, seed=0)
    wg = np.linspace(5.0, 900.0, 900)
    nominal = build_system(x, p)
    H0 = np.abs(frf(nominal.matrices, wg)["tip"][0])
    sysu = build_system(np.repeat(x, n_max, 0), p, u, "field")
    H = np.abs(frf(sysu.matrices, wg)["tip"])
    dB, dB0 = 20 * np.log10(H), 20 * np.log10(H0)
    ns = np.unique(np.concatenate([np.round(np.geomspace(5, n_max, 18)).astype(int), [80, 100]]))
    rms = np.array([np.sqrt(np.mean((dB[:n] - dB0) ** 2, axis=0)) for n in ns])  # Eq. 29 per frequency, in dB
    lo, hi, med = rms.min(axis=1), rms.max(axis=1), np.median(rms, axis=1)
    ref = med[-1]
    tol = 0.10  # "converged": the median RMS stays within 10 % of its value at the largest n_s
    conv = next((int(n) for n, m in zip(ns, med) if np.all(np.abs(med[ns >= n] - ref) <= tol * ref)), int(ns[-1]))
    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    ax.fill_between(ns, lo, hi, alpha=0.25, label="min..max over the frequency grid")
    ax.plot(ns, med, "o-", ms=3, label="median over the frequency grid")
    ax.axvline(80, color="k", lw=0.7, ls=":", label="paper: converged at $n_s$ = 80")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("number of samples $n_s$")
    ax.set_ylabel("RMS of the FRF amplitude [dB] (Eq. 29)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    md = ["## Fig. 6: convergence of the Monte Carlo simulation", "",
          f"Stochastic FE (KL fields of E and rho per element, l_cor = {p.uncertainty.correlation_length:g} m = the element "
          f"length, n_KL = {p.uncertainty.n_kl}, plus m_p; D10), Latin-hypercube samples, nominal design. Eq. 29 "
          "per frequency, on the amplitude in dB (the undamped FRF is unbounded at the resonances, so the linear "
          "amplitude's RMS would be dominated by the grid points nearest them).", "",
          _save(fig, ctx.fig("fig6_mcs_convergence.png")), "",
          f"The median RMS stays within {tol:.0%} of its {ns[-1]}-sample value from n_s = {conv} on (at n_s = 100 it is "
          f"{abs(med[ns == 100][0] - ref) / ref:.1%} off); the paper reports convergence for n_s >= 80 and uses n_s = 100. "
          "The RMS converges to the spread of the amplitude, not to zero.", ""]
    # Fig. 7: envelopes over the paper's n_s = 100 samples, a Latin hypercube of its own (the
    # first 100 points of Fig. 6's larger hypercube are not one)
    n_s = 100
    t0, t1 = mv.window(p.manoeuvre)
    t = np.linspace(0.0, t1, 1501)
    sys100 = build_system(np.repeat(x, n_s, 0), p, standard_normal_samples(n_s, um.dim, seed=0), "field")
    H100 = np.abs(frf(sys100.matrices, wg)["tip"])
    uu = linear_response(sys100).evaluate(t)["u"]
    u_nom = linear_response(nominal).evaluate(t)["u"][0]
    fig, axs = plt.subplots(1, 2, figsize=(10, 3.5))
    axs[0].fill_between(t, 1e3 * uu.min(0), 1e3 * uu.max(0), alpha=0.3, label=f"envelope, {n_s} samples")
    axs[0].plot(t, 1e3 * u_nom, lw=0.8, label="nominal")
    axs[0].set_xlabel("t [s]")
    axs[0].set_ylabel("tip deflection [mm]")
    axs[1].fill_between(wg, H100.min(0), H100.max(0), alpha=0.3, label="envelope")
    axs[1].semilogy(wg, H0, lw=0.8, label="nominal")
    axs[1].set_xlabel(r"$\omega$ [rad/s]")
    axs[1].set_ylabel(r"$|H_{tip}|$ [m/(N m)]")
    for a in axs:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    delta = np.abs(uu).max(axis=1)
    md += ["## Fig. 7: dynamic response with uncertainties (envelopes)", "", _save(fig, ctx.fig("fig7_envelopes.png")), "",
           f"Over {n_s} samples delta ranges {1e3 * delta.min():.3f}..{1e3 * delta.max():.3f} mm (nominal "
           f"{1e3 * np.abs(u_nom).max():.3f} mm): small input dispersions move the vibration amplitude noticeably, and "
           "the resonances spread, as the paper observes.", ""]
    ctx.differences.append(("MCS convergence (Fig. 6)", "n_s >= 80", f"n_s >= {conv} ({tol:.0%} criterion on the median RMS in dB)",
                            "Eq. 29 on the undamped FRF needs a robust measure (dB); the paper's exact criterion is not stated."))
    return "\n".join(md)


# ---- Table 2 ---------------------------------------------------------------------------

def section_table2(ctx: Context) -> str:
    """Table 2 by the reliability CLI's own implementation (flexrbo table2)."""
    from flexrbo_ros.cli import table2

    tab = table2.compute(ctx.params, samples=ctx.mcs_samples, seed=0)
    text = table2.markdown(tab).replace("# Table 2", "## Table 2", 1)
    r_mcs = [r["R_mcs"] for r in tab["rows"]]
    ctx.differences.append((
        "Table 2 reliabilities", "0.0008..0.7113 (MCS)", f"{min(r_mcs):.4f}..{max(r_mcs):.4f} (MCS)",
        "The manoeuvre and the vibration measure are not given in the paper (Fig. 4b lost); D7/D8 choose a smooth slew "
        "and the peak dynamic deflection, which is smooth in the design. The trends (R_f rising with h and b) and the "
        "FORM-MCS agreement are what carries over, not the individual values."))
    return text


# ---- Fig. 8 ----------------------------------------------------------------------------

def section_fig8(ctx: Context) -> str:
    import numpy as np

    from flexrbo_ros.model import objectives as obj
    from flexrbo_ros.model.parameters import DESIGN_LOWER, DESIGN_UPPER
    from flexrbo_ros.reliability.limit_state import design_reliability

    plt = _plt()
    p = ctx.params
    n = 7 if ctx.quick else 13
    I_m = 2e-5
    hs = np.linspace(DESIGN_LOWER[1], DESIGN_UPPER[1], n)
    bs = np.linspace(DESIGN_LOWER[2], DESIGN_UPPER[2], n)
    H, B = np.meshgrid(hs, bs, indexing="ij")
    X = np.column_stack([np.full(H.size, I_m), H.ravel(), B.ravel()])
    R = np.array([r.reliability for r in design_reliability(X, p, method="form")]).reshape(H.shape)
    o = obj.evaluate(X, p)
    panels = [("(a) $R_f$", R), ("(b) Pot [W]", o.actuator_power.reshape(H.shape)),
              ("(c) m [kg]", o.mass.reshape(H.shape)), (r"(d) $\sigma_{\omega_1}$ [rad/s]", o.sigma_omega1.reshape(H.shape))]
    fig, axs = plt.subplots(2, 2, figsize=(9, 7))
    for ax, (title, Z) in zip(axs.ravel(), panels):
        cs = ax.contourf(1e3 * H, 1e3 * B, Z, levels=14)
        fig.colorbar(cs, ax=ax)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("h [mm]")
        ax.set_ylabel("b [mm]")
    fig.tight_layout()

    def rising(Z):
        return float(np.mean(np.diff(Z, axis=0) >= -1e-12)), float(np.mean(np.diff(Z, axis=1) >= -1e-12))

    rows = [(title, f"{Z.min():.4g}..{Z.max():.4g}", "{:.0%} / {:.0%}".format(*rising(Z))) for title, Z in panels]
    md = ["## Fig. 8: reliability and objectives over the section (h, b)", "",
          f"I_m1 = {I_m:g} kg m^2, {n} x {n} grid over Table 6's bounds, FORM.", "", _save(fig, ctx.fig("fig8_design_space.png")), "",
          _table(["quantity", "range", "share of grid steps not decreasing in h / in b"], rows), "",
          "The paper: reliability rises with the cross-section, and so do power, mass and sigma_omega1 (the objectives "
          "oppose the reliability). Rows near 100 % / 100 % reproduce that trend.", ""]
    pw = o.actuator_power
    ctx.differences.append(("Actuator power scale (Fig. 8b, Table 4a)", "about 0.11-0.12 W",
                            f"{pw.min():.3g}..{pw.max():.3g} W over the grid",
                            "Power is max tau*phi_dot of the assumed slew (D7); the paper's torque history is lost, so "
                            "only the trend with the design is comparable. Power scales with angle^2/T^3 of the slew."))
    return "\n".join(md)


# ---- Figs. 9-10, Table 4 ---------------------------------------------------------------

#: the file beside a run's checkpoint naming the library code it was computed with
CODE_FILE = "code.sha256"


def library_fingerprint() -> str:
    """SHA-256 of the numerical library's source (model, reliability, optimisation): a
    report resumes only runs computed by the same code, so it never shows results of an
    older model."""
    import hashlib

    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(p for sub in ("model", "reliability", "optimisation") for p in (root / sub).glob("*.py")):
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _run(ctx: Context, name: str, bound: float | None):
    from flexrbo_ros.optimisation.checkpoint import CheckpointError
    from flexrbo_ros.optimisation.driver import OptimiserSettings, optimise
    from flexrbo_ros.optimisation.evaluation import EvaluationSettings
    from flexrbo_ros.optimisation.output import checkpoint_path, write_outputs
    from flexrbo_ros.optimisation.problems import problem_spec

    spec = problem_spec(name, bound)
    folder = ctx.out / "runs" / name / (f"R{bound:g}" if spec.reliability_constraint else "")
    folder.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    kw = dict(params=ctx.params, evaluation=EvaluationSettings(),
              settings=OptimiserSettings(population=ctx.population, generations=ctx.generations, seed=ctx.seed),
              checkpoint=checkpoint_path(folder))
    code = library_fingerprint()
    stamp = folder / CODE_FILE
    same_code = stamp.is_file() and stamp.read_text().strip() == code
    if checkpoint_path(folder).exists() and not same_code:
        _note(f"{spec.label}: the run in {folder} was computed by other library code; running it afresh")
    try:  # an interrupted report resumes its runs
        res = optimise(spec, resume=same_code, **kw)
    except CheckpointError as exc:  # another scale, other parameters, or not resumable: run it afresh
        _note(f"{spec.label}: {str(exc).removesuffix('; start the run afresh')}; running it afresh")
        res = optimise(spec, resume=False, **kw)
    write_outputs(res, folder)
    atomic_write_text(stamp, code + "\n")
    _note(f"{spec.label}: {len(res.solutions)} solution(s), {res.evaluations} designs in {time.perf_counter() - t:.1f} s")
    return res


def section_optimisation(ctx: Context) -> str:
    import numpy as np

    from flexrbo_ros.optimisation.output import plot_front, plot_fronts_by_bound
    from flexrbo_ros.optimisation.problems import MATCHING_TYPE2

    md = ["## Figs. 9-10 and Table 4: reliability-based optimisation (Table 3)", "",
          f"GA (type I) and NSGA-II (types II, III), population {ctx.population}, {ctx.generations} generations, binary "
          f"tournament, SBX crossover with probability 0.8, polynomial mutation, seed {ctx.seed}; R_f by FORM. Each run is "
          "in `runs/` with its result.json, solutions.csv, hypervolume history and plots.", ""]
    type2 = {n: _run(ctx, n, None) for n in ("II-d", "II-e", "II-f")}
    type1 = {(n, r): _run(ctx, n, r) for n in ("I-a", "I-b", "I-c") for r in TYPE1_BOUNDS}
    md.append("### Fig. 9: type I optima over the type II fronts")
    md.append("")
    for n1, n2 in MATCHING_TYPE2.items():
        path = ctx.fig(f"fig9_{n2}.png")
        plot_front(type2[n2], path, type1=[type1[(n1, r)] for r in TYPE1_BOUNDS])
        md += [f"![{n2}]({path.name})", ""]
    # on or inside: for each type I optimum, a front point at least as good (0.5 %, 0.01)
    rows, onfront = [], []
    for (n1, r), res in type1.items():
        q = res.problem.objectives[0]
        front = type2[MATCHING_TYPE2[n1]]
        R2 = np.array([s["reliability"] for s in front.solutions if s["feasible"]])
        F2 = np.array([s[q] for s in front.solutions if s["feasible"]])
        if not res.solutions:
            rows.append((n1, f"{r:g}", "no solution", "", "", "", ""))
            continue
        s = res.solutions[0]
        inside = bool(np.any((R2 >= s["reliability"] - 0.01) & (F2 <= s[q] * 1.005)))
        at = F2[R2 >= r]
        gap = s[q] / at.min() - 1 if at.size else float("nan")
        onfront.append(inside)
        d_p, v_p = PAPER_TABLE4[(n1, r)]
        rows.append((n1, f"{r:g}", f"[{s['design'][0]:.4e} {s['design'][1]:.5f} {s['design'][2]:.5f}]",
                     f"{q} = {s[q]:.5g}", f"{s['reliability']:.4f}" + ("" if s["feasible"] else " (infeasible)"),
                     f"{'yes' if inside else 'NO'} ({100 * gap:+.2f} % vs front at R(l))",
                     f"[{d_p[0]:.4e} {d_p[1]:.4f} {d_p[2]:.4f}], {v_p}"))
    md += ["### Table 4: type I optima", "",
           _table(["problem", "R(l)", "x_d = [I_m1 h b]", "objective", "R_f", "on/inside the type II front", "paper x_d, objective"], rows), ""]
    md.append(f"Type I optima on or inside their type II fronts: {sum(onfront)} of {len(onfront)}. "
              "The paper: \"the solution of Type I optimization attains results close to the Pareto front\".")
    md.append("")
    m_star = _analytic_min_mass(ctx.params)
    s_b = type1[("I-b", 0.0)].solutions[0] if type1[("I-b", 0.0)].solutions else None
    if s_b is not None:
        md += [f"Check by hand (I-b, R(l) = 0): the least mass with y_t <= {ctx.params.limits.static_deflection:g} m is "
               f"{m_star:.5f} kg (I_m1 at its lower bound, b = 30 mm, h from the deflection bound); the GA reached "
               f"{s_b['mass']:.5f} kg ({100 * (s_b['mass'] / m_star - 1):+.3f} %), the paper's GA 0.2903 kg.", ""]
    ctx.differences.append(("Table 4 (b), minimum mass at R(l) = 0", "0.2903 kg",
                            f"{s_b['mass']:.4f} kg" if s_b else "n/a",
                            f"The analytic minimum (I_m1 and b at their bounds, y_t = y_u) is {m_star:.4f} kg, which the paper's GA had "
                            "not reached; at 45 x 100 this GA gets within 0.5 % (tests/optimisation)."))
    why = {
        "I-a": "Power is max tau*phi_dot of the assumed slew (D7; the paper's torque is lost): about ten times the "
               "paper's scale, the same trend (power rises with R(l)).",
        "I-b": "The mass formula reproduces Table 4 (b) at the paper's designs (D2); which design just meets R(l) "
               "depends on R_f(x_d), i.e. on the assumed manoeuvre and vibration measure (D7, D8).",
        "I-c": "sigma_omega1 scales with omega_1, which is several hundred rad/s for designs inside Table 6's bounds "
               "with the free hub (D4); the paper's values imply a much lower omega_1.",
    }
    for n1 in ("I-a", "I-b", "I-c"):
        q = type1[(n1, 0.0)].problem.objectives[0]
        ours = ", ".join(f"{type1[(n1, r)].solutions[0][q]:.4g}" if type1[(n1, r)].solutions else "-" for r in TYPE1_BOUNDS)
        paper = ", ".join(f"{PAPER_TABLE4[(n1, r)][1]}" for r in TYPE1_BOUNDS)
        ctx.differences.append((f"Table 4 ({n1[-1]}) {q} at R(l) = 0, 0.33, 0.66", paper, ours, why[n1]))
    # Fig. 10
    md += ["### Fig. 10: type III fronts for each R(l)", ""]
    rows, _last_runs = [], {}
    for n3 in ("III-g", "III-h"):
        runs = [_run(ctx, n3, r) for r in TYPE3_BOUNDS]
        _last_runs[n3] = runs
        path = ctx.fig(f"fig10_{n3}.png")
        plot_fronts_by_bound([r for r in runs if r.solutions], path)
        md += [f"![{n3}]({path.name})", ""]
        for r, res in zip(TYPE3_BOUNDS, runs):
            feas = [s for s in res.solutions if s["feasible"]]
            pw = [s["actuator_power"] for s in feas]
            rows.append((n3, f"{r:g}", len(feas), f"{min(pw):.4g}..{max(pw):.4g}" if pw else "-",
                         f"{res.hypervolume:.4f}", f"{min(s['reliability'] for s in feas):.4f}" if feas else "-"))
    best_r = max((s["reliability"] for n3 in ("III-g", "III-h") for s in _last_runs[n3][-1].solutions), default=float("nan"))
    md += [_table(["problem", "R(l)", "feasible solutions", "Pot range [W]", "hypervolume", "min R_f"], rows), "",
           f"R(l) = 1 (Table 4 lists it) admits no design here: FORM's R_f = Phi(beta) is below 1 for every finite beta, "
           f"and the most reliable design inside the bounds reaches R_f = {best_r:.8f}. The paper's Fig. 10 shows fronts "
           "for 0, 0.33 and 0.66 only.", "",
           "Raising R(l) removes the cheap, flexible end of each front: the power range and the hypervolume shrink, "
           "as the paper reports (\"increasing the minimum reliability decreases the number of elements of the optimal "
           "solution set\"). NSGA-II keeps its whole population on the front, so the count of solutions does not fall "
           "the way MATLAB's gamultiobj with a Pareto fraction reports it; the front's extent does.", "",
           "Table 3 describes III-h as \"minimization of mass and maximization of first mode frequency\" while its "
           "formula reads min Pot, max omega_1; this project follows the formula.", ""]
    return "\n".join(md)


def _analytic_min_mass(p) -> float:
    from scipy.optimize import brentq

    from flexrbo_ros.model.parameters import DESIGN_LOWER, DESIGN_UPPER
    from flexrbo_ros.model.section import second_moment

    E, L = p.material.youngs_modulus, p.link.length
    i_star = p.limits.tip_force * L**3 / (3 * E * p.limits.static_deflection)
    b = DESIGN_UPPER[2]
    h = brentq(lambda h: float(second_moment(h, b, p.link.section)) - i_star, 1e-6, 0.05, xtol=1e-15)
    h = max(h, DESIGN_LOWER[1])
    return p.material.density * L * b * h + 2 * DESIGN_LOWER[0] / p.hub.radius**2 + p.tip.mass


SECTION_FUNCS = {"model": section_model, "kl": section_kl, "mcs": section_mcs, "table2": section_table2,
                 "fig8": section_fig8, "optimisation": section_optimisation}


def run(args: argparse.Namespace) -> int:
    from flexrbo_ros.atomic import atomic_write_text

    chosen = [s.strip() for s in args.sections.split(",") if s.strip()]
    bad = [s for s in chosen if s not in SECTIONS]
    if bad or not chosen:
        raise CLIError(f"unknown section(s) {bad}; choose from {','.join(SECTIONS)}")
    for name in ("population", "generations", "mcs_samples"):
        v = getattr(args, name)
        if v is not None and v < (2 if name == "mcs_samples" else 1):
            raise CLIError(f"--{name.replace('_', '-')} must be a positive integer, got {v}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ctx = Context(out=out, params=model_parameters(args), quick=args.quick,
                  population=args.population or (20 if args.quick else 45),
                  generations=args.generations or (20 if args.quick else 100),
                  mcs_samples=args.mcs_samples or (3000 if args.quick else 15000), seed=args.seed,
                  differences=[], omitted=[])
    t_all = time.perf_counter()
    parts = []
    for name in chosen:
        t = time.perf_counter()
        _note(f"section {name} ...")
        try:
            parts.append(SECTION_FUNCS[name](ctx))
        except (ImportError, AttributeError) as exc:  # a library piece another layer has not delivered yet
            ctx.omitted.append((name, f"{type(exc).__name__}: {exc}"))
            _note(f"section {name} omitted: {exc}")
            continue
        _note(f"section {name} done in {time.perf_counter() - t:.1f} s")
    head = ["# flexrbo_ros: the paper's numerical results from this model", "",
            "Reference: *Reliability-based optimization of flexible manipulators* (../shared/paper/ beside the repository). "
            "Where the paper is ambiguous this model follows the decisions D1-D10 of docs/decisions.md in the repository.", "",
            f"Scale: {'quick (reduced)' if ctx.quick else 'paper'}; optimiser population {ctx.population} x "
            f"{ctx.generations} generations, seed {ctx.seed}; Table 2 MCS {ctx.mcs_samples} samples per design. "
            f"Generated in {time.perf_counter() - t_all:.0f} s.", ""]
    diff = ["## Where and why this model differs from the paper", "",
            _table(["result", "paper", "this model", "why"], ctx.differences) if ctx.differences else "(no sections run)", ""]
    if ctx.omitted:
        diff += ["## Omitted", "", *[f"- {n}: {why}" for n, why in ctx.omitted], ""]
    atomic_write_text(out / "report.md", "\n".join(head + parts + diff))
    print(str(out / "report.md"))
    return 0
