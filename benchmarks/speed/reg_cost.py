"""Forward + backward time of one regularizer call at several N (one thread by default): the
paper's motif + criticality regularizer (--crit-mode motif) and the global Lyapunov loss
(--crit-mode lyapunov) on a PPO minibatch's trace at the defaults (8 sequences of 16 steps).

python benchmarks/speed/reg_cost.py --sizes 128 256 512 1024
"""

import dataclasses
import time

import torch
import tyro

import crit_core


@dataclasses.dataclass
class Args:
    sizes: tuple[int, ...] = (128, 256, 512, 1024)
    """hidden sizes N to time"""
    repeats: int = 10
    """timed calls per size (after 2 warm-up calls); the median is reported"""
    threads: int = 1
    """torch CPU threads"""
    seq_len: int = 16
    """steps of the trace the Lyapunov loss reads (PPO's --seq-len)"""
    batch: int = 8
    """trajectories in that trace (PPO's sequences per minibatch at the defaults)"""
    lyap_vectors: int = 1
    """tangent vectors of the Lyapunov estimate (--lyap-vectors)"""


def median_ms(fn, repeats: int) -> float:
    times = []
    for i in range(repeats + 2):
        t0 = time.perf_counter()
        fn()
        if i >= 2:
            times.append(time.perf_counter() - t0)
    return 1e3 * sorted(times)[len(times) // 2]


def time_size(N: int, args: Args) -> tuple[float, float]:
    """(motif + criticality, Lyapunov) forward + backward ms at N."""
    core = crit_core.ResidualRNN(4, N, self_weight=-1.0)
    W = core.weight_hh
    motif = crit_core.Regularizer(W, crit_core.CritConfig(crit=True, reg_every=1), lr=3e-4)
    lyap_cfg = crit_core.CritConfig(crit=True, crit_mode="lyapunov", reg_every=1, lyap_vectors=args.lyap_vectors)
    lyap = crit_core.Regularizer(W, lyap_cfg, lr=3e-4)
    with torch.no_grad():  # the loss reads the trace detached (one-step gradient)
        trace = core(torch.randn(args.seq_len, args.batch, 4), torch.zeros(args.batch, N), return_trace=True).trace

    def motif_call():
        motif.before_step(0)  # the shared-Adam mode: loss, backward into W.grad
        W.grad = None

    def lyap_call():
        lyap.lyapunov_loss(trace, 0).backward()
        W.grad = None

    return median_ms(motif_call, args.repeats), median_ms(lyap_call, args.repeats)


def main(args: Args):
    torch.set_num_threads(args.threads)
    print(
        f"| N | motif + criticality (ms) | Lyapunov, {args.batch} x {args.seq_len} steps, "
        f"{args.lyap_vectors} vector(s) (ms) |\n|-|-|-|"
    )
    for N in args.sizes:
        motif_ms, lyap_ms = time_size(N, args)
        print(f"| {N} | {motif_ms:.1f} | {lyap_ms:.1f} |", flush=True)


if __name__ == "__main__":
    main(tyro.cli(Args))
