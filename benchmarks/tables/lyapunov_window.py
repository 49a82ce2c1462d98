"""crit/lyapunov_max over the second half of each run (the Lyapunov mode's done-when: within
0.05 of its target there): mean, largest distance from a target, and the first and last values.

    python benchmarks/tables/lyapunov_window.py --pattern "runs/InvertedPendulum-v5__ppo_lyapunov_dr*" --target 0
"""

import dataclasses

import numpy as np
import tyro

from cleancrit import report


@dataclasses.dataclass
class Args:
    pattern: str
    """glob of run directories"""
    target: float = 0.0
    """the exponent the distances are measured from"""
    tag: str = "crit/lyapunov_max"
    """the scalar to read (crit/lyap_estimate: the training estimate)"""


def second_half(run: report.Run, tag: str) -> tuple[np.ndarray, np.ndarray] | None:
    """All values of ``tag`` and those logged at or after half its last logged step; None when
    the run did not log it."""
    series = run.scalars.get(tag)
    if series is None or not len(series.steps):
        return None
    return series.values, series.values[series.steps >= series.steps.max() / 2]


def main(args: Args):
    print(f"| run | {args.tag} first -> last | second-half mean | largest |value - {args.target:g}| there | points |")
    print("|-|-|-|-|-|")
    for run in report.load_matching(args.pattern):
        read = second_half(run, args.tag)
        if read is None:
            continue
        values, half = read
        print(
            f"| {run.name} | {values[0]:+.3f} -> {values[-1]:+.3f} | {half.mean():+.3f} | "
            f"{np.abs(half - args.target).max():.3f} | {len(half)} |"
        )


if __name__ == "__main__":
    main(tyro.cli(Args))
