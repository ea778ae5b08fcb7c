"""Figures as PNG files, and the marks every plot of the vibration limit state carries.

One place for what the optimiser's plots, ``flexrbo simulate``, ``flexrbo table2`` and the
report draw alike: matplotlib's Agg backend (no display needed), the PNG encoding, the
limit ``delta_u`` and the measured ``delta = max |u_tip|`` over the window of D8 (the
limit state ``G = delta_u - delta`` of Eq. 23 is what every reliability is about), and
the words a plot shows when a problem has no feasible design.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from flexrbo_ros.atomic import atomic_write_bytes

#: what a plot says where a problem has no feasible design (an empty axes says nothing)
NO_FEASIBLE = "no feasible design"
#: dots per inch of every PNG
DPI = 120
#: colour of the limit delta_u, and of the measured delta, in every plot
LIMIT_COLOUR = "tab:red"
DELTA_COLOUR = "k"


def pyplot():
    """matplotlib.pyplot on the Agg backend (imported on first use: the CLI's --help stays fast)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def png_bytes(fig) -> bytes:
    """The figure as PNG bytes, trimmed to its content."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight")
    return buf.getvalue()


def save_png(fig, path) -> Path:
    """Write the figure to ``path`` atomically and close it; returns the path."""
    path = Path(path)
    atomic_write_bytes(path, png_bytes(fig))
    pyplot().close(fig)
    return path


def mark_vibration_limit(ax, delta_u_m: float, *, scale: float = 1e3, unit: str = "mm") -> None:
    """The limit ``|u_tip| <= delta_u`` (D8) as two horizontal lines at +-delta_u,
    drawn in ``unit`` (``scale`` converts metres to it)."""
    v = scale * delta_u_m
    ax.axhline(v, color=LIMIT_COLOUR, lw=1.0, ls="--", label=rf"limit $\pm\delta_u$ = $\pm${v:g} {unit}")
    ax.axhline(-v, color=LIMIT_COLOUR, lw=1.0, ls="--")


def peak_in_window(t: np.ndarray, u: np.ndarray, window: tuple[float, float]) -> tuple[float, float]:
    """(time [s], value) of ``max |u|`` over ``window`` of the sampled history ``u(t)``:
    the measured ``delta`` of D8 (signed, as it appears on the curve)."""
    t, u = np.asarray(t), np.asarray(u)
    sel = np.flatnonzero((t >= window[0]) & (t <= window[1]))
    k = sel[np.argmax(np.abs(u[sel]))]
    return float(t[k]), float(u[k])


def mark_delta(ax, t: np.ndarray, u_m: np.ndarray, window: tuple[float, float], *, scale: float = 1e3,
               unit: str = "mm", label: str = r"measured $\delta$ = max $|u_{tip}|$", delta: float | None = None
               ) -> float:
    """The ``delta`` of one history: a marker at its peak in ``window`` and a dotted line
    at that level, labelled with the value; ``delta`` [m]: the model's own (its peak
    search, D8), which the sampled history only approaches; returns delta [m]."""
    tk, uk = peak_in_window(t, u_m, window)
    if delta is not None:
        uk = math.copysign(delta, uk)
    ax.axhline(scale * uk, color=DELTA_COLOUR, lw=0.8, ls=":")
    ax.plot([tk], [scale * uk], "o", ms=6, mfc="none", mec=DELTA_COLOUR, mew=1.5,
            label=f"{label} = {scale * abs(uk):.3g} {unit} (t = {tk:.2f} s)")
    return abs(uk)


def mark_window(ax, window: tuple[float, float], t_end: float) -> None:
    """Shade the window of delta when it is not the whole history (D8's residual window)."""
    if window[0] > 0.0 or window[1] < t_end:
        ax.axvspan(*window, color="0.9", zorder=0, label=r"window of $\delta$ (D8)")


def mark_paper_count(axes, count: int, symbol: str, xlabel: str, *, fontsize: float = 7.5) -> None:
    """On each axes of a convergence study against a count (elements, samples): the
    count from which the paper reports convergence, dotted, the x label, grid and legend."""
    for ax in axes:
        ax.axvline(count, color="k", lw=0.8, ls=":", label=f"paper: converged for {symbol} $\\geq$ {count}")
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=fontsize)


def say_no_feasible_design(ax, why: str = "", *, empty: bool = False) -> None:
    """Write :data:`NO_FEASIBLE` (and why) across an axes that has nothing to show;
    ``empty``: it holds no data at all, so its ticks (matplotlib's placeholder range
    around 0) are removed."""
    if empty:
        ax.set_xticks([])
        ax.set_yticks([])
    ax.text(0.5, 0.5, NO_FEASIBLE + (f"\n{why}" if why else ""), transform=ax.transAxes, ha="center", va="center",
            fontsize=11, color="0.3", bbox=dict(boxstyle="round", fc="white", ec="0.6"))


__all__ = ["NO_FEASIBLE", "DPI", "pyplot", "png_bytes", "save_png", "mark_vibration_limit", "peak_in_window",
           "mark_delta", "mark_window", "mark_paper_count", "say_no_feasible_design"]
