"""crit_core: the criticality regularizer for recurrent policies, in one file.

The method (Wang et al., "critical-state recurrent policies"; every equation and choice in docs/METHOD.md),
in reading order:

1. The policy's memory is a residual RNN, an Euler step of dh/dt = tanh(W h + U x + b):
       h[t+1] = h[t] + dt * tanh(W h[t] + U x[t+1] + b)
   ``W[i, j]`` multiplies ``h[j]`` into unit ``i`` (PyTorch's layout); every formula below
   uses W as stored, no transpose.
2. A soft adjacency ``A = S * sigmoid(amp * (W**2 - bias**2))`` (S = 1 - I) reads ``A[i, j]``
   as an edge i->j. From A and its complement we count, with four N x N matrix products,
   four three-node motifs (triads 111U, 111D, 120U, 120D) that contain a mutual pair i<->j.
   ``motif_loss`` pushes their proportions to a target (0.1 each by default).
3. Theorem 2: with negative self-weights, the 2x2 block of a mutual pair is at the edge of
   stability exactly when ``w_ij w_ji = w_ii w_jj``. ``criticality_loss`` is the squared
   violation of that identity, weighted by how many critical motifs each pair sits in.
4. Algorithm 1: ``CritConfig`` (every setting a CLI flag), ``regularizer_loss`` (the term added
   to the RL loss) and ``Regularizer`` (how a training loop applies it, with its optimiser).
5. The global mode (``--crit-mode lyapunov``): the largest Lyapunov exponent of the whole core,
   estimated differentiably along real trajectories, pushed to a target.
6. The speed path: the core's loop as one autograd node with a hand-written backward.

The diagnostics that are not a loss (spectra, the exponent in float64, the Fig. 5 scatter) are
in ``cleancrit/diagnostics.py``. Only torch is needed, so this file can be copied into any
codebase.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import torch
from torch import nn

MOTIF_IDS = (4, 5, 9, 10)
"""The paper's motif numbers, in the order of every length-4 tensor returned here."""

INITS = ("default", "meanfield", "esn")
CELLS = ("residual", "tanh")
INPUT_INITS = ("fan_in", "rnn")
CRIT_GRADS = ("values", "eq18")
CRIT_MODES = ("motif", "lyapunov", "mutual")
REG_OPTIMIZERS = ("shared", "separate", "sgd")


