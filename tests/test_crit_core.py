"""crit_core against independent oracles: brute-force triad enumeration, networkx's triad
census, eigenvalues of 2x2 blocks, and the mean-field Lyapunov exponent of random tanh nets."""

import itertools
import math

import networkx as nx
import numpy as np
import pytest
import torch

import crit_core as cc
from cleancrit import diagnostics as dg


def random_weights(N, density, seed, scale=1.0):
    """Weights whose |w| is either well above or well below the 0.05 edge threshold."""
    g = torch.Generator().manual_seed(seed)
    edge = torch.rand(N, N, generator=g) < density
    mag = torch.where(edge, 0.1 + 0.9 * torch.rand(N, N, generator=g), 0.01 * torch.rand(N, N, generator=g))
    sign = torch.where(torch.rand(N, N, generator=g) < 0.5, -1.0, 1.0)
    return (scale * mag * sign).double()


def brute_force_triads(adj):
    """Count 111U, 111D, 120U, 120D by enumerating every unordered triple (docs/METHOD.md §2 shapes)."""
    N = adj.shape[0]
    counts = dict.fromkeys(("111U", "111D", "120U", "120D"), 0)
    for triple in itertools.combinations(range(N), 3):
        for a, b in itertools.permutations(triple, 2):
            if a > b:
                continue  # each unordered mutual pair once
            c = next(x for x in triple if x not in (a, b))
            if not (adj[a, b] and adj[b, a]):
                continue
            # the edges between the mutual pair {a, b} and c
            ac, ca, bc, cb = adj[a, c], adj[c, a], adj[b, c], adj[c, b]
            for x, y, xc, cx, yc, cy in ((a, b, ac, ca, bc, cb), (b, a, bc, cb, ac, ca)):  # noqa: B007 (names for reading)
                if xc and not cx and not yc and not cy:
                    counts["111U"] += 1  # x<->y, x->c, y-c empty
                if cx and not xc and not yc and not cy:
                    counts["111D"] += 1  # x<->y, c->x, y-c empty
            if ac and bc and not ca and not cb:
                counts["120U"] += 1  # a<->b, a->c, b->c
            if ca and cb and not ac and not bc:
                counts["120D"] += 1  # a<->b, c->a, c->b
    return counts


@pytest.mark.parametrize("N,density,seed", [(7, 0.5, 0), (9, 0.4, 1), (12, 0.3, 2), (10, 0.6, 3)])
def test_counts_match_brute_force_and_networkx(N, density, seed):
    W = random_weights(N, density, seed)
    counts = cc.motif_counts(W, amp=1e6).numpy()  # amp large: the soft adjacency is hard
    adj = (W.abs() > 0.05).numpy() & ~np.eye(N, dtype=bool)
    brute = brute_force_triads(adj)
    expected = np.array([brute["111U"], brute["111D"], 2 * brute["120U"], 2 * brute["120D"]])
    np.testing.assert_allclose(counts, expected, atol=1e-6)
    G = nx.DiGraph()
    G.add_nodes_from(range(N))
    G.add_edges_from((i, j) for i in range(N) for j in range(N) if adj[i, j])
    census = nx.triadic_census(G)
    np.testing.assert_allclose(
        counts, [census["111U"], census["111D"], 2 * census["120U"], 2 * census["120D"]], atol=1e-6
    )
    assert expected.sum() > 0, "graph too sparse to test anything"
    props = cc.motif_proportions(W, amp=1e6).numpy()
    c3 = math.comb(N, 3)
    np.testing.assert_allclose(
        props, [census["111U"] / c3, census["111D"] / c3, census["120U"] / c3, census["120D"] / c3], atol=1e-9
    )


def test_table2_calibration_default_init():
    torch.manual_seed(0)
    W = cc.ResidualRNN(4, 512).W.detach()
    p = cc.motif_proportions(W).numpy()
    np.testing.assert_allclose(p, [0.0126, 0.0126, 0.0011, 0.0011], rtol=0.08)


def test_gradcheck_float64():
    W = (0.3 * torch.randn(6, 6, dtype=torch.float64)).requires_grad_()
    kw = dict(amp=20.0, bias=0.3)  # a sigmoid soft enough for finite differences
    assert torch.autograd.gradcheck(lambda w: cc.motif_counts(w, **kw), (W,))
    assert torch.autograd.gradcheck(lambda w: cc.motif_loss(w, 0.1, **kw), (W,))
    assert torch.autograd.gradcheck(lambda w: cc.criticality_terms(w, **kw), (W,))
    # L_crit holds the motif weights constant: its value is sum(Cri) / sum(Num), its gradient
    # that of the violation Q alone, here against finite differences with the weights frozen
    loss = cc.criticality_loss(W, **kw)
    torch.testing.assert_close(loss, cc.criticality_terms(W, **kw).sum() / cc.motif_counts(W, **kw).sum())
    (grad,) = torch.autograd.grad(loss, W)
    W_fixed = W.detach().clone()  # gradcheck perturbs W in place

    def frozen(w):  # the same loss with every motif weight computed from the fixed W
        A = cc.soft_adjacency(W_fixed, **kw)
        Ab = (1 - torch.eye(6, dtype=W.dtype)) - A
        W0, W1, W3 = Ab * Ab.T, A * Ab.T, A * A.T
        M = W1 @ W0 + W1.T @ W0 + W1 @ W1.T + W1.T @ W1
        return (cc.pair_violation(w) * W3 * M).sum() / (W3 * M).sum()

    assert torch.autograd.gradcheck(frozen, (W,))
    (expected,) = torch.autograd.grad(frozen(W), W)
    torch.testing.assert_close(grad, expected)
    cfg = cc.CritConfig(crit=True, lambda_crit=0.0, motif_amp=20.0, motif_bias=0.3)
    assert torch.autograd.gradcheck(lambda w: cc.regularizer_loss(w, cfg)[0], (W,))


