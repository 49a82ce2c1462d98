"""Which gradient lets the Lyapunov loss move a core's exponent? A random tanh core
h <- tanh(W h), N = 64, W ~ N(0, g^2/N) with g = 0.6 (ordered) and g = 3 (chaotic), 300 Adam
steps (lr 2e-3) of (lambda_max - 0)^2 with lambda_max = crit_core.lyapunov_estimate along 60
steps of 8 fresh trajectories each step; the exponent before and after is the diagnostic's
along 400 steps. Three ways to differentiate the pre-activations a_t = W h_{t-1}:

  full      through the whole trajectory (h_{t-1} depends on W)
  onestep   for one step (h_{t-1} held fixed): what --crit-mode lyapunov uses
  detached  not at all (gradient only through J_t's explicit W)

    python benchmarks/checks/lyapunov_gradient.py [full|onestep|detached ...]
"""

import math
import os
import sys

import torch

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
import crit_core as cc  # noqa: E402
from cleancrit import diagnostics  # noqa: E402


def trajectory(W, mode, T=60, B=8, burn=30, seed=0):
    h = torch.randn(B, W.shape[0], generator=torch.Generator().manual_seed(seed), dtype=W.dtype)
    pre = []
    for t in range(burn + T):
        a = (h.detach() if mode == "onestep" else h) @ W.T
        h = torch.tanh(a)
        if t >= burn:
            pre.append(a)
    pre = torch.stack(pre)
    return pre.detach() if mode == "detached" else pre


def main(modes):
    torch.set_num_threads(1)
    for mode in modes:
        for gain in (0.6, 3.0):
            torch.manual_seed(0)
            W = torch.nn.Parameter(torch.randn(64, 64, dtype=torch.float64) * gain / math.sqrt(64))
            with torch.no_grad():
                before = diagnostics.lyapunov_exponent(W, trajectory(W, mode, T=400), cell="tanh")["lyapunov_max"]
            opt = torch.optim.Adam([W], lr=2e-3)
            for step in range(300):
                opt.zero_grad()
                (cc.lyapunov_estimate(W, trajectory(W, mode, seed=step), cell="tanh") ** 2).backward()
                opt.step()
            with torch.no_grad():
                after = diagnostics.lyapunov_exponent(W, trajectory(W, mode, T=400, seed=999), cell="tanh")[
                    "lyapunov_max"
                ]
            print(f"{mode:9s} g = {gain}: exponent {before:+.3f} -> {after:+.3f}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or ["full", "onestep", "detached"])
