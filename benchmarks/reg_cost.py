"""Forward + backward time of the criticality regularizer at several N (one thread by default).

    python benchmarks/reg_cost.py --sizes 128 256 512 1024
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


def main(args: Args):
    torch.set_num_threads(args.threads)
    cfg = crit_core.CritConfig(crit=True)
    print(f"| N | forward+backward (ms), median of {args.repeats}, {args.threads} thread(s) |\n|-|-|")
    for N in args.sizes:
        W = torch.nn.Parameter(crit_core.ResidualRNN(1, N).weight_hh.detach().clone())
        times = []
        for i in range(args.repeats + 2):
            t0 = time.perf_counter()
            loss, _ = crit_core.regularizer(W, cfg)
            loss.backward()
            W.grad = None
            if i >= 2:
                times.append(time.perf_counter() - t0)
        print(f"| {N} | {1e3 * sorted(times)[len(times) // 2]:.1f} |", flush=True)


if __name__ == "__main__":
    main(tyro.cli(Args))
