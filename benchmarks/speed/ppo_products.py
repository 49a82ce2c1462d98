"""The kernels under a PPO minibatch at N = 512, one thread: the recurrent core's thin products
[M, N] x [N, N] (M = 8 sequences per minibatch at the defaults) against M, the alternatives tried
for them, W's gradient product, and Adam's step on PPO's parameter shapes (foreach, fused).

    python benchmarks/speed/ppo_products.py

Best of 7 repeats of a timed loop; microseconds per call.
"""

from __future__ import annotations

import time

import torch


def best_us(fn, n=300, repeats=7):
    for _ in range(20):
        fn()
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t) / n)
    return 1e6 * best


def main():
    torch.set_num_threads(1)
    torch.manual_seed(0)
    N = 512
    W = torch.randn(N, N) / N**0.5
    print(f"torch {torch.__version__}, CPU capability {torch.backends.cpu.get_cpu_capability()}\n")
    print("| M | h @ W.T (us) | GFLOP/s |\n|-|-|-|")
    for M in (1, 2, 4, 6, 8, 12, 16, 24):
        h = torch.randn(M, N)
        us = best_us(lambda h=h: h @ W.T)
        print(f"| {M} | {us:.1f} | {2 * M * N * N / us / 1e3:.1f} |")
    h, d = torch.randn(8, N), torch.randn(8, N)
    h_small, W_small = torch.randn(8, 256), torch.randn(256, 256)
    rows = {
        "addmm(d, h, W.T), the forward step": lambda: torch.addmm(d, h, W.T),
        "h @ W, the backward step": lambda: h @ W,
        "the same product at N = 256": lambda: h_small @ W_small.T,
        "W @ h.T (the transposed form)": lambda: W @ h.T,
        "numpy (its own BLAS)": lambda: h.numpy() @ W.numpy().T,
    }
    if torch.backends.mkl.is_available():
        packed = torch.ops.mkl._mkl_reorder_linear_weight(W, 8)
        rows["MKL packed weight (torch.ops.mkl._mkl_linear)"] = lambda: torch.ops.mkl._mkl_linear(h, packed, W, d, 8)
        rows["packing W once for it"] = lambda: torch.ops.mkl._mkl_reorder_linear_weight(W, 8)
    grad_pre, prevs = torch.randn(128, N), torch.randn(128, N)
    rows["W's gradient [N, 128] x [128, N]"] = lambda: grad_pre.T @ prevs
    print("\n| [8, 512] x [512, 512] and W's gradient | us |\n|-|-|")
    for name, fn in rows.items():
        print(f"| {name} | {best_us(fn, n=50 if 'packing' in name or 'gradient' in name else 300):.1f} |")
    same = torch.equal(torch.addmm(d, h, W.T), h @ W.T + d)
    print(f"\none addmm equal to the product and then the add, bit for bit: {same}")

    # PPO's parameters with --critic-cell tanh: actor core (512), critic core (128), heads, log-std
    shapes = [(512, 512), (512, 4), (512,), (128, 128), (128, 4), (128,), (1, 512), (1,), (1, 128), (1,), (1, 1)]
    print("\n| Adam step, PPO's 11 parameter tensors (--critic-cell tanh) | us |\n|-|-|")
    for label, sizes in (("PPO's shapes", shapes), ("one element each (the per-op overhead)", [(1,)] * len(shapes))):
        for kind in ("foreach", "fused"):
            params = [torch.nn.Parameter(torch.randn(s)) for s in sizes]
            for p in params:
                p.grad = torch.randn_like(p)
            opt = torch.optim.Adam(params, lr=3e-4, eps=1e-5, **{kind: True})
            print(f"| {kind}, {label} | {best_us(opt.step, n=200):.0f} |")


if __name__ == "__main__":
    main()