def test_motif_loss_alone_moves_proportions_to_target():
    torch.manual_seed(0)
    W = torch.nn.Parameter(cc.ResidualRNN(2, 64).W.detach().clone())
    opt = torch.optim.Adam([W], lr=1e-3)
    for _ in range(400):
        opt.zero_grad()
        cc.motif_loss(W, 0.1).backward()
        opt.step()
    p = cc.motif_proportions(W.detach())
    assert torch.allclose(p, torch.full((4,), 0.1), atol=0.01), p


def test_criticality_loss_zero_exactly_on_critical_pairs():
    W = random_weights(10, 0.5, 4)
    d = -0.2 - 0.3 * torch.rand(10, dtype=torch.float64)  # negative self-weights
    W.diagonal().copy_(d)
    # make every pair critical: w_ij w_ji = w_ii w_jj, keeping i->j magnitudes as they were
    for i in range(10):
        for j in range(i + 1, 10):
            if W[i, j].abs() > 0.05:
                W[j, i] = d[i] * d[j] / W[i, j]
    hard = dict(amp=1e6)  # hardened adjacency: pairs below the threshold weigh exactly 0
    assert cc.motif_counts(W, **hard).sum() > 1.0
    assert cc.criticality_loss(W, **hard).item() < 1e-20
    i, j = torch.nonzero((W.abs() > 0.05) & (W.T.abs() > 0.05) & ~torch.eye(10, dtype=bool))[0]
    W[i, j] *= 1.5  # break one mutual pair
    assert cc.criticality_loss(W, **hard).item() > 1e-6


def test_theorem2_sign_decides_stability():
    """Theorem 2 on a pair with negative self-weights: its 2x2 block is stable iff
    w12 w21 < w11 w22, and crit_core.pair_violation is zero exactly on the boundary, where the
    block's largest real eigenvalue is 0 (the oracle: torch.linalg.eigvals)."""
    g = torch.Generator().manual_seed(5)
    checked = 0
    for _ in range(2000):
        w11, w22 = -(0.05 + torch.rand(2, generator=g)).double()
        w12, w21 = (2 * torch.rand(2, generator=g) - 1).double() * 2
        W = torch.stack([torch.stack([w11, w12]), torch.stack([w21, w22])])
        det_gap = (w12 * w21 - w11 * w22).item()
        assert cc.pair_violation(W)[0, 1].item() == pytest.approx(det_gap**2, rel=1e-12, abs=1e-15)
        if abs(det_gap) < 1e-6 or abs(w21) < 1e-3:
            continue
        stable = torch.linalg.eigvals(W).real.max().item() < 0
        assert stable == (det_gap < 0), (w11, w12, w21, w22)
        W[0, 1] = w11 * w22 / w21  # onto the boundary w12 w21 = w11 w22
        assert cc.pair_violation(W)[0, 1].item() < 1e-24
        assert abs(torch.linalg.eigvals(W).real.max().item()) < 1e-9
        checked += 1
    assert checked > 1500


def tanh_rnn_exponent(g, N=400, T=300, seed=0):
    gen = torch.Generator().manual_seed(seed)
    W = torch.randn(N, N, generator=gen, dtype=torch.float64) * g / math.sqrt(N)
    h = torch.randn(8, N, generator=gen, dtype=torch.float64)
    preacts = []
    for _ in range(T + 200):  # first 200 steps: settle onto the attractor
        a = h @ W.T
        h = torch.tanh(a)
        preacts.append(a)
    return dg.lyapunov_exponent(W, torch.stack(preacts[200:]), cell="tanh")["lyapunov_max"], W


def test_lyapunov_reference_values():
    lam, W = tanh_rnn_exponent(0.5)
    assert abs(lam - math.log(0.5)) < 0.05
    assert abs(lam - math.log(cc.spectral_radius(W))) < 0.05
    lam1, _ = tanh_rnn_exponent(1.0)
    assert abs(lam1) < 0.05
    lam2, _ = tanh_rnn_exponent(2.0)
    assert 0.08 < lam2 < 0.25  # mean field: about +0.15


def test_lyapunov_residual_linear_regime():
    # Far below saturation the residual step is linear, J = I + W: the exponent is
    # log rho(I + W) for a (nearly) normal W; use a symmetric W so that holds exactly.
    gen = torch.Generator().manual_seed(1)
    A = torch.randn(50, 50, generator=gen, dtype=torch.float64) * 0.05
    W = (A + A.T) / 2
    preact = torch.zeros(400, 2, 50, dtype=torch.float64)  # tanh'(0) = 1
    lam = dg.lyapunov_exponent(W, preact)["lyapunov_max"]
    assert abs(lam - math.log(cc.spectral_radius(torch.eye(50, dtype=torch.float64) + W))) < 0.02


