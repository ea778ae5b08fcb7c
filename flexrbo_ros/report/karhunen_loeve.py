"""Fig. 5 of the paper: Karhunen-Loeve eigenpairs of the exponential covariance (Eqs. 14-16)
over the domain Omega_x = (0, 0.25) m, for three correlation lengths."""

from __future__ import annotations

import numpy as np

from flexrbo_ros.plotting import pyplot

from . import paper_values as paper
from .document import Context, Heading, Table, Text


def _plot(ctx: Context, eigenvalues: dict):
    from flexrbo_ros.model.random_field import kl_expansion

    a, n = paper.KL_DOMAIN, paper.KL_EIGENVALUES_SHOWN
    plt = pyplot()
    fig, axs = plt.subplots(1, 2, figsize=(10, 3.9))
    for lc, lam in eigenvalues.items():
        axs[0].semilogy(range(1, n + 1), lam, "o-", label=f"$l_{{cor}}$ = {lc:g} m")
    axs[0].axvline(paper.KL_TERMS, color="k", lw=0.8, ls=":", label=f"paper: $n_{{KL}}$ = {paper.KL_TERMS} terms")
    axs[0].set_xlabel("index r of the eigenvalue [-]")
    axs[0].set_ylabel(r"eigenvalue $\lambda_r$ [m]")
    axs[0].set_title(f"(a) The first {n} eigenvalues", fontsize=10)
    lc = paper.KL_CORRELATION_LENGTHS[1]
    xs = np.linspace(0, a, 200)
    f = kl_expansion(a, lc, paper.KL_TERMS).eigenfunctions(xs)
    for r in range(paper.KL_TERMS):
        axs[1].plot(xs, f[:, r], label=f"$f_{r + 1}$")
    axs[1].set_xlabel("position along the domain x [m]")
    axs[1].set_ylabel(r"eigenfunction $f_r(x)$ [m$^{-1/2}$]")
    axs[1].set_title(f"(b) The first {paper.KL_TERMS} eigenfunctions, $l_{{cor}}$ = {lc:g} m", fontsize=10)
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return ctx.figure(fig, "fig5_kl_eigenpairs.png", "Fig. 5: eigenvalues (a) and eigenfunctions (b) of the "
                      "exponential covariance over Omega_x = (0, 0.25) m.")


def section(ctx: Context) -> list:
    from flexrbo_ros.model.random_field import kl_expansion, nystrom_eigenpairs

    a, n = paper.KL_DOMAIN, paper.KL_EIGENVALUES_SHOWN
    eig, rows = {}, []
    for lc in paper.KL_CORRELATION_LENGTHS:
        kl = kl_expansion(a, lc, n)
        lam_n, _, _ = nystrom_eigenpairs(a, lc, n)
        eig[lc] = kl.eigenvalues
        rows.append((f"{lc:g}", ", ".join(f"{v:.4g}" for v in kl.eigenvalues[:5]),
                     f"{np.max(np.abs(kl.eigenvalues - lam_n) / lam_n):.1e}",
                     f"{kl_expansion(a, lc, paper.KL_TERMS).variance_fraction:.3f}"))
    ctx.differs("KL eigenpairs (Fig. 5, Eqs. 15-16)", "printed transcendental equations",
                "centred-domain equations, verified numerically",
                "Eqs. 15-16 as printed have sign/half-length slips (D10); values from the figure cannot be read.")
    return [Heading("Fig. 5: Karhunen-Loeve eigenpairs of the exponential covariance (Eqs. 14-16)"),
            Text(f"Domain Omega_x = (0, {a:g}) m (one element, D10)."), _plot(ctx, eig),
            Table(("l_cor [m]", "lambda_1..5 [m] (analytic)", f"max rel. diff. to Nystrom ({n} terms)",
                   f"variance captured by {paper.KL_TERMS} terms"), rows, "KL eigenvalues, analytic against numerical"),
            Text("The analytic eigenpairs are solved for the centred domain and shifted (the printed Eqs. 15-16 have "
                 "sign and half-length slips, D10) and agree with a numerical (Nystrom) solution of the Fredholm "
                 f"equation. As in the paper, for l_cor = {paper.KL_CORRELATION_LENGTHS[1]:g} m the first "
                 f"{paper.KL_TERMS} terms carry most of the variance.")]
