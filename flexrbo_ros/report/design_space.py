"""Fig. 8 of the paper: the reliability and the objectives over the section (h, b) at one
hub inertia I_m1, on a grid over Table 6's bounds; R_f by FORM. Panel (a) also draws the
vibration delta at the mean inputs, whose limit delta_u decides where R_f leaves 0."""

from __future__ import annotations

import numpy as np

from flexrbo_ros.plotting import LIMIT_COLOUR, pyplot

from .document import Context, Heading, Table, Text

#: the hub inertia of the map [kg m^2] (the middle of Table 2's values)
HUB_INERTIA = 2e-5
#: grid points per axis (paper scale, quick)
GRID = {False: 25, True: 9}
#: colour levels of R_f: fine near 0 and 1, where most of the map lies
R_LEVELS = (1e-3, 0.01, 0.05, 0.1, 0.2, 0.33, 0.5, 0.66, 0.8, 0.9, 0.95, 0.99, 1.0)
#: below this R_f a grid point is drawn grey ("R_f about 0")
R_FLOOR = R_LEVELS[0]


def _plot_reliability(ax, fig, H, B, R, delta, delta_u):
    from matplotlib.colors import BoundaryNorm
    from matplotlib.patches import Patch

    plt = pyplot()
    cmap = plt.get_cmap("viridis").with_extremes(under="0.85")
    cs = ax.contourf(1e3 * H, 1e3 * B, R, levels=R_LEVELS, cmap=cmap, norm=BoundaryNorm(R_LEVELS, cmap.N), extend="min")
    fig.colorbar(cs, ax=ax, label="reliability $R_f$ [-]", ticks=(0.01, 0.1, 0.33, 0.66, 0.9, 0.99))
    lines = ax.contour(1e3 * H, 1e3 * B, 1e3 * delta, levels=8, colors="w", linewidths=0.7)
    ax.clabel(lines, fmt="%.2g mm", fontsize=7)
    limit = ax.contour(1e3 * H, 1e3 * B, delta, levels=[delta_u], colors=LIMIT_COLOUR, linewidths=1.8)
    handles = [Patch(color="0.85", label=f"$R_f$ < {R_FLOOR:g}"),
               plt.Line2D([], [], color="w", lw=0.7, label=r"$\delta$ at the mean inputs [mm]"),
               plt.Line2D([], [], color=LIMIT_COLOUR, lw=1.8, label=f"$\\delta$ = $\\delta_u$ = {1e3 * delta_u:g} mm")]
    ax.legend(handles=handles, fontsize=7, loc="lower left", facecolor="0.5", labelcolor="w", framealpha=0.8)
    ax.set_title(r"(a) reliability $R_f$ and the vibration $\delta$", fontsize=10)
    return limit


def _plot(ctx: Context, H, B, R, o, delta_u):
    plt = pyplot()
    fig, axs = plt.subplots(2, 2, figsize=(10, 7.8))
    _plot_reliability(axs[0, 0], fig, H, B, R, o.residual_vibration.reshape(H.shape), delta_u)
    panels = ((axs[0, 1], "(b) actuator power Pot", "W", o.actuator_power), (axs[1, 0], "(c) mass m", "kg", o.mass),
              (axs[1, 1], r"(d) standard deviation of $\omega_1$, $\sigma_{\omega_1}$", "rad/s", o.sigma_omega1))
    for ax, title, unit, Z in panels:
        cs = ax.contourf(1e3 * H, 1e3 * B, Z.reshape(H.shape), levels=14)
        fig.colorbar(cs, ax=ax, label=f"[{unit}]")
        ax.set_title(title, fontsize=10)
    for ax in axs.ravel():
        ax.set_xlabel("link thickness h [mm]")
        ax.set_ylabel("link width b [mm]")
    fig.suptitle(f"Reliability and objectives over the cross-section, hub inertia $I_{{m1}}$ = {HUB_INERTIA:g} kg m$^2$",
                 fontsize=11)
    fig.tight_layout()
    return ctx.figure(fig, "fig8_design_space.png", f"Fig. 8: R_f (FORM) and the objectives over (h, b) at I_m1 = "
                      f"{HUB_INERTIA:g} kg m^2; in (a) the vibration delta at the mean inputs and its limit delta_u.")


def rising(Z: np.ndarray) -> tuple[float, float]:
    """Share of grid steps along h and along b where ``Z`` does not decrease."""
    return float(np.mean(np.diff(Z, axis=0) >= -1e-12)), float(np.mean(np.diff(Z, axis=1) >= -1e-12))


def section(ctx: Context) -> list:
    from flexrbo_ros.model import objectives as obj
    from flexrbo_ros.model.parameters import DESIGN_LOWER, DESIGN_UPPER
    from flexrbo_ros.reliability.limit_state import design_reliability

    p = ctx.params
    n = GRID[ctx.scale.quick]
    H, B = np.meshgrid(np.linspace(DESIGN_LOWER[1], DESIGN_UPPER[1], n), np.linspace(DESIGN_LOWER[2], DESIGN_UPPER[2], n),
                       indexing="ij")
    X = np.column_stack([np.full(H.size, HUB_INERTIA), H.ravel(), B.ravel()])
    R = np.array([r.reliability for r in design_reliability(X, p, method="form")]).reshape(H.shape)
    o = obj.evaluate(X, p)
    quantities = (("R_f", R), ("Pot [W]", o.actuator_power), ("m [kg]", o.mass),
                  ("sigma_omega1 [rad/s]", o.sigma_omega1), ("delta at the mean inputs [m]", o.residual_vibration))
    rows = []
    for name, Z in quantities:
        Z = Z.reshape(H.shape)
        rows.append((name, f"{Z.min():.4g}..{Z.max():.4g}", "{:.0%} / {:.0%}".format(*rising(Z))))
    pw = o.actuator_power
    ctx.differs("Actuator power scale (Fig. 8b, Table 4a)", "about 0.11-0.12 W", f"{pw.min():.3g}..{pw.max():.3g} W over the grid",
                "Power is max tau*phi_dot of the assumed slew (D7); the paper's torque history is lost, so only the trend "
                "with the design is comparable. Power scales with angle^2/T^3 of the slew.")
    return [Heading("Fig. 8: reliability and objectives over the section (h, b)"),
            Text(f"I_m1 = {HUB_INERTIA:g} kg m^2, {n} x {n} grid over Table 6's bounds, FORM."),
            _plot(ctx, H, B, R, o, p.limits.vibration),
            Table(("quantity", "range", "share of grid steps not decreasing in h / in b"), rows, "Trends over the grid"),
            Text(f"R_f leaves 0 only where the vibration at the mean inputs comes near the limit delta_u = "
                 f"{1e3 * p.limits.vibration:g} mm (the red line of panel a: designs beyond it meet the limit at the "
                 f"mean inputs); {np.mean(R < R_FLOOR):.0%} of the grid has R_f < {R_FLOOR:g}. The paper: reliability "
                 "rises with the cross-section, and so do power, mass and sigma_omega1 (the objectives oppose the "
                 "reliability). Rows near 100 % / 100 % reproduce that trend; delta falls as the section grows.")]