def test_residual_state_settles_linear_in_the_input():
    # With w_ii = -1 the fixed point of h = h + tanh(W h + u) solves W h + u = 0, i.e.
    # h = (I - offdiag W)^-1 u: linear in the drive u = U x + b however large u is (docs/METHOD.md §1)
    torch.manual_seed(0)
    core = cc.ResidualRNN(3, 16, self_weight=-1.0).double()
    x = 3.0 * torch.randn(1, 2, 3, dtype=torch.float64).expand(300, 2, 3)  # held for 300 steps
    with torch.no_grad():
        h = core(x, torch.zeros(2, 16, dtype=torch.float64)).last
        off = core.W - torch.diag(torch.diagonal(core.W))
        u = x[0] @ core.weight_ih.T + core.bias
        fixed = torch.linalg.solve(torch.eye(16, dtype=torch.float64) - off, u.T).T
    assert u.abs().max() > 1.5  # a drive that tanh(u) would bend
    torch.testing.assert_close(h, fixed)


def test_core_resets_and_shapes():
    core = cc.ResidualRNN(3, 16)
    x = torch.randn(5, 2, 3)
    starts = torch.zeros(5, 2)
    starts[2, 1] = 1
    result = core(x, torch.ones(2, 16), starts)
    out, h = result.states, result.last
    assert out.shape == (5, 2, 16) and torch.equal(out[-1], h)
    fresh = core(x[2:, 1:], torch.zeros(1, 16)).states  # env 1 restarted at t = 2 from zeros
    torch.testing.assert_close(out[2:, 1:], fresh)
    torch.testing.assert_close(
        out[1, 0], out[0, 0] + torch.tanh(out[0, 0] @ core.W.T + x[1, 0] @ core.weight_ih.T + core.bias)
    )


def test_inits():
    N = 256
    mf = cc.ResidualRNN(3, N, init="meanfield").W
    assert abs(mf.std().item() * math.sqrt(N) - 1.0) < 0.05
    esn = cc.ResidualRNN(3, N, init="esn", esn_radius=0.9, self_weight=-1.0)
    eye = torch.eye(N)
    assert abs(cc.spectral_radius(eye + esn.W) - 0.9) < 1e-4  # the residual map's Jacobian
    assert not any(p.requires_grad for p in esn.parameters())
    esn_half = cc.ResidualRNN(3, 64, init="esn", esn_radius=0.9, self_weight=-0.8)  # bisection
    assert abs(cc.spectral_radius(torch.eye(64) + esn_half.W) - 0.9) < 1e-3
    assert torch.allclose(esn_half.W.diagonal(), torch.full((64,), -0.8))
    esn_tanh = cc.ResidualRNN(3, N, init="esn", cell="tanh", esn_radius=1.0)
    assert abs(cc.spectral_radius(esn_tanh.W) - 1.0) < 1e-4
    with pytest.raises(ValueError, match="unreachable"):
        cc.ResidualRNN(3, 64, init="esn", esn_radius=0.9)  # rho(I + dt W) > 1 without a leak
    with pytest.raises(ValueError, match="unknown init"):
        cc.ResidualRNN(3, N, init="orthogonalish")
    # input weights: nn.Linear's fan-in bound, or PyTorch's RNN init (the paper's), 1/sqrt(N)
    fan_in, rnn = cc.ResidualRNN(4, N).weight_ih, cc.ResidualRNN(4, N, input_init="rnn").weight_ih
    assert 0.45 < fan_in.abs().max().item() <= 0.5
    assert 0.9 / math.sqrt(N) < rnn.abs().max().item() <= 1 / math.sqrt(N)


def test_scatter_and_diagnostics():
    W = random_weights(30, 0.4, 6).float()
    x, y = dg.motif_scatter(W)
    assert len(x) == len(y) > 0
    d = dg.diagnostics(W, cc.CritConfig(), preact=torch.zeros(10, 2, 30), hidden=torch.ones(10, 2, 30))
    for key in (
        "p4",
        "p10",
        "num9",
        "motif_loss",
        "criticality_loss",
        "mean_violation",
        "rho_I_plus_dtW",
        "max_re_eig_W",
        "rho_W",
        "lyapunov_max",
        "rho_J_traj",
        "hidden_rms",
    ):
        assert math.isfinite(d[key]), key
    assert d["hidden_rms"] == pytest.approx(1.0)


def test_variant_names():
    assert cc.variant_name(cc.CritConfig()) == "vanilla"
    assert cc.variant_name(cc.CritConfig(crit=True)) == "motif+criticality"
    assert cc.variant_name(cc.CritConfig(crit=True, lambda_crit=0)) == "motif"
    assert cc.variant_name(cc.CritConfig(crit=True, lambda_motif=0)) == "criticality"
    assert cc.variant_name(cc.CritConfig(crit=True, crit_grad="eq18")) == "eq18"
    assert cc.variant_name(cc.CritConfig(crit=True, crit_grad="eq18", lambda_motif=0)) == "criticality_eq18"
    assert cc.variant_name(cc.CritConfig(crit=True, crit_grad="eq18", lambda_crit=0)) == "motif"
    assert cc.variant_name(cc.CritConfig(crit=True, crit_mode="mutual")) == "mutual"


