"""Is a core at the method's targets stable (docs/METHOD.md §7)? Build N x N matrices that meet both targets by
construction and measure their spectra and Lyapunov exponents.

    python benchmarks/checks/target_stability.py [N]

Construction (an oracle independent of training): every ordered pair (i, j) carries an edge
with probability q; a mutual pair i<->j gets w_ij = w_ji = s * d and the diagonal is -d, so
w_ij w_ji = w_ii w_jj = d^2 holds on every mutual pair (zero violation, Theorem 2); a one-way
edge gets |w| = 0.06, just over the edge threshold bias = 0.05; a non-edge is 0. q = 0.5 puts
the four motif proportions near the target 0.1. Signs s: random, or all negative (inhibitory).
"""

import math
import sys

import torch

import crit_core
from cleancrit import diagnostics


def build(N, q, d, signs, gen):
    """W with independent edges (probability q per ordered pair), Theorem 2's identity on every
    mutual pair (w_ij = w_ji = s d, w_ii = -d), one-way edges of |w| = 0.06, non-edges 0."""
    edge = torch.rand(N, N, generator=gen) < q
    edge.fill_diagonal_(False)
    mutual = edge & edge.T
    one_way = edge & ~edge.T
    s = torch.where(torch.rand(N, N, generator=gen) < 0.5, 1.0, -1.0)
    s = torch.triu(s, 1) + torch.triu(s, 1).T  # one sign per mutual pair
    if signs == "inhibitory":
        s = -torch.ones(N, N)
    W = torch.zeros(N, N, dtype=torch.float64)
    W[mutual] = (s * d)[mutual].double()
    one_way_sign = (
        torch.where(torch.rand(N, N, generator=gen) < 0.5, 1.0, -1.0) if signs == "random" else -torch.ones(N, N)
    )
    W[one_way] = (one_way_sign * 0.06)[one_way].double()
    W.fill_diagonal_(-d)
    return W


def main():
    N = int(sys.argv[1]) if len(sys.argv) > 1 else 512
    gen = torch.Generator().manual_seed(0)
    cfg = crit_core.CritConfig()
    print(f"N = {N}, edge probability q = 0.5, one-way |w| = 0.06; zero-violation construction")
    print("| signs | d = -w_ii | p4 p5 p9 p10 | mean violation | max Re eig(W) | rho(I + W) |")
    print("|---|---|---|---|---|---|")
    for signs in ("random", "inhibitory"):
        for d in (0.06, 0.1, 0.3, 1.0):
            W = build(N, 0.5, d, signs, gen)
            _, stats = crit_core.regularizer_loss(W, cfg)
            spec = diagnostics.spectrum_stats(W)
            p = " ".join(f"{v:.3f}" for v in stats["proportions"].tolist())
            print(
                f"| {signs} | {d} | {p} | {stats['mean_violation'].item():.2e} | {spec['max_re_eig_W']:+.2f} | "
                f"{spec['rho_I_plus_dtW']:.2f} |"
            )
    floor = torch.sigmoid(torch.tensor(-cfg.motif_amp * cfg.motif_bias**2)).item()
    print(
        f"soft-adjacency floor: A[i, j] >= sigmoid(-amp * bias^2) = {floor:.3f} even where w_ij = 0, so "
        f"L_crit weighs every pair, non-edges included"
    )
    print(
        f"(for scale: sqrt(N q^2) = {math.sqrt(N * 0.25):.1f}; a symmetric random +-d block of that "
        f"density has eigenvalues out to about 2 d sqrt(N q^2))"
    )


if __name__ == "__main__":
    main()
