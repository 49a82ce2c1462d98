"""The floating-point work of one recurrent TD3 update and the rate this machine reaches on its
matrix shapes: the bound against which the off-policy scripts' speed is measured.

    python benchmarks/speed/offpolicy_bound.py [--hidden-size 512 --batch-size 64 --window 48]

Counts the multiply-adds of one TD3 update at the given sizes (defaults: the script's: N = 512
actor and critic cores, 256-wide Q heads, windows of 16 burn-in + 32 trained steps, 64 windows,
the actor every 2nd update; backward = 2x forward), times each distinct matrix product on one
thread, and prints the update's time at that rate: an update cannot be faster than this. The
script's own rate is `charts/SPS_learning` (one update per env step at the defaults).
"""

import dataclasses
import time

import torch
import tyro


@dataclasses.dataclass
class Args:
    hidden_size: int = 512
    """N of the actor's and the critics' cores"""
    q_hidden_size: int = 256
    """width of the Q heads' two hidden layers"""
    batch_size: int = 64
    """windows per update"""
    window: int = 48
    """steps per window (burn-in + trained)"""
    obs_dim: int = 4
    """observation size (InvertedPendulum-v5); the cores also read the previous action"""
    act_dim: int = 1
    """action size"""
    threads: int = 1
    """torch CPU threads"""


def rate_gflops(m: int, k: int, n: int, repeats: int = 20) -> float:
    """One-thread rate of an [m, k] x [k, n] product in GFLOP/s (median)."""
    a, b = torch.randn(m, k), torch.randn(k, n)
    times = []
    for i in range(repeats + 3):
        t0 = time.perf_counter()
        a @ b
        if i >= 3:
            times.append(time.perf_counter() - t0)
    return 2 * m * k * n / sorted(times)[len(times) // 2] / 1e9


def main(args: Args):
    torch.set_num_threads(args.threads)
    N, M, B, T = args.hidden_size, args.q_hidden_size, args.batch_size, args.window
    x_dim, rows = args.obs_dim + args.act_dim, B * T
    # products of one forward pass: (name, m, k, n, count per update); training passes also run
    # their backward (2 more of each)
    core_step, core_next = ("core step", B, N, N), ("TD target step", rows, N, N)
    head1, head2 = ("Q head layer 1", rows, N + args.act_dim, M), ("Q head layer 2", rows, M, M)
    forward_only = {core_step: 3 * T, core_next: 3, head1: 2, head2: 2}  # target actor + 2 target critics
    trained = {core_step: 2 * T + 0.5 * T, head1: 2 + 0.5, head2: 2 + 0.5}  # 2 critics, actor / 2
    inputs = 2 * rows * x_dim * N * (3 + 2 * 3 + 0.5 * 3)  # the cores' input projections
    total, seconds = inputs, 0.0
    print("| product | shape | per update (GFLOP) | one-thread rate (GFLOP/s) |\n|-|-|-|-|")
    for shape in (core_step, core_next, head1, head2):
        name, m, k, n = shape
        flops = 2 * m * k * n * (forward_only.get(shape, 0) + 3 * trained.get(shape, 0))
        rate = rate_gflops(m, k, n)
        total, seconds = total + flops, seconds + flops / (rate * 1e9)
        print(f"| {name} | [{m}, {k}] x [{k}, {n}] | {flops / 1e9:.2f} | {rate:.1f} |", flush=True)
    print(
        f"\none update: {total / 1e9:.1f} GFLOP; at these rates {seconds:.3f} s, so at most "
        f"{1 / seconds:.2f} updates (env steps) per second on {args.threads} thread(s)"
    )


if __name__ == "__main__":
    main(tyro.cli(Args))