# ---------------------------------------------------------------------------------------------
# Criticality terms, both L_crit forms, the lazy scale and the spectral diagnostics against
# independent oracles: an enumeration of ordered triples, and matrices of known spectrum.


def brute_force_criticality(W):
    """(Num_k, Cri_k) for k = 4, 5, 9, 10 by enumerating ordered triples (i, j, c) of a hardened
    adjacency (edge i->j where |w_ij| > 0.05): i<->j is the mutual pair, c the third node, and
    Cri adds the pair's Theorem-2 violation (w_ij w_ji - w_ii w_jj)^2 once per motif."""
    N = W.shape[0]
    a = (W.abs() > 0.05).numpy() & ~np.eye(N, dtype=bool)
    w = W.numpy()
    num, cri = np.zeros(4), np.zeros(4)
    for i, j, c in itertools.permutations(range(N), 3):
        if not (a[i, j] and a[j, i]):
            continue
        only_ic, only_ci = a[i, c] and not a[c, i], a[c, i] and not a[i, c]
        only_jc, only_cj = a[j, c] and not a[c, j], a[c, j] and not a[j, c]
        none_jc = not a[j, c] and not a[c, j]
        motifs = (
            only_ic and none_jc,  # 4: i->c, j-c empty (111U)
            only_ci and none_jc,  # 5: c->i, j-c empty (111D)
            only_ic and only_jc,  # 9: i->c, j->c (120U)
            only_ci and only_cj,
        )  # 10: c->i, c->j (120D)
        violation = (w[i, j] * w[j, i] - w[i, i] * w[j, j]) ** 2
        for k, present in enumerate(motifs):
            num[k] += present
            cri[k] += present * violation
    return num, cri


def weights_with_self_loops(N, density, seed):
    W = random_weights(N, density, seed)
    W.diagonal().copy_(-0.1 - 0.5 * torch.rand(N, generator=torch.Generator().manual_seed(seed), dtype=W.dtype))
    return W


@pytest.mark.parametrize("N,density,seed", [(8, 0.5, 11), (11, 0.4, 10), (12, 0.35, 10)])
def test_criticality_terms_and_both_forms_match_brute_force(N, density, seed):
    W = weights_with_self_loops(N, density, seed)
    hard = dict(amp=1e6)
    num, cri = brute_force_criticality(W)
    assert (num > 0).all(), "every motif must occur for the test to mean something"
    np.testing.assert_allclose(cc.motif_counts(W, **hard).numpy(), num, atol=1e-6)
    np.testing.assert_allclose(cc.criticality_terms(W, **hard).numpy(), cri, rtol=1e-9, atol=1e-12)
    c3 = math.comb(N, 3)
    assert cc.criticality_loss(W, **hard, form="eq18").item() == pytest.approx(cri.sum() / c3, rel=1e-9)
    assert cc.criticality_loss(W, **hard, form="values").item() == pytest.approx(cri.sum() / num.sum(), rel=1e-9)
    cfg = cc.CritConfig(crit=True, motif_amp=1e6)
    _, stats = cc.regularizer_loss(W, cfg)
    assert stats["mean_violation"].item() == pytest.approx(cri.sum() / num.sum(), rel=1e-9)
    for form in cc.CRIT_GRADS:  # the regularizer's criticality term is the chosen form
        _, stats = cc.regularizer_loss(W, cc.CritConfig(crit=True, motif_amp=1e6, crit_grad=form))
        expected = cri.sum() / (c3 if form == "eq18" else num.sum())
        assert stats["criticality_loss"].item() == pytest.approx(expected, rel=1e-9)


def test_gradcheck_both_crit_forms():
    W = (0.3 * torch.randn(6, 6, dtype=torch.float64, generator=torch.Generator().manual_seed(3))).requires_grad_()
    kw = dict(amp=20.0, bias=0.3)
    # eq18 is differentiated through everything: its gradient is the full one. (The values
    # form's gradient, with the motif weights frozen, is checked in test_gradcheck_float64.)
    assert torch.autograd.gradcheck(lambda w: cc.criticality_loss(w, **kw, form="eq18"), (W,))
    cfg = cc.CritConfig(crit=True, lambda_motif=0.5, crit_grad="eq18", motif_amp=20.0, motif_bias=0.3)
    assert torch.autograd.gradcheck(lambda w: cc.regularizer_loss(w, cfg)[0], (W,))
    # eq18 differentiates through the motif weights too: its gradient is not the values form's
    # (the violation alone) rescaled
    (g18,) = torch.autograd.grad(cc.criticality_loss(W, **kw, form="eq18"), W)
    (gv,) = torch.autograd.grad(cc.criticality_loss(W, **kw, form="values"), W)
    ratio = cc.motif_counts(W, **kw).sum().item() / math.comb(6, 3)
    assert (g18 - ratio * gv).abs().max() > 1e-3 * g18.abs().max()


