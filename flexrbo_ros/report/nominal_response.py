"""Fig. 4 of the paper: the nominal manipulator (Table 5) without uncertainty: convergence of
omega_1 with the number of elements (a), torque, hub angle and tip deflection of the
manoeuvre against the limit delta_u (b, c, Eq. 9), the FRF of Eq. 12 (d)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from flexrbo_ros.plotting import mark_delta, mark_paper_count, mark_vibration_limit, mark_window, pyplot

from . import paper_values as paper
from .document import Context, Heading, Table, Text

#: elements of the convergence study, and the count taken as converged for reference
ELEMENTS = tuple(range(1, 13))
REFERENCE_ELEMENTS = 24


def _study_designs(p) -> dict[str, np.ndarray]:
    """The nominal design (Table 5, outside Table 6's bounds: its hub is heavy) and two
    designs inside the bounds, whose lighter hub makes omega_1 converge more slowly."""
    from flexrbo_ros.model.parameters import DESIGN_LOWER, DESIGN_UPPER

    return {"nominal x_d (Table 5)": p.design.to_array(), "lower bounds of Table 6": DESIGN_LOWER,
            "upper bounds of Table 6": DESIGN_UPPER}


def frequencies_by_elements(p, designs: np.ndarray, hub: str) -> np.ndarray:
    """omega_1, omega_2 [rad/s] of ``designs`` (K, 3) for each of ELEMENTS and the
    reference count: (len(ELEMENTS) + 1, K, 2)."""
    from flexrbo_ros.model import objectives as obj

    return np.array([obj.natural_frequencies(designs, replace(p, link=replace(p.link, n_elements=n)), n=2, hub=hub)
                     for n in (*ELEMENTS, REFERENCE_ELEMENTS)])


def _plot_convergence(ctx: Context, names, w_free, w_clamp):
    plt = pyplot()
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 3.9))
    for k, name in enumerate(names[1:], start=1):
        ax0.plot(ELEMENTS, w_free[:-1, k, 0], "o-", ms=4, color=f"C{k}", label=f"{name}, free hub")
    ref = w_free[-1]
    for k, name in enumerate(names):
        ax1.semilogy(ELEMENTS, np.abs(w_free[:-1, k, 0] / ref[k, 0] - 1), "o-", ms=4, color=f"C{k}",
                     label=f"{name}, free hub ($\\omega_1$ = {ref[k, 0]:.1f} rad/s)")
    ax1.semilogy(ELEMENTS, np.abs(w_clamp[:-1, 0, 0] / w_clamp[-1, 0, 0] - 1), "s--", ms=4, color="C0", mfc="none",
                 label=f"{names[0]}, clamped hub ($\\omega_1$ = {w_clamp[-1, 0, 0]:.1f} rad/s)")
    mark_paper_count((ax0, ax1), paper.CONVERGED_ELEMENTS, "$n_{1j}$", "number of elements $n_{1j}$", fontsize=7)
    ax0.set_ylabel(r"first natural frequency $\omega_1$ [rad/s]")
    ax0.set_title("(a) $\\omega_1$ of the designs at Table 6's bounds", fontsize=10)
    ax1.set_ylabel(f"relative change to {REFERENCE_ELEMENTS} elements [-]")
    ax1.set_title("(a') how far $\\omega_1$ is from converged", fontsize=10)
    fig.tight_layout()
    return ctx.figure(fig, "fig4a_frequency_convergence.png",
                      f"Fig. 4a: omega_1 against the number of elements; right, its relative change to the "
                      f"{REFERENCE_ELEMENTS}-element value (log scale), for the nominal design and two designs inside "
                      "Table 6's bounds.")


def convergence(ctx: Context) -> list:
    p = ctx.params
    designs = _study_designs(p)
    names, X = list(designs), np.array(list(designs.values()))
    w_free = frequencies_by_elements(p, X, "free")
    w_clamp = frequencies_by_elements(p, X[:1], "clamped")
    k4 = ELEMENTS.index(p.link.n_elements) if p.link.n_elements in ELEMENTS else paper.CONVERGED_ELEMENTS - 1
    rel = np.abs(w_free[:-1, :, 0] / w_free[-1, :, 0] - 1)
    rows = [(n, f"{a[0, 0]:.3f}", f"{a[0, 1]:.2f}", f"{c[0, 0]:.3f}", f"{a[1, 0]:.2f}", f"{a[2, 0]:.2f}")
            for n, a, c in zip(ELEMENTS, w_free, w_clamp)]
    ctx.differs("omega_1, omega_2 of the nominal design (Sect. 4.1)",
                f"{paper.OMEGA[0]} / {paper.OMEGA[1]} rad/s",
                f"{w_free[k4, 0, 0]:.2f} / {w_free[k4, 0, 1]:.2f} rad/s (clamped hub: {w_clamp[k4, 0, 0]:.2f})",
                "Not explained. The FE values are those of the exact frequency equation of this hub + beam + tip mass "
                "to within 0.06 % (docs/model.md), and the element matrices come from Eq. 3 (the printed Eq. 4 lost "
                f"factors, D5). The paper's ratio omega_2 / omega_1 = {paper.OMEGA[1] / paper.OMEGA[0]:.2f} is near "
                f"the clamped hub's ({w_clamp[k4, 0, 1] / w_clamp[k4, 0, 0]:.2f}), not the free hub's "
                f"({w_free[k4, 0, 1] / w_free[k4, 0, 0]:.2f}), but no hub condition, hub inertia or section formula "
                "gives both printed values.")
    return [Heading("(a) First natural frequency against the number of elements", 3),
            _plot_convergence(ctx, names, w_free, w_clamp),
            Table(("elements", "nominal: omega_1 free [rad/s]", "nominal: omega_2 free [rad/s]",
                   "nominal: omega_1 clamped [rad/s]", "lower bounds: omega_1 [rad/s]", "upper bounds: omega_1 [rad/s]"),
                  rows, "omega_1 and omega_2 against the number of elements"),
            Text(f"With {ELEMENTS[k4]} elements omega_1 is within {rel[k4].max():.1e} of its {REFERENCE_ELEMENTS}-element "
                 f"value for all three designs (the paper: converged for n >= {paper.CONVERGED_ELEMENTS}); with one "
                 f"element the designs inside the bounds are {rel[0, 1]:.0%} and {rel[0, 2]:.0%} off, while the nominal "
                 f"design, whose hub (0.1 kg m^2) is heavy and outside Table 6's bounds, is already within "
                 f"{rel[0, 0]:.0e}. omega_1 = {w_free[k4, 0, 0]:.2f} rad/s and omega_2 = {w_free[k4, 0, 1]:.2f} rad/s "
                 f"here against the paper's {paper.OMEGA[0]} and {paper.OMEGA[1]} rad/s.")]


def _plot_manoeuvre(ctx: Context, t, tau, lin, nl, window, delta_u, delta):
    plt = pyplot()
    fig, axs = plt.subplots(3, 1, figsize=(7, 7.6), sharex=True)
    axs[0].plot(t, tau, label="torque of the prescribed slew (Eq. 9)" if ctx.params.manoeuvre.drive == "prescribed"
                else "feed-forward torque of the slew (D7)")
    axs[0].set_ylabel(r"joint torque $\tau_1$ [N m]")
    axs[0].set_title("(b) Torque and hub angle of the manoeuvre", fontsize=10)
    axs[1].plot(t, lin["phi"][0], label="linear model (exact modal)")
    axs[1].plot(nl.t, nl.phi[0], "--", label="nonlinear model (Eq. 9)")
    axs[1].set_ylabel(r"hub angle $\phi_1$ [rad]")
    mark_window(axs[2], window, t[-1])
    axs[2].plot(t, 1e3 * lin["u"][0], label="linear model (exact modal)")
    axs[2].plot(nl.t, 1e3 * nl.u[0], "--", label="nonlinear model (Eq. 9)")
    mark_vibration_limit(axs[2], delta_u)
    d = mark_delta(axs[2], t, lin["u"][0], window, delta=delta)
    axs[2].set_ylabel(r"tip deflection $u_{tip}$ [mm]")
    axs[2].set_xlabel("time t [s]")
    axs[2].set_title("(c) Tip deflection against the limit: "
                     + ("within it" if d <= delta_u else "the nominal design exceeds it"), fontsize=10)
    for a, where in zip(axs, ("upper right", "upper left", "lower right")):
        a.grid(alpha=0.3)
        a.legend(fontsize=7.5, loc=where)
    fig.tight_layout()
    return ctx.figure(fig, "fig4bc_manoeuvre_response.png",
                      "Fig. 4b-c: torque, hub angle and tip deflection of the nominal design, with the limit "
                      "delta_u and the measured delta = max |u_tip| over the window (D8).")


def manoeuvre(ctx: Context, sysm) -> list:
    from flexrbo_ros.model import manoeuvre as mv
    from flexrbo_ros.model.dynamics import hub_torque, linear_response, window_peak
    from flexrbo_ros.model.nonlinear_response import integrate

    p = ctx.params
    window = mv.window(p.manoeuvre)
    t = np.linspace(0.0, window[1], 3001)
    response = linear_response(sysm)
    lin = response.evaluate(t, hub=True)
    tau = hub_torque(sysm, response, t)[0]  # applied, or what a prescribed hub's motion takes
    nl = integrate(sysm)
    d_lin = window_peak(response, p)[0]
    d_nl = nl.peak_abs_tip(*window)[0][0]
    return [Heading("(b, c) Torque, hub angle and tip deflection", 3),
            _plot_manoeuvre(ctx, t, tau, lin, nl, window, p.limits.vibration, d_lin),
            Text(f"delta = max |u_tip| over [{window[0]:g}, {window[1]:g}] s (D8): {1e3 * d_lin:.4f} mm linear, "
                 f"{1e3 * d_nl:.4f} mm nonlinear (relative difference {abs(d_nl - d_lin) / d_lin:.1e}; the nonlinear "
                 f"terms scale with phi_dot^2/omega_1^2), against the limit delta_u = {1e3 * p.limits.vibration:g} mm: "
                 f"the nominal design {'meets' if d_lin <= p.limits.vibration else 'does not meet'} it.")]


def response_function(ctx: Context, sysm) -> list:
    from flexrbo_ros.model import objectives as obj
    from flexrbo_ros.model.modal import frf

    p = ctx.params
    w = obj.natural_frequencies(p.design.to_array()[None], p, n=2)[0]
    wg = np.linspace(1.0, 1000.0, 4000)
    H = frf(sysm.matrices, wg)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.9))
    ax.semilogy(wg, np.abs(H["tip"][0]), label="this model, undamped")
    for k, (ours, theirs) in enumerate(zip(w, paper.OMEGA)):
        ax.axvline(ours, color="C1", lw=0.9, ls=":", label=f"this model: $\\omega_{k + 1}$ = {ours:.2f} rad/s")
        ax.axvline(theirs, color="0.5", lw=0.9, ls="--", label=f"paper: $\\omega_{k + 1}$ = {theirs} rad/s")
    ax.set_xlabel(r"angular frequency $\omega$ [rad/s]")
    ax.set_ylabel(r"$|H_{tip}(\omega)|$, torque to tip deflection [m/(N m)]", fontsize=9)
    ax.set_title("(d) Frequency response function of the nominal design (Eq. 12)", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7.5, loc="upper right")
    return [Heading("(d) Frequency response function (Eq. 12), torque to tip deflection", 3),
            ctx.figure(fig, "fig4d_frf.png", "Fig. 4d: |H_tip(omega)| of the nominal design with its natural "
                       "frequencies and the paper's."),
            Text(f"Undamped (the paper's default); resonances at omega_1 = {w[0]:.2f} and omega_2 = {w[1]:.2f} rad/s "
                 f"(the paper: {paper.OMEGA[0]} and {paper.OMEGA[1]} rad/s).")]


def section(ctx: Context) -> list:
    from flexrbo_ros.model.dynamics import build_system

    p = ctx.params
    x = p.design.to_array()[None]
    sysm = build_system(x, p)
    head = [Heading("Fig. 4: the nominal manipulator (Table 5)"),
            Text(f"Nominal design x_d = [I_m1, h, b] = {x[0].tolist()} (Table 5, h = 3 mm by b = 20 mm as the text says), "
                 f"manoeuvre: {p.manoeuvre.profile} slew of {p.manoeuvre.angle:g} rad in {p.manoeuvre.duration:g} s, "
                 f"then {p.manoeuvre.rest_time:g} s at rest (D7, the paper's torque of Fig. 4b is lost).")]
    return head + convergence(ctx) + manoeuvre(ctx, sysm) + response_function(ctx, sysm)
