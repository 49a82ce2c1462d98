"""The core's diagnostics that are not a loss (docs/METHOD.md §5), logged under ``crit/`` by every
algorithm, vanilla runs too: motif proportions and both losses, the spectra of W and of the
residual map's Jacobian, the largest Lyapunov exponent along real trajectories, the hidden-state
size and the Fig. 5 scatter of ``w_ij w_ji`` against ``w_ii w_jj``.

    diag = diagnostics.log_diagnostics(writer, core.W, args.reg, step, dt=args.dt, cell=args.cell,
                                       preact=preact, hidden=hidden)
"""

from __future__ import annotations

import math

import torch

import crit_core as cc


def spectrum_stats(W: torch.Tensor, dt: float = 1.0) -> dict[str, float]:
    """rho(I + dt W) (residual map's Jacobian at a fixed point, Fig. 6), max Re eig(W) (0 at
    the edge of the continuous-time system) and rho(W)."""
    eig = torch.linalg.eigvals(W.detach().double())
    return {
        "rho_I_plus_dtW": (1.0 + dt * eig).abs().max().item(),
        "max_re_eig_W": eig.real.max().item(),
        "rho_W": eig.abs().max().item(),
    }


@torch.no_grad()
def lyapunov_exponent(
    W: torch.Tensor, preact: torch.Tensor, dt: float = 1.0, cell: str = "residual", n_rho: int = 4
) -> dict[str, float]:
    """Largest Lyapunov exponent along real trajectories (``lyapunov_estimate`` in float64,
    one tangent vector), and the mean spectral radius of J_t on ``n_rho`` states spread along
    the path (in single precision: these eigendecompositions are most of a diagnostics call's
    time, float32's is several times faster, and rho(J_t) is read to a few digits)."""
    W = W.detach().double()
    lam = cc.lyapunov_estimate(W, preact.double(), dt, cell)
    gate = 1.0 - torch.tanh(preact.double()) ** 2
    T, B, N = gate.shape
    eye = torch.eye(N, dtype=W.dtype)
    rhos = []
    for t in torch.linspace(0, T - 1, min(n_rho, T)).long().tolist():
        J = gate[t, 0].unsqueeze(1) * W
        rhos.append(cc.spectral_radius(eye + dt * J if cell == "residual" else J, torch.float32))
    return {"lyapunov_max": lam.item(), "rho_J_traj": sum(rhos) / len(rhos)}


@torch.no_grad()
def motif_scatter(
    W: torch.Tensor, amp: float = 1e3, bias: float = 5e-2, max_points: int = 4000
) -> tuple[torch.Tensor, torch.Tensor]:
    """Fig. 5 data: for every mutual pair (i<j, hardened) that sits in at least one critical
    motif, (w_ij w_ji, w_ii w_jj). At most ``max_points`` pairs, evenly subsampled."""
    W3, M = cc.pair_masks_and_paths(W.detach(), amp, bias)
    paths = M.sum(0)  # M_k[i, j] counts motifs whose third node attaches at i; M_k[j, i] at j
    in_motif = (W3 > 0.5) & (paths + paths.T > 0.5)
    i, j = torch.nonzero(torch.triu(in_motif, diagonal=1), as_tuple=True)
    if len(i) > max_points:
        keep = torch.linspace(0, len(i) - 1, max_points).long()
        i, j = i[keep], j[keep]
    d = torch.diagonal(W)
    return W[i, j] * W[j, i], d[i] * d[j]


@torch.no_grad()
def regularizer_scalars(stats: dict) -> dict[str, float]:
    """The cheap statistics of ``crit_core.regularizer_loss`` (``Regularizer.stats``) as floats
    keyed by their ``crit/`` names: motif_loss, criticality_loss, mean_violation, p4, p5, p9,
    p10 (or, from the Lyapunov mode, lyap_estimate and lyap_loss)."""
    if "lyap_estimate" in stats:
        return {k: v.item() for k, v in stats.items()}
    out = {k: stats[k].item() for k in ("motif_loss", "criticality_loss", "mean_violation")}
    out.update({f"p{m}": stats["proportions"][k].item() for k, m in enumerate(cc.MOTIF_IDS)})
    return out


def log_regularizer(writer, stats: dict | None, step: int) -> None:
    """The regularizer's latest statistics (``Regularizer.stats``; None before its first
    update or when it is off) under crit/."""
    for k, v in regularizer_scalars(stats).items() if stats is not None else ():
        writer.add_scalar(f"crit/{k}", v, step)


def diagnostics(
    W: torch.Tensor,
    cfg: cc.CritConfig,
    *,
    dt: float = 1.0,
    cell: str = "residual",
    preact: torch.Tensor | None = None,
    hidden: torch.Tensor | None = None,
) -> dict[str, float]:
    """Every diagnostic of docs/METHOD.md §5, as floats keyed by name (log under ``crit/``):
    proportions p4..p10 and soft counts, both losses, mean violation, the spectra, the share of
    Fig. 5's motif pairs in quadrants I and III (``scatter_q13``), and, when
    recorded trajectories are given, the largest Lyapunov exponent, rho(J_t) on those states
    and the RMS hidden-state size. Costs a few eigendecompositions: call it at log time."""
    _, stats = cc.regularizer_loss(W, cfg)
    out = regularizer_scalars(stats)
    out.update({f"num{m}": stats["counts"][k].item() for k, m in enumerate(cc.MOTIF_IDS)})
    out.update(spectrum_stats(W, dt))
    x, y = motif_scatter(W, cfg.motif_amp, cfg.motif_bias)
    # Fig. 5: the share of motif pairs in quadrants I and III (w_ij w_ji, w_ii w_jj of one sign)
    out["scatter_q13"] = ((x * y) > 0).double().mean().item() if len(x) else math.nan
    if preact is not None:
        out.update(lyapunov_exponent(W, preact, dt, cell))
    if hidden is not None:
        out["hidden_rms"] = hidden.double().pow(2).mean().sqrt().item()
        out["hidden_max_abs"] = hidden.abs().max().item()
    return out


def log_diagnostics(writer, W: torch.Tensor, cfg: cc.CritConfig, step: int, **kwargs) -> dict[str, float]:
    """``diagnostics(W, cfg, **kwargs)`` written to TensorBoard as ``crit/<name>``; returns them."""
    diag = diagnostics(W, cfg, **kwargs)
    for k, v in diag.items():
        writer.add_scalar(f"crit/{k}", v, step)
    return diag
