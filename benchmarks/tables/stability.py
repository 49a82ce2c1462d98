"""Does a run that has learned stay learned? The off-policy stability check on InvertedPendulum.

    python benchmarks/tables/stability.py "runs/InvertedPendulum-v5__td3_vanilla_fig8__*"

Per run, over the mean of the last `window` training episodes at each episode end: the first step
at which it reaches `high`, its lowest value after that, and the longest stretch after that (in
env steps, from the first episode end below `low` to the next one at or above it, or to the run's
last step) spent below `low`. A run fails the check when that stretch is longer than `long`.
"""

import dataclasses
import glob
import os

import numpy as np
import tyro

from cleancrit import report, stats


@dataclasses.dataclass
class Args:
    pattern: tyro.conf.Positional[str] = "runs/InvertedPendulum-v5__*"
    """glob of run directories"""
    high: float = 900.0
    """the score that counts as learned"""
    low: float = 500.0
    """the score below which a learned run counts as collapsed"""
    long: int = 5_000
    """env steps below `low` that make a collapse more than a dip"""
    window: int = 20
    """episodes in the rolling mean"""


def collapse(steps, returns, last_step: int, high: float, low: float, window: int) -> dict:
    """First step at `high`, the lowest rolling mean after it, and the longest stretch below `low`."""
    steps, returns = np.asarray(steps, dtype=float), np.asarray(returns, dtype=float)
    hit = stats.steps_to_score(steps, returns, high, window)
    if hit is None:
        return {"learned_at": None, "lowest_after": None, "longest_below": 0}
    # the report's "return at a step", at each episode end
    rolling = report.return_at(report.Series(steps, returns, np.zeros_like(steps)), steps, window)
    longest, below_since = 0.0, None
    for step, value in zip(steps[hit:], rolling[hit:]):
        if value < low and below_since is None:
            below_since = step
        elif value >= low and below_since is not None:
            longest, below_since = max(longest, step - below_since), None
    if below_since is not None:
        longest = max(longest, last_step - below_since)
    return {"learned_at": int(steps[hit]), "lowest_after": float(rolling[hit:].min()), "longest_below": int(longest)}


def main(args: Args) -> int:
    print(
        f"| run | steps | first mean-{args.window} >= {args.high:g} | lowest after | longest below {args.low:g} "
        f"(steps) | holds (< {args.long} steps below) |\n|-|-|-|-|-|-|"
    )
    failed = 0
    for path in sorted(glob.glob(args.pattern)):
        run = report.load_run(path) if os.path.isdir(path) else None
        if run is None or report.RETURN_TAG not in run.scalars:
            continue
        series = run.scalars[report.RETURN_TAG]
        c = collapse(series.steps, series.values, run.last_step, args.high, args.low, args.window)
        if c["learned_at"] is None:
            print(f"| {run.name} | {run.last_step} | never | | | |")
            continue
        holds = c["longest_below"] < args.long
        failed += not holds
        print(
            f"| {run.name} | {run.last_step} | {c['learned_at']} | {c['lowest_after']:.0f} | "
            f"{c['longest_below']} | {'yes' if holds else 'NO'} |"
        )
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main(tyro.cli(Args)))