# --------------------------------------------------------------------------------------
# 1. The recurrent core
# --------------------------------------------------------------------------------------
class CoreOutput(NamedTuple):
    """What ``ResidualRNN.forward`` returns; the fields not asked for are None."""

    states: torch.Tensor
    """[T, B, N]: the state after each step"""
    last: torch.Tensor
    """[B, N]: the state after the last step"""
    preact: torch.Tensor | None = None
    """[T, B, N]: the pre-activations W h + U x + b (``return_preact`` or ``return_trace``)"""
    prev: torch.Tensor | None = None
    """[T, B, N]: the state each step started from (``return_trace``)"""

    @property
    def trace(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(pre-activations, the state each step started from): what
        ``Regularizer.lyapunov_loss`` reads."""
        return self.preact, self.prev


class ResidualRNN(nn.Module):
    """Batched recurrent core ``h' = h + dt * tanh(W h + U x + b)`` (paper Eq. 3-4).

    ``cell="tanh"`` gives the plain ``h' = tanh(W h + U x + b)`` for comparison only.
    Inits (docs/METHOD.md §1):
      * ``default``: PyTorch's RNN init for W and b, U(-1/sqrt(N), 1/sqrt(N)); the input
        weights U(-1/sqrt(input_size), 1/sqrt(input_size)) as nn.Linear's
        (``input_init="fan_in"``) or PyTorch's RNN init U(-1/sqrt(N), 1/sqrt(N)) (``"rnn"``).
      * ``meanfield``: W ~ N(0, g^2/N) with g = ``gain`` (1.0, the edge of chaos of a
        random tanh network); U and b as in ``default``.
      * ``esn``: echo state network. W and U random and frozen (only the heads train); W's
        off-diagonal part is scaled so that the map's Jacobian at h = 0 has spectral radius
        ``esn_radius``: rho(W) for the ``tanh`` cell, rho(I + dt W) for the residual cell
        (reachable only when the diagonal damps the identity, e.g. ``self_weight = -1/dt``,
        where I + dt W = dt * offdiag(W); otherwise found by bisection, or refused).
    ``self_weight`` (optional) overwrites W's diagonal after the init. Theorem 2 assumes
    negative self-weights, and with PyTorch's init alone the residual map I + W has
    rho ~ 1.6: the state drifts and saturates. The diagonal is not part of the motif graph.
    """

    def __init__(
        self,
        input_size: int,
        hidden_size: int = 512,
        *,
        dt: float = 1.0,
        init: str = "default",
        cell: str = "residual",
        gain: float = 1.0,
        esn_radius: float = 1.0,
        self_weight: float | None = None,
        input_init: str = "fan_in",
    ):
        super().__init__()
        if init not in INITS:
            raise ValueError(f"unknown init {init!r}; choose one of {INITS}")
        if cell not in CELLS:
            raise ValueError(f"unknown cell {cell!r}; choose one of {CELLS}")
        if input_init not in INPUT_INITS:
            raise ValueError(f"unknown input_init {input_init!r}; choose one of {INPUT_INITS}")
        if hidden_size < 3:
            raise ValueError(f"hidden_size must be >= 3 for three-node motifs, got {hidden_size}")
        self.input_size, self.hidden_size, self.dt, self.cell = input_size, hidden_size, dt, cell
        self.init = init
        bound = 1.0 / math.sqrt(hidden_size)
        self.weight_hh = nn.Parameter(torch.empty(hidden_size, hidden_size).uniform_(-bound, bound))
        # Input weights: 'fan_in' scales them with the fan-in, as nn.Linear's: PyTorch's RNN
        # init ('rnn', bound 1/sqrt(N), the paper's core) makes the drive U x small for small
        # observations (|U x| ~ 0.05 for a 4-d input at N = 512). W keeps the RNN init.
        in_bound = 1.0 / math.sqrt(input_size if input_init == "fan_in" else hidden_size)
        self.weight_ih = nn.Parameter(torch.empty(hidden_size, input_size).uniform_(-in_bound, in_bound))
        self.bias = nn.Parameter(torch.empty(hidden_size).uniform_(-bound, bound))
        with torch.no_grad():
            if init == "meanfield":
                self.weight_hh.normal_(0.0, gain / math.sqrt(hidden_size))
            if self_weight is not None:
                self.weight_hh.diagonal().fill_(self_weight)
            if init == "esn":
                self.weight_hh.copy_(_scale_to_radius(self.weight_hh, esn_radius, dt, cell))
                for p in self.parameters():
                    p.requires_grad_(False)

    @property
    def W(self) -> torch.Tensor:
        return self.weight_hh

    def forward(
        self,
        x: torch.Tensor,
        h: torch.Tensor,
        starts: torch.Tensor | None = None,
        return_preact: bool = False,
        return_trace: bool = False,
    ) -> CoreOutput:
        """Run a sequence. x: [T, B, input], h: [B, N] state before the first step,
        starts: [T, B] true where an episode begins at that step (state reset to zero before
        it). Returns a ``CoreOutput``: the states and the last state, with the pre-activations
        if ``return_preact`` or ``return_trace`` is asked, and with ``return_trace`` also the
        state each step started from (the trace ``Regularizer.lyapunov_loss`` reads: without
        gradient, unless ``return_preact`` is asked too, which runs the plain loop)."""
        drive = x @ self.weight_ih.T + self.bias  # all input projections in one product
        keep = None if starts is None else (1.0 - starts.to(h.dtype)).unsqueeze(-1)  # 0 resets
        if torch.is_grad_enabled() and not return_preact:
            out = _Unroll.apply(drive, h, self.weight_hh, keep, self.dt, self.cell == "residual", return_trace)
            if return_trace:
                states, preacts, prevs = out
                return CoreOutput(states, states[-1], preacts, prevs)
            return CoreOutput(out, out[-1])
        W_T = self.weight_hh.T
        states, preacts, prevs = [], [], []
        for t in range(x.shape[0]):  # few ops per step: a sequential loop is overhead-bound
            if keep is not None:
                h = h * keep[t]
            if return_trace:
                prevs.append(h)
            a = torch.addmm(drive[t], h, W_T)
            h = torch.add(h, torch.tanh(a), alpha=self.dt) if self.cell == "residual" else torch.tanh(a)
            states.append(h)
            if return_preact or return_trace:
                preacts.append(a)
        return CoreOutput(
            torch.stack(states),
            h,
            torch.stack(preacts) if return_preact or return_trace else None,
            torch.stack(prevs) if return_trace else None,
        )


def _scale_to_radius(W: torch.Tensor, radius: float, dt: float, cell: str) -> torch.Tensor:
    """W with its off-diagonal part scaled by c so that the map's Jacobian at 0 has rho = radius."""
    diag = torch.diag(torch.diagonal(W))
    off = W - diag
    if cell == "tanh":
        return W * (radius / spectral_radius(W))
    base = torch.eye(W.shape[0], dtype=W.dtype) + dt * diag
    if torch.allclose(base, torch.zeros_like(base)):  # I + dt W = dt * c * off exactly
        return diag + off * (radius / (dt * spectral_radius(off)))
    rho = lambda c: spectral_radius(base + dt * c * off)  # noqa: E731
    lo, hi = 0.0, 1.0
    if rho(lo) > radius:
        raise ValueError(
            f"esn_radius {radius} is unreachable for the residual core: rho(I + dt W) "
            f"is already {rho(lo):.3f} with no off-diagonal weights; set self_weight "
            f"to -1/dt"
        )
    while rho(hi) < radius:
        hi *= 2.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rho(mid) < radius else (lo, mid)
    return diag + off * (0.5 * (lo + hi))


def spectral_radius(M: torch.Tensor, dtype: torch.dtype = torch.float64) -> float:
    return torch.linalg.eigvals(M.detach().to(dtype)).abs().max().item()


# --------------------------------------------------------------------------------------
# 2. Soft motif counts (Eq. 15-17)
# --------------------------------------------------------------------------------------
def soft_adjacency(W: torch.Tensor, amp: float = 1e3, bias: float = 5e-2) -> torch.Tensor:
    """A[i, j] ~ 1 when |W[i, j]| > bias (edge i->j); self-loops excluded (Eq. 15)."""
    off_diag = 1.0 - torch.eye(W.shape[0], dtype=W.dtype, device=W.device)
    return off_diag * torch.sigmoid(amp * (W * W - bias * bias))


def pair_masks_and_paths(W: torch.Tensor, amp: float, bias: float):
    """W3 (mutual pair i<->j) and the four two-step path counts M_k = W1@W0, W2@W0, W1@W2,
    W2@W1 (third node k completing motif 4, 5, 9, 10). The four products are the whole cost
    of the method; they are computed once, as one batched product, and shared by counts and
    criticality."""
    A = soft_adjacency(W, amp, bias)
    A_bar = (1.0 - torch.eye(W.shape[0], dtype=W.dtype, device=W.device)) - A
    W0 = A_bar * A_bar.T  # no edge between i and j
    W1 = A * A_bar.T  # i->j only
    W2 = W1.T  # j->i only
    W3 = A * A.T  # i<->j
    M = torch.stack((W1, W2, W1, W2)) @ torch.stack((W0, W0, W2, W1))
    return W3, M


def _num_triples(N: int) -> float:
    return N * (N - 1) * (N - 2) / 6.0


def _proportions_from_counts(counts: torch.Tensor, N: int) -> torch.Tensor:
    # Motifs 9 and 10 are counted once from each end of their mutual pair (docs/METHOD.md §2).
    c3 = _num_triples(N)
    return counts / counts.new_tensor((c3, c3, 2 * c3, 2 * c3))


def motif_weights(W: torch.Tensor, *, amp: float = 1e3, bias: float = 5e-2) -> torch.Tensor:
    """[4, N, N]: the soft number of motifs 4, 5, 9, 10 that the pair (i, j) closes, W3 * M_k.
    Every count and both losses are sums over it; training computes it once per call."""
    W3, M = pair_masks_and_paths(W, amp, bias)
    return W3 * M


def motif_counts(W: torch.Tensor, *, amp: float = 1e3, bias: float = 5e-2) -> torch.Tensor:
    """Soft counts (Num4, Num5, Num9, Num10) of Eq. 17, differentiable in W."""
    return motif_weights(W, amp=amp, bias=bias).sum(dim=(1, 2))


def motif_proportions(W: torch.Tensor, *, amp: float = 1e3, bias: float = 5e-2) -> torch.Tensor:
    """(p4, p5, p9, p10): Num4/C(N,3), Num5/C(N,3), Num9/(2C(N,3)), Num10/(2C(N,3))."""
    return _proportions_from_counts(motif_counts(W, amp=amp, bias=bias), W.shape[0])


def motif_loss(
    W: torch.Tensor,
    target: float | torch.Tensor = 0.1,
    *,
    amp: float = 1e3,
    bias: float = 5e-2,
    weights: torch.Tensor | None = None,
) -> torch.Tensor:
    """L_motif = ||p(W) - m*||^2 (``weights``: motif_weights(W) when already computed)."""
    weights = motif_weights(W, amp=amp, bias=bias) if weights is None else weights
    props = _proportions_from_counts(weights.sum(dim=(1, 2)), W.shape[0])
    return ((props - target) ** 2).sum()


# --------------------------------------------------------------------------------------
# 3. Criticality (Theorem 2, Eq. 18), and a control for Eq. 18 read literally
# --------------------------------------------------------------------------------------
def pair_violation(W: torch.Tensor) -> torch.Tensor:
    """Q[i, j] = (w_ij w_ji - w_ii w_jj)^2: zero where the pair's 2x2 block is critical."""
    d = torch.diagonal(W)
    return (W * W.T - torch.outer(d, d)) ** 2


def _crit_from_terms(W: torch.Tensor, motif_weights: torch.Tensor, form: str = "values"):
    """(L_crit, (Cri_4, Cri_5, Cri_9, Cri_10)) from motif_weights = W3 * M_k, [4, N, N].

    The two gradient forms of L_crit (docs/METHOD.md, "Two readings of Eq. 18"):
      * ``eq18``: Eq. 18 read literally, ``sum_k Cri_k / C(N,3)``, differentiated through
        everything: the violation Q and the motif weights. Besides moving weight values it can
        lower the loss by removing violating motifs (the motif term pushes back).
      * ``values``: the mean violation over motifs, ``sum_k Cri_k / sum_k Num_k``, with the
        motif weights held constant. It moves each motif's weights towards
        w_ij w_ji = w_ii w_jj only, and its size does not grow with N or with the motif count.
    """
    if form not in CRIT_GRADS:
        raise ValueError(f"unknown crit_grad {form!r}; choose one of {CRIT_GRADS}")
    Q = pair_violation(W)
    cri = (Q * motif_weights).sum(dim=(1, 2))  # Eq. 18
    if form == "eq18":
        return cri.sum() / _num_triples(W.shape[0]), cri
    per_pair = motif_weights.detach().sum(dim=0)  # how many critical motifs each pair sits in
    loss = (Q * per_pair).sum() / per_pair.sum().clamp_min(1e-12)
    return loss, cri


def criticality_terms(W: torch.Tensor, *, amp: float = 1e3, bias: float = 5e-2) -> torch.Tensor:
    """(Cri_4, Cri_5, Cri_9, Cri_10) of Eq. 18, differentiable in W."""
    return _crit_from_terms(W, motif_weights(W, amp=amp, bias=bias))[1]


def criticality_loss(
    W: torch.Tensor, *, amp: float = 1e3, bias: float = 5e-2, form: str = "values", weights: torch.Tensor | None = None
) -> torch.Tensor:
    """L_crit in one of its two forms (see ``_crit_from_terms``): ``values``, the mean squared
    Theorem-2 violation over the soft critical motifs with the motif weights held constant, or
    ``eq18``, sum_k Cri_k / C(N,3) through everything. Both are zero iff w_ij w_ji = w_ii w_jj on
    every pair that sits in a motif. ``weights``: motif_weights(W) when already computed."""
    weights = motif_weights(W, amp=amp, bias=bias) if weights is None else weights
    return _crit_from_terms(W, weights, form)[0]


def mutual_pair_penalty(W: torch.Tensor) -> torch.Tensor:
    """mean |w_ij w_ji| over i != j: a control for Eq. 18 read literally, which lowers its loss
    mostly by deleting mutual pairs. This penalty prunes them too (a weight whose partner is
    zero feels no pull), with no motif count and no Theorem-2 identity in it."""
    N = W.shape[0]
    off_diag = 1.0 - torch.eye(N, dtype=W.dtype, device=W.device)
    return (W * W.T * off_diag).abs().sum() / (N * (N - 1))


# --------------------------------------------------------------------------------------
# 4. Algorithm 1: the settings, the term added to the RL loss, how it is applied
# --------------------------------------------------------------------------------------
@dataclass
class CritConfig:
    """Criticality regularizer settings (tyro-friendly; every field is a CLI flag)."""

    crit: bool = False
    """turn the regularizer on (--crit-mode motif: both terms, with the lambdas below)"""
    crit_mode: Literal["motif", "lyapunov", "mutual"] = "motif"
    """'motif': the paper's regularizer (lambda_motif L_motif + lambda_crit L_crit). 'lyapunov':
    lambda_lyap (lambda_max - lyap_target)^2, lambda_max the actor core's largest Lyapunov
    exponent estimated differentiably along the minibatch's own trajectories (docs/METHOD.md §7).
    'mutual': a control, lambda_mutual * mean |w_ij w_ji| over i != j, which only prunes mutual
    pairs (no motifs, no criticality; docs/METHOD.md §8)"""
    lambda_motif: float = 30.0
    """weight of L_motif (0 = criticality-only ablation)"""
    lambda_crit: float = 10.0
    """weight of L_crit (0 = motif-only ablation)"""
    motif_target: float = 0.1
    """target proportion m* of each of the four motifs (Table 2)"""
    motif_amp: float = 1e3
    """gain of the soft-adjacency sigmoid (Eq. 15)"""
    motif_bias: float = 5e-2
    """|w| threshold for an edge in the soft adjacency (Eq. 15)"""
    crit_grad: Literal["values", "eq18"] = "values"
    """L_crit's form: 'eq18' is Eq. 18 read literally (sum_k Cri_k / C(N,3), gradient through
    the violation and the motif weights); 'values' is the mean violation over motifs with the
    motif weights held constant (moves weight values only). docs/METHOD.md compares them"""
    reg_every: int = 10
    """apply the regularizer every k-th RL optimiser step with its weight scaled by k (k = 1 is
    Algorithm 1; each algorithm sets its own default)"""
    reg_optimizer: Literal["shared", "separate", "sgd"] = "shared"
    """how the regularizer moves W. 'shared': its gradient joins the RL gradient in the RL
    optimiser's Adam step (Algorithm 1); Adam normalises each weight's step, so where the
    regularizer's gradient dominates, W moves at the full learning rate whatever the lambdas.
    'separate': its own Adam on W after the RL step. 'sgd': a plain gradient step on the
    regularizer alone after the RL step, with step size --reg-sgd-lr, so the dose is linear"""
    reg_sgd_lr: float = 1e-3
    """step size of --reg-optimizer sgd (W -= reg_sgd_lr * reg_every * grad of the regularizer)"""
    lambda_lyap: float = 1.0
    """weight of the Lyapunov term (--crit-mode lyapunov)"""
    lyap_target: float = 0.0
    """target of the largest Lyapunov exponent (0: the edge of chaos; negative: ordered side)"""
    lyap_vectors: int = 1
    """tangent vectors of the estimate (more than one: renormalised by QR)"""
    lambda_mutual: float = 1.0
    """weight of the mutual-pair penalty (--crit-mode mutual)"""


PAPER_CORE = dict(init="default", self_weight=None, dt=1.0, input_init="rnn")
"""The paper's core, for every script's --preset paper: PyTorch's RNN init for W and U, the
init's own diagonal (no self-weight override), Euler step 1 (docs/METHOD.md §6)."""


PAPER_REG = dict(reg_every=1, crit_grad="eq18")
"""The paper's regularizer: Eq. 18 read literally, on every RL optimiser step (Algorithm 1)."""


def variant_name(cfg: CritConfig, init: str = "default") -> str:
    """The run's variant, the one name every tool uses (config.json, default exp names, sweeps,
    reports): 'vanilla', 'motif', 'criticality' or 'motif+criticality' (the paper's ablations),
    'eq18' or 'criticality_eq18' (the same with ``crit_grad='eq18'``), 'lyapunov' (the global
    mode) or 'mutual' (the mutual-pair control); a core ``init`` other than 'default' is
    appended ('esn', 'motif+criticality+esn')."""
    if cfg.crit and cfg.crit_mode != "motif":
        weight = cfg.lambda_lyap if cfg.crit_mode == "lyapunov" else cfg.lambda_mutual
        variant = cfg.crit_mode if weight else "vanilla"
    elif not cfg.crit or (cfg.lambda_motif == 0 and cfg.lambda_crit == 0):
        variant = "vanilla"
    elif cfg.crit_grad == "eq18" and cfg.lambda_crit:  # Eq. 18 read literally
        variant = "eq18" if cfg.lambda_motif else "criticality_eq18"
    else:
        variant = "+".join(n for n, lam in (("motif", cfg.lambda_motif), ("criticality", cfg.lambda_crit)) if lam)
    if init == "default":
        return variant
    return init if variant == "vanilla" else f"{variant}+{init}"


def validate_config(cfg: CritConfig) -> None:
    """Raise ValueError with a one-line message for settings that cannot work."""
    if cfg.lambda_motif < 0 or cfg.lambda_crit < 0:
        raise ValueError("lambda_motif and lambda_crit must be >= 0")
    if cfg.reg_every < 1:
        raise ValueError(f"reg_every must be >= 1, got {cfg.reg_every}")
    if cfg.motif_amp <= 0 or cfg.motif_bias <= 0:
        raise ValueError("motif_amp and motif_bias must be > 0")
    if not 0.0 <= cfg.motif_target <= 1.0:
        raise ValueError(f"motif_target is a proportion in [0, 1], got {cfg.motif_target}")
    if cfg.crit_grad not in CRIT_GRADS:
        raise ValueError(f"crit_grad must be one of {CRIT_GRADS}, got {cfg.crit_grad!r}")
    if cfg.reg_optimizer not in REG_OPTIMIZERS:
        raise ValueError(f"reg_optimizer must be one of {REG_OPTIMIZERS}, got {cfg.reg_optimizer!r}")
    if not cfg.reg_sgd_lr > 0:
        raise ValueError(f"reg_sgd_lr must be > 0, got {cfg.reg_sgd_lr}")
    if cfg.crit_mode not in CRIT_MODES:
        raise ValueError(f"crit_mode must be one of {CRIT_MODES}, got {cfg.crit_mode!r}")
    if cfg.crit_mode == "lyapunov" and cfg.reg_optimizer != "shared":
        raise ValueError("--crit-mode lyapunov adds its term to the RL loss: it needs --reg-optimizer shared")
    if cfg.lambda_lyap < 0 or cfg.lyap_vectors < 1:
        raise ValueError("lambda_lyap must be >= 0 and lyap_vectors >= 1")
    if cfg.lambda_mutual < 0:
        raise ValueError(f"lambda_mutual must be >= 0, got {cfg.lambda_mutual}")


def regularizer_loss(W: torch.Tensor, cfg: CritConfig, scale: float = 1.0):
    """The term Algorithm 1 adds to the RL loss, and its cheap statistics.

    Returns (loss, stats): loss = scale * (lambda_motif * L_motif + lambda_crit * L_crit)
    (scale = k for lazy regularization); stats holds tensors (detached) for logging:
    ``proportions`` [4], ``counts`` [4], ``motif_loss``, ``criticality_loss``,
    ``mean_violation`` = sum_k Cri_k / sum_k Num_k (L_crit's value in the 'values' form)."""
    # the mutual-pair control only logs the motif terms: no autograd graph for them
    W_terms = W.detach() if cfg.crit_mode == "mutual" else W
    weights = motif_weights(W_terms, amp=cfg.motif_amp, bias=cfg.motif_bias)  # the four products, once
    l_motif = motif_loss(W_terms, cfg.motif_target, weights=weights)
    l_crit = criticality_loss(W_terms, form=cfg.crit_grad, weights=weights)
    if cfg.crit_mode == "mutual":
        loss = scale * cfg.lambda_mutual * mutual_pair_penalty(W)
    else:
        loss = scale * (cfg.lambda_motif * l_motif + cfg.lambda_crit * l_crit)
    with torch.no_grad():  # the statistics
        counts = weights.sum(dim=(1, 2))
        cri = (pair_violation(W) * weights).sum(dim=(1, 2))
        stats = {
            "proportions": _proportions_from_counts(counts, W.shape[0]),
            "counts": counts,
            "motif_loss": l_motif.detach(),
            "criticality_loss": l_crit.detach(),
            "mean_violation": cri.sum() / counts.sum().clamp_min(1e-12),
        }
    return loss, stats


class Regularizer:
    """Algorithm 1's extra term on one core's W, applied with the optimiser ``cfg`` names.

    In the training loop, after the RL loss's backward (and its gradient clipping: clipping the
    sum would shrink the RL gradient whenever the regularizer is large)::

        reg.before_step(n)    # 'shared': adds the regularizer's gradient to W.grad
        rl_optimizer.step()
        reg.after_step(n)     # 'separate', 'sgd': a step of W on the regularizer alone

    ``n`` counts the RL optimiser's steps; the term applies on every ``reg_every``-th with its
    weight scaled by ``reg_every``. ``stats`` holds the last call's statistics (None before).
    ``optimizer`` is the regularizer's own optimiser (None for 'shared'), for checkpoints.

    ``--crit-mode lyapunov`` instead needs the minibatch's pre-activations of this core: add
    ``reg.lyapunov_loss(trace, n)`` to the RL loss before its backward (None off the grid).
    """

    def __init__(self, W: nn.Parameter, cfg: CritConfig, lr: float, dt: float = 1.0, cell: str = "residual"):
        self.W, self.cfg, self.dt, self.cell = W, cfg, dt, cell
        self.lyapunov = cfg.crit and cfg.crit_mode == "lyapunov" and W.requires_grad
        self.active = cfg.crit and W.requires_grad and not self.lyapunov
        self.optimizer = None
        if self.active and cfg.reg_optimizer == "separate":
            self.optimizer = torch.optim.Adam([W], lr=lr, eps=1e-5, foreach=True)
        elif self.active and cfg.reg_optimizer == "sgd":
            self.optimizer = torch.optim.SGD([W], lr=cfg.reg_sgd_lr)
        self.stats = None

    def _due(self, n: int) -> bool:
        return self.active and n % self.cfg.reg_every == 0

    def _backward(self, n: int) -> None:
        loss, self.stats = regularizer_loss(self.W, self.cfg, scale=self.cfg.reg_every)
        if not torch.isfinite(loss):
            raise FloatingPointError(f"regularizer loss is {loss.item()} at optimiser step {n}")
        loss.backward()

    def before_step(self, n: int) -> None:
        if self.optimizer is None and self._due(n):
            self._backward(n)

    def after_step(self, n: int) -> None:
        if self.optimizer is not None and self._due(n):
            self.W.grad = None
            self._backward(n)
            self.optimizer.step()
            self.W.grad = None

    def lyapunov_loss(
        self, trace: tuple[torch.Tensor, torch.Tensor], n: int, start: torch.Tensor | None = None, burn_in: int = 0
    ) -> torch.Tensor | None:
        """reg_every * lambda_lyap * (lambda_max - lyap_target)^2 on the grid, else None.

        ``trace`` = (pre-activations, the state each step started from), [T, B, N] each, from
        ``ResidualRNN.forward(..., return_trace=True)``; ``start`` and ``burn_in`` as in
        ``lyapunov_estimate`` (windows cut from a rollout start from its ``tangent_vectors``,
        replayed windows turn the vector during their state burn-in). The estimate keeps the
        pre-activations' dependence on W for one step only (a_t = W h_{t-1} + ..., h_{t-1} held
        fixed): through the whole window the gradient of a chaotic trajectory is dominated by
        its sensitivity to initial conditions and does not lower the exponent (docs/METHOD.md §7)."""
        if not (self.lyapunov and n % self.cfg.reg_every == 0):
            return None
        preact, prev = trace
        Wh = prev.detach() @ self.W.T
        local = preact.detach() + Wh - Wh.detach()  # preact's values, W h_{t-1}'s gradient
        lam = lyapunov_estimate(self.W, local, self.dt, self.cell, self.cfg.lyap_vectors, burn_in, start)
        loss = self.cfg.reg_every * self.cfg.lambda_lyap * (lam - self.cfg.lyap_target) ** 2
        self.stats = {"lyap_estimate": lam.detach(), "lyap_loss": (loss / self.cfg.reg_every).detach()}
        return loss


# --------------------------------------------------------------------------------------
# 5. The global mode: the whole core's largest Lyapunov exponent (docs/METHOD.md §7)
# --------------------------------------------------------------------------------------
def lyapunov_estimate(
    W: torch.Tensor,
    preact: torch.Tensor,
    dt: float = 1.0,
    cell: str = "residual",
    vectors: int = 1,
    burn_in: int = 0,
    start: torch.Tensor | None = None,
) -> torch.Tensor:
    """The largest Lyapunov exponent along recorded trajectories, differentiable (Benettin).

    preact: [T, B, N] pre-activations a_t = W h + U x + b along B trajectories. ``vectors``
    tangent vectors per trajectory (from ``start``, else a fixed random start) are pushed
    through the step Jacobians J_t = I + dt diag(1 - tanh(a_t)^2) W (residual) or
    diag(1 - tanh(a_t)^2) W (tanh) and renormalised every step (one vector: by its norm;
    several: by a QR decomposition, whose first diagonal entry is the leading growth). Returns
    the mean log growth per step of the leading direction, averaged over B. The gradient flows
    into W and, through the gates, into whatever made the pre-activations.

    From a random start a vector needs steps to align with the most expanding direction, so
    over a short window the estimate misses the long-run exponent (on trained cores it reads
    lower). Two remedies: ``start`` [B, N, vectors], orthonormal vectors already aligned
    (``tangent_vectors`` carries them along the rollout the window was cut from), and
    ``burn_in``, the first steps only turning the vectors (no gradient, not counted)."""
    gate = 1.0 - torch.tanh(preact) ** 2  # [T, B, N]
    T, B, N = gate.shape
    v = _random_tangents(B, N, vectors, W) if start is None else start.to(W.dtype)
    if not 0 <= burn_in < T:
        raise ValueError(f"burn_in {burn_in} must lie in [0, {T}) for a window of {T} steps")
    log_growth = W.new_zeros(B)
    for t in range(T):  # the burn-in steps run without gradient, so v leaves them detached
        with torch.set_grad_enabled(t >= burn_in and torch.is_grad_enabled()):
            v, growth = _tangent_step(W, gate[t], v, dt, cell, vectors)
        if t >= burn_in:
            log_growth = log_growth + growth.clamp_min(1e-30).log()
    return (log_growth / (T - burn_in)).mean()


@torch.no_grad()
def tangent_vectors(
    W: torch.Tensor,
    preact: torch.Tensor,
    every: int,
    dt: float = 1.0,
    cell: str = "residual",
    vectors: int = 1,
    start: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The tangent vectors of ``lyapunov_estimate`` carried along recorded pre-activations
    [T, B, N] from ``start`` [B, N, vectors] (else the fixed random start): the vectors before
    steps 0, every, 2 every, ... ([T // every, B, N, vectors]) and after the last step (the next
    rollout's start). Windows of ``every`` steps started from them read the long-run exponent."""
    gate = 1.0 - torch.tanh(preact.to(W.dtype)) ** 2
    T, B, N = gate.shape
    v = _random_tangents(B, N, vectors, W) if start is None else start.to(W.dtype)
    out = []
    for t in range(T):
        if t % every == 0:
            out.append(v)
        v = _tangent_step(W, gate[t], v, dt, cell, vectors)[0]
    return torch.stack(out), v


def _random_tangents(B: int, N: int, vectors: int, W: torch.Tensor) -> torch.Tensor:
    """The fixed random start: ``vectors`` orthonormal vectors [B, N, vectors] (seed 0)."""
    start = torch.randn(B, N, vectors, dtype=W.dtype, generator=torch.Generator().manual_seed(0)).to(W.device)
    return torch.linalg.qr(start)[0] if vectors > 1 else start / start.norm(dim=1, keepdim=True)


def _tangent_step(W, gate, v, dt, cell, vectors):
    """One Benettin step: J_t v renormalised, and the leading direction's growth."""
    # W v for every trajectory as v^T W^T: one batched product against W expanded as a view
    # (torch.matmul's bmm path; a broadcast W @ v copies W per trajectory, far slower on a CPU)
    Jv = gate.unsqueeze(-1) * (v.transpose(1, 2) @ W.T).transpose(1, 2)  # [B, N, k]
    Jv = v + dt * Jv if cell == "residual" else Jv
    if vectors > 1:
        v, R = torch.linalg.qr(Jv)
        return v, R[:, 0, 0].abs()
    growth = Jv.norm(dim=1)[:, 0]
    return Jv / growth.clamp_min(1e-30)[:, None, None], growth


# --------------------------------------------------------------------------------------
# 6. The speed path: the core's loop with a hand-written backward through time
# --------------------------------------------------------------------------------------
class _Unroll(torch.autograd.Function):
    """The core's loop as one autograd node: the same forward ops (same values), and a
    hand-written backward through time that forms W's gradient as one [N, T B] x [T B, N]
    product instead of T thin ones and skips autograd's per-op bookkeeping (the time is in
    benchmarks/results/speed.md). Its gradients equal autograd's through the plain
    loop up to float rounding (summation order; tests/test_crit_core.py). ResidualRNN.forward
    uses it whenever gradients are needed and no pre-activations are asked for; with ``trace``
    it also returns the trace (pre-activations, the state each step started from), without
    gradient, as Regularizer.lyapunov_loss reads it."""

    @staticmethod
    def forward(ctx, drive, h, W, keep, dt, residual, trace=False):
        # Outputs go into preallocated [T, B, N] buffers, stepped through as views. A state is
        # masked only at steps where some sequence resets (keep != 1; one host sync to find
        # them): multiplying by 1 is the identity, so skipping it changes no value, and most
        # steps have no reset. The states each step started from are formed after the loop in
        # two bulk ops, not T copies.
        W_T, T = W.T, drive.shape[0]
        masked = [False] * T if keep is None else (keep != 1).flatten(1).any(1).tolist()
        gates = drive.new_empty((T,) + h.shape)
        states = torch.empty_like(gates) if residual else gates  # tanh cell: the state is the gate
        preacts = torch.empty_like(gates) if trace else None
        h0, a = h, None
        for t, (drive_t, gate_t, state_t) in enumerate(zip(drive.unbind(), gates.unbind(), states.unbind())):
            if masked[t]:
                h = h * keep[t]
            a = torch.addmm(drive_t, h, W_T, out=preacts[t] if trace else a)
            torch.tanh(a, out=gate_t)
            h = torch.add(h, gate_t, alpha=dt, out=state_t) if residual else state_t
        prevs = torch.cat((h0.unsqueeze(0), states[:-1]))
        if any(masked):
            prevs = prevs * keep
        ctx.save_for_backward(prevs, gates, W, keep)
        ctx.dt, ctx.residual, ctx.masked = dt, residual, masked
        if not trace:
            return states
        ctx.mark_non_differentiable(preacts, prevs)
        return states, preacts, prevs

    @staticmethod
    def backward(ctx, grad_states, *_trace_grads):
        prevs, gates, W, keep = ctx.saved_tensors
        # dL/da_t = dL/dh_t * dt (1 - tanh(a_t)^2) (dt = 1 for the tanh cell)
        slope = (1.0 - gates**2) * (ctx.dt if ctx.residual else 1.0)
        grad_pre, g = torch.empty_like(gates), torch.zeros_like(prevs[0])
        views = list(zip(grad_states.unbind(), slope.unbind(), grad_pre.unbind()))
        for t in range(len(views) - 1, -1, -1):
            grad_state_t, slope_t, grad_pre_t = views[t]
            g = g + grad_state_t  # dL/dh_t: from the output and from step t + 1
            da = torch.mul(g, slope_t, out=grad_pre_t)
            g = (g + da @ W) if ctx.residual else da @ W  # through h_t = h_{t-1} (+ dt) tanh(W h_{t-1} + ...)
            if ctx.masked[t]:
                g = g * keep[t]
        grad_W = grad_pre.flatten(0, 1).T @ prevs.flatten(0, 1) if ctx.needs_input_grad[2] else None
        return grad_pre, g, grad_W, None, None, None, None