def test_lazy_scale_is_exact():
    W = weights_with_self_loops(20, 0.4, 13).requires_grad_()
    cfg = cc.CritConfig(crit=True, lambda_motif=2.0, lambda_crit=3.0)
    loss1, stats1 = cc.regularizer_loss(W, cfg)
    loss7, stats7 = cc.regularizer_loss(W, cfg, scale=7.0)
    assert loss7.item() == pytest.approx(7.0 * loss1.item(), rel=1e-12)
    expected = 2.0 * stats1["motif_loss"] + 3.0 * stats1["criticality_loss"]
    assert loss1.item() == pytest.approx(expected.item(), rel=1e-12)
    (g1,) = torch.autograd.grad(loss1, W)
    (g7,) = torch.autograd.grad(loss7, W)
    torch.testing.assert_close(g7, 7.0 * g1)
    torch.testing.assert_close(stats7["proportions"], stats1["proportions"])  # statistics unscaled


def matrix_with_spectrum(seed=0):
    """A non-normal 6x6 real matrix with eigenvalues -0.5, 0.3, 0.1 +- 1.2i, -0.7 +- 0.4i."""
    blocks = torch.zeros(6, 6, dtype=torch.float64)
    blocks[0, 0], blocks[1, 1] = -0.5, 0.3
    for k, (re, im) in ((2, (0.1, 1.2)), (4, (-0.7, 0.4))):
        blocks[k : k + 2, k : k + 2] = torch.tensor([[re, im], [-im, re]], dtype=torch.float64)
    P = torch.eye(6, dtype=torch.float64) + 0.3 * torch.randn(
        6, 6, generator=torch.Generator().manual_seed(seed), dtype=torch.float64
    )
    return P @ blocks @ torch.linalg.inv(P), [
        -0.5,
        0.3,
        complex(0.1, 1.2),
        complex(0.1, -1.2),
        complex(-0.7, 0.4),
        complex(-0.7, -0.4),
    ]


@pytest.mark.parametrize("dt", [1.0, 0.5, 0.1])
def test_spectrum_stats_on_a_known_spectrum(dt):
    W, eigs = matrix_with_spectrum()
    s = dg.spectrum_stats(W, dt=dt)
    assert s["max_re_eig_W"] == pytest.approx(0.3, abs=1e-9)
    assert s["rho_W"] == pytest.approx(max(abs(e) for e in eigs), abs=1e-9)
    assert s["rho_I_plus_dtW"] == pytest.approx(max(abs(1 + dt * e) for e in eigs), abs=1e-9)


@pytest.mark.parametrize("dt", [1.0, 0.5])
def test_lyapunov_uses_dt(dt):
    # Linear regime (tanh' = 1): J = I + dt W; for a symmetric W the exponent is log rho(I + dt W).
    gen = torch.Generator().manual_seed(2)
    A = torch.randn(40, 40, generator=gen, dtype=torch.float64) * 0.08
    W = (A + A.T) / 2 - 0.2 * torch.eye(40, dtype=torch.float64)
    preact = torch.zeros(400, 2, 40, dtype=torch.float64)
    lam = dg.lyapunov_exponent(W, preact, dt=dt)["lyapunov_max"]
    eig = torch.linalg.eigvalsh(W)
    assert lam == pytest.approx(math.log((1 + dt * eig).abs().max().item()), abs=0.02)
    rho = dg.lyapunov_exponent(W, preact, dt=dt)["rho_J_traj"]  # single precision
    assert rho == pytest.approx((1 + dt * eig).abs().max().item(), abs=1e-5)


def test_motif_scatter_values():
    W = weights_with_self_loops(12, 0.4, 14).float()
    x, y = dg.motif_scatter(W, amp=1e6)
    a = (W.abs() > 0.05).numpy() & ~np.eye(12, dtype=bool)
    expected = []
    for i, j in itertools.combinations(range(12), 2):  # pairs of at least one critical motif
        if not (a[i, j] and a[j, i]):
            continue
        in_motif = False
        for c in set(range(12)) - {i, j}:
            for p, q in ((i, j), (j, i)):  # p the pair's end that c attaches to (or both)
                only_pc, only_cp = a[p, c] and not a[c, p], a[c, p] and not a[p, c]
                only_qc, only_cq = a[q, c] and not a[c, q], a[c, q] and not a[q, c]
                none_qc = not a[q, c] and not a[c, q]
                in_motif |= (only_pc or only_cp) and none_qc or (only_pc and only_qc) or (only_cp and only_cq)
        if in_motif:
            expected.append((W[i, j].item() * W[j, i].item(), W[i, i].item() * W[j, j].item()))
    assert len(expected) > 3
    got = sorted(zip(x.tolist(), y.tolist()))
    np.testing.assert_allclose(np.array(got), np.array(sorted(expected)), rtol=1e-6)
    # the logged share of those pairs in Fig. 5's quadrants I and III
    share = np.mean([(a > 0) == (b > 0) for a, b in expected])
    assert 0 < share < 1
    assert dg.diagnostics(W, cc.CritConfig(motif_amp=1e6))["scatter_q13"] == pytest.approx(share)


