"""Figures the algorithms log to TensorBoard (the report tools build on the same functions)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # headless: figures go to TensorBoard or PNG files only
import matplotlib.pyplot as plt
import numpy as np

from cleancrit import diagnostics


def motif_scatter_figure(wij_wji, wii_wjj, title: str = ""):
    """Paper Fig. 5: each critical motif's mutual pair as a point (w_ii w_jj, w_ij w_ji). Points
    on the diagonal satisfy Theorem 2's edge-of-stability identity."""
    x, y = np.asarray(wii_wjj, dtype=float), np.asarray(wij_wji, dtype=float)
    fig, ax = plt.subplots(figsize=(4.2, 4.0), dpi=100)
    ax.scatter(x, y, s=4, alpha=0.5)
    lim = max(1e-4, float(np.abs(np.concatenate([x, y, [0.0]])).max()) * 1.05)
    ax.plot([-lim, lim], [-lim, lim], "r-", lw=1, label="w_ij w_ji = w_ii w_jj")
    ax.set(
        xlim=(-lim, lim),
        ylim=(-lim, lim),
        xlabel="w_ii w_jj",
        ylabel="w_ij w_ji",
        title=f"{title} ({len(x)} motif pairs)",
    )
    ax.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    return fig


def log_motif_scatter(writer, W, reg, step: int, tag: str) -> None:
    """The Fig. 5 scatter of core weights ``W`` (motif threshold from ``reg``, a
    crit_core.CritConfig) as the TensorBoard figure ``crit/motif_scatter_<tag>``."""
    x, y = diagnostics.motif_scatter(W, reg.motif_amp, reg.motif_bias)
    writer.add_figure(f"crit/motif_scatter_{tag}", motif_scatter_figure(x.cpu(), y.cpu(), tag), step)