def test_regularizer_optimizers():
    """'shared' adds the scaled regularizer's gradient to W.grad before the RL step; 'sgd' moves
    W by exactly -reg_sgd_lr * reg_every * grad after it; 'separate' takes an Adam step (about
    up to the learning rate per weight); nothing happens off the reg_every grid or without --crit."""
    W0 = weights_with_self_loops(16, 0.4, 15).float()
    cfg = dict(crit=True, lambda_motif=1.0, lambda_crit=1.0, reg_every=3)
    Wg = W0.clone().requires_grad_()
    (grad,) = torch.autograd.grad(cc.regularizer_loss(Wg, cc.CritConfig(**cfg))[0], Wg)
    assert grad.abs().max() > 0

    W = torch.nn.Parameter(W0.clone())
    reg = cc.Regularizer(W, cc.CritConfig(**cfg, reg_optimizer="sgd", reg_sgd_lr=0.01), lr=1.0)
    reg.before_step(0)
    assert W.grad is None  # sgd acts after the RL step only
    reg.after_step(1)  # off the grid
    assert torch.equal(W.detach(), W0) and reg.stats is None
    reg.after_step(3)
    torch.testing.assert_close(W.detach(), W0 - 0.01 * 3 * grad)
    assert set(reg.stats) >= {"proportions", "mean_violation"}

    W = torch.nn.Parameter(W0.clone())
    reg = cc.Regularizer(W, cc.CritConfig(**cfg), lr=1.0)
    assert reg.optimizer is None
    W.grad = torch.ones_like(W)  # the RL gradient
    reg.before_step(6)
    torch.testing.assert_close(W.grad, 1.0 + 3 * grad)
    reg.after_step(6)
    torch.testing.assert_close(W.grad, 1.0 + 3 * grad)  # nothing more after the step

    W = torch.nn.Parameter(W0.clone())
    reg = cc.Regularizer(W, cc.CritConfig(**cfg, reg_optimizer="separate"), lr=1e-3)
    reg.after_step(0)
    g = 3 * grad  # Adam's first step: -lr * g / (|g| + eps), eps = 1e-5
    torch.testing.assert_close(W.detach(), W0 - 1e-3 * g / (g.abs() + 1e-5))

    W = torch.nn.Parameter(W0.clone())
    reg = cc.Regularizer(W, cc.CritConfig(**(cfg | dict(crit=False)), reg_optimizer="sgd"), lr=1.0)
    reg.before_step(0)
    reg.after_step(0)
    assert reg.optimizer is None and torch.equal(W.detach(), W0)


# ---------------------------------------------------------------------------------------------
# The global mode (--crit-mode lyapunov): the differentiable exponent and its loss.


def test_lyapunov_estimate_agrees_with_the_diagnostic():
    gen = torch.Generator().manual_seed(0)
    W = torch.randn(200, 200, generator=gen, dtype=torch.float64) * 0.5 / math.sqrt(200)
    h = torch.randn(8, 200, generator=gen, dtype=torch.float64)
    preacts = []
    for _ in range(400):
        a = h @ W.T
        h = torch.tanh(a)
        preacts.append(a)
    preact = torch.stack(preacts[100:])
    one = cc.lyapunov_estimate(W, preact, cell="tanh")
    assert one.item() == pytest.approx(dg.lyapunov_exponent(W, preact, cell="tanh")["lyapunov_max"], abs=1e-12)
    assert abs(one.item() - math.log(0.5)) < 0.05  # about ln g below g = 1
    # several vectors renormalised by QR: the leading exponent is the same
    three = cc.lyapunov_estimate(W, preact, cell="tanh", vectors=3)
    assert three.item() == pytest.approx(one.item(), abs=0.01)


def test_lyapunov_estimate_gradcheck():
    gen = torch.Generator().manual_seed(4)
    W = (0.6 * torch.randn(5, 5, generator=gen, dtype=torch.float64)).requires_grad_()
    h0 = torch.randn(2, 5, generator=gen, dtype=torch.float64)
    x = torch.randn(6, 2, 5, generator=gen, dtype=torch.float64)

    def exponent(w, vectors):  # the trajectory itself depends on W: the gates carry gradient
        h, preacts = h0, []
        for t in range(6):
            a = h @ w.T + x[t]
            h = h + 0.5 * torch.tanh(a)
            preacts.append(a)
        return cc.lyapunov_estimate(w, torch.stack(preacts), dt=0.5, vectors=vectors)

    for vectors in (1, 2):
        assert torch.autograd.gradcheck(lambda w: exponent(w, vectors), (W,))  # noqa: B023


def chaotic_residual_trace(N=40, T=96, B=3, gain=1.6, seed=0):
    """W and the pre-activations of a chaotic residual core driven by noise (dt = 0.5)."""
    gen = torch.Generator().manual_seed(seed)
    W = torch.randn(N, N, generator=gen, dtype=torch.float64) * gain / math.sqrt(N) - 0.5 * torch.eye(N)
    h, preacts = torch.zeros(B, N, dtype=torch.float64), []
    for _ in range(T):
        a = h @ W.T + 0.3 * torch.randn(B, N, generator=gen, dtype=torch.float64)
        h = h + 0.5 * torch.tanh(a)
        preacts.append(a)
    return W, torch.stack(preacts)


def test_windows_from_carried_tangent_vectors_read_the_long_run_exponent():
    # Benettin's log growth is a sum over steps: windows that start from the vectors carried
    # along the whole trajectory must average to the long-run estimate exactly, and windows
    # from the random start do not (the vector has not aligned yet)
    W, preact = chaotic_residual_trace()
    T, B, N = preact.shape
    L = 16
    long_run = cc.lyapunov_estimate(W, preact, dt=0.5).item()
    starts, last = cc.tangent_vectors(W, preact, L, dt=0.5)
    assert starts.shape == (T // L, B, N, 1) and last.shape == (B, N, 1)
    windows = preact.reshape(T // L, L, B, N).transpose(0, 1).reshape(L, -1, N)  # chunk c, trajectory b
    carried = cc.lyapunov_estimate(W, windows, dt=0.5, start=starts.reshape(-1, N, 1)).item()
    assert carried == pytest.approx(long_run, abs=1e-10)
    assert abs(cc.lyapunov_estimate(W, windows, dt=0.5).item() - long_run) > 0.005
    # the vector after the last step continues the trajectory: two halves carried = the whole
    half = T // 2
    _, mid = cc.tangent_vectors(W, preact[:half], L, dt=0.5)
    second = cc.lyapunov_estimate(W, preact[half:], dt=0.5, start=mid).item()
    first = cc.lyapunov_estimate(W, preact[:half], dt=0.5).item()
    assert (first + second) / 2 == pytest.approx(long_run, abs=1e-10)


def test_lyapunov_burn_in_turns_the_vector_without_counting_or_gradient():
    W, preact = chaotic_residual_trace(T=24)
    b = 8
    _, turned = cc.tangent_vectors(W, preact[:b], 1, dt=0.5)
    expected = cc.lyapunov_estimate(W, preact[b:], dt=0.5, start=turned).item()
    x = preact.clone().requires_grad_()
    est = cc.lyapunov_estimate(W, x, dt=0.5, burn_in=b)
    assert est.item() == pytest.approx(expected, abs=1e-12)
    est.backward()
    assert x.grad[:b].abs().max().item() == 0.0 and x.grad[b:].abs().max().item() > 0.0
    with pytest.raises(ValueError, match="burn_in"):
        cc.lyapunov_estimate(W, preact, burn_in=24)


def core_trace(core, seed, T=30, burn=20, B=4):
    """A tanh core's trace (pre-activations, states before each step) on its attractor."""
    h = torch.randn(B, core.hidden_size, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)
    x = torch.zeros(burn + T, B, 1, dtype=torch.float64)
    with torch.no_grad():
        h = core(x[:burn], h).last
    return core(x[burn:], h, return_trace=True).trace


@pytest.mark.parametrize("gain,start", [(0.6, -0.5), (3.5, 0.3)])
def test_lyapunov_loss_moves_the_exponent_to_the_edge(gain, start):
    """350 Adam steps of the Lyapunov loss alone take a random tanh core (N = 48) from an
    exponent near `start` to within 0.05 of the target 0, measured by the diagnostic on a long
    trajectory of its own. Each step's estimate reads 16 short windows, so at a constant step
    size the exponent keeps wandering by about 0.1 around the target (where it stood after 200
    steps depended on the CPU's float rounding); the last 100 steps are 10x smaller."""
    torch.manual_seed(0)
    core = cc.ResidualRNN(1, 48, cell="tanh").double()
    with torch.no_grad():
        core.weight_hh.normal_(0.0, gain / math.sqrt(48))
        core.bias.zero_()
    measure = lambda: dg.lyapunov_exponent(core.W, core_trace(core, 99, T=300, B=8)[0], cell="tanh")["lyapunov_max"]  # noqa: E731
    assert abs(measure() - start) < 0.1
    reg = cc.Regularizer(core.W, cc.CritConfig(crit=True, crit_mode="lyapunov", reg_every=1), lr=0.0, cell="tanh")
    assert reg.optimizer is None and reg.lyapunov_loss(core_trace(core, 0), 0).item() > 0.0
    opt = torch.optim.Adam([core.W], lr=1e-2)
    for step in range(350):
        if step == 250:
            opt.param_groups[0]["lr"] = 1e-3
        opt.zero_grad()
        reg.lyapunov_loss(core_trace(core, step, B=16), step).backward()
        opt.step()
    assert abs(measure()) < 0.05
    assert set(reg.stats) == {"lyap_estimate", "lyap_loss"}


def test_lyapunov_mode_settings():
    assert cc.variant_name(cc.CritConfig(crit=True, crit_mode="lyapunov")) == "lyapunov"
    with pytest.raises(ValueError, match="needs --reg-optimizer shared"):
        cc.validate_config(cc.CritConfig(crit=True, crit_mode="lyapunov", reg_optimizer="sgd"))
    W = torch.nn.Parameter(torch.randn(8, 8))
    reg = cc.Regularizer(W, cc.CritConfig(crit=True, crit_mode="lyapunov", reg_every=2), lr=1.0)
    trace = (torch.randn(3, 2, 8), torch.randn(3, 2, 8))
    assert reg.lyapunov_loss(trace, 1) is None  # off the reg_every grid
    reg.before_step(0)
    reg.after_step(0)
    assert W.grad is None  # the motif regularizer is off in this mode
    cfg = cc.CritConfig(crit=True, crit_mode="lyapunov", reg_every=2, lambda_lyap=3.0, lyap_target=-0.05)
    loss = cc.Regularizer(W, cfg, lr=1.0).lyapunov_loss(trace, 4)
    lam = cc.lyapunov_estimate(W, trace[0]).item()
    assert loss.item() == pytest.approx(2 * 3.0 * (lam + 0.05) ** 2, rel=1e-5)


def test_lyapunov_loss_gradient_is_the_one_step_one():
    """The loss's gradient is that of lambda (estimate(W, W h_prev + drive) - target)^2 with the
    states h_prev held fixed: through J_t's W and through the gates' dependence on W."""
    gen = torch.Generator().manual_seed(6)
    W = torch.nn.Parameter(0.4 * torch.randn(6, 6, generator=gen, dtype=torch.float64))
    prev = torch.randn(5, 3, 6, generator=gen, dtype=torch.float64)
    drive = 0.3 * torch.randn(5, 3, 6, generator=gen, dtype=torch.float64)
    cfg = cc.CritConfig(crit=True, crit_mode="lyapunov", reg_every=1, lambda_lyap=2.0, lyap_target=0.1)
    loss = cc.Regularizer(W, cfg, lr=1.0, dt=0.5).lyapunov_loss((prev @ W.T + drive, prev), 0)
    (got,) = torch.autograd.grad(loss, W)
    expected_loss = 2.0 * (cc.lyapunov_estimate(W, prev @ W.T + drive, dt=0.5) - 0.1) ** 2
    (expected,) = torch.autograd.grad(expected_loss, W)
    torch.testing.assert_close(loss, expected_loss)
    torch.testing.assert_close(got, expected)


@pytest.mark.parametrize("cell", ["residual", "tanh"])
def test_unroll_backward_matches_autograd_through_the_loop(cell):
    """ResidualRNN's hand-written backward through time against autograd through the plain
    loop (the oracle: the loop's own ops, differentiated by torch), in float64 with resets,
    a non-zero start state and gradients from every state; and a finite-difference gradcheck."""
    torch.manual_seed(3)
    core = cc.ResidualRNN(3, 12, dt=0.5, cell=cell, self_weight=-1.0 if cell == "residual" else None).double()
    x, h0 = torch.randn(6, 4, 3, dtype=torch.float64), torch.randn(4, 12, dtype=torch.float64, requires_grad=True)
    starts = torch.zeros(6, 4, dtype=torch.float64)
    starts[3, 1] = starts[0, 2] = 1.0
    weights = torch.randn(6, 4, 12, dtype=torch.float64)

    def grads(use_loop):
        core.zero_grad()
        h0.grad = None
        out = core(x, h0, starts, return_preact=use_loop)  # pre-activations asked: the plain loop
        ((out.states * weights).sum() + out.last.square().sum()).backward()
        return [p.grad.clone() for p in core.parameters()] + [h0.grad.clone()]

    for fused, loop in zip(grads(False), grads(True)):
        assert torch.allclose(fused, loop, rtol=1e-12, atol=1e-12)
    for s in (starts, None):  # the fused forward (gradient on) gives the loop's states bit for bit
        with torch.no_grad():
            loop_states = core(x, h0, s).states
        assert torch.equal(core(x, h0, s).states.detach(), loop_states)
    with torch.no_grad():
        loop_trace = core(x, h0, starts, return_trace=True).trace  # no gradient: the plain loop
    fused_trace = core(x, h0, starts, return_trace=True).trace  # the Lyapunov mode's trace, fused
    assert all(torch.equal(f, l) and not f.requires_grad for f, l in zip(fused_trace, loop_trace))
    # pre-activations a head reads (PPO's --readout update) keep their gradient, trace or not
    assert core(x, h0, starts, return_preact=True, return_trace=True).preact.requires_grad
    keep = (1 - starts).unsqueeze(-1)
    drive = torch.randn(6, 4, 12, dtype=torch.float64, requires_grad=True)
    W = core.weight_hh.detach().clone().requires_grad_(True)
    assert torch.autograd.gradcheck(
        lambda d, h, w: cc._Unroll.apply(d, h, w, keep, 0.5, cell == "residual"), (drive, h0, W)
    )


def test_mutual_pair_penalty_against_a_loop_over_pairs():
    W = random_weights(9, 0.4, seed=3)
    brute = sum(abs(W[i, j] * W[j, i]) for i in range(9) for j in range(9) if i != j) / (9 * 8)
    assert cc.mutual_pair_penalty(W).item() == pytest.approx(brute.item(), rel=1e-12)
    # it prunes mutual pairs only: a weight whose partner is zero feels no pull
    W = W.triu(1) + torch.diag(torch.full((9,), -1.0, dtype=W.dtype))
    W[2, 1] = 0.3  # one mutual pair, (1, 2)
    W.requires_grad_(True)
    cfg = cc.CritConfig(crit=True, crit_mode="mutual", lambda_mutual=2.0)
    cc.regularizer_loss(W, cfg, scale=3.0)[0].backward()
    moved = torch.nonzero(W.grad).tolist()
    assert sorted(moved) == [[1, 2], [2, 1]]
    # the pair appears twice in the mean over ordered pairs (i, j) and (j, i)
    assert W.grad[1, 2].item() == pytest.approx(3.0 * 2.0 * 2 * 0.3 * math.copysign(1, W[1, 2].item()) / 72)
