"""Does a run that has learned stay learned? The off-policy stability check on InvertedPendulum.

    python benchmarks/tables/stability.py "runs/InvertedPendulum-v5__td3_vanilla_fig8__*" [--record]

Per run, over the mean of the last `window` training episodes at each episode end: the first step
at which it reaches `high`, its lowest value after that, and the longest stretch after that (in
env steps, from the first episode end below `low` to the next one at or above it, or to the run's
last step) spent below `low`. A run fails the check when that stretch is longer than `long`.
Also Fig. 8's statistic, the mean-`window` at 50% of the configured length, and the final one.

``--record`` appends the finished runs that benchmarks/recorded_offpolicy.csv lacks; its rows
whose run name matches the pattern stand in for run directories no longer on disk.
"""

import dataclasses
import fnmatch
import math
import os
import sys

import numpy as np
import tyro

from cleancrit import report, stats
from cleancrit.sweep import safe_env

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from baselines import read_recorded, record_new  # noqa: E402
from seed_intervals import cpu_name  # noqa: E402

FIELDS = tuple("env_id exp_name seed last_step learned_at lowest_after longest_below half final train_s cpu".split())
RECORDED = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "recorded_offpolicy.csv"))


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
    record: bool = False
    """append the finished runs that `recorded` lacks"""
    recorded: str = RECORDED
    """the CSV of recorded runs"""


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


def figures(run: report.Run, args: Args) -> dict:
    """One row of the CSV: the collapse check, the return at 50% and at the end, the training time."""
    series = run.scalars[report.RETURN_TAG]
    c = collapse(series.steps, series.values, run.last_step, args.high, args.low, args.window)
    half = report.run_return(run, 0.5 * report.nominal_length(run), args.window)
    return {
        "env_id": run.env_id,
        "exp_name": run.exp_name,
        "seed": run.seed,
        "last_step": run.last_step,
        **c,
        "half": half,
        "final": report.run_return(run, run.last_step, args.window),
        "train_s": run.training_seconds(),
        "cpu": cpu_name(),
    }


def run_key(row: dict) -> str:
    """The run's name without its start time, as cleancrit.sweep keys runs."""
    return f"{safe_env(row['env_id'])}__{row['exp_name']}__{int(row['seed'])}"


def known(value) -> bool:
    """Not missing: a run's row has None where the CSV's reads back NaN (a blank cell)."""
    return value is not None and not math.isnan(value)


def cell(value) -> str:
    return f"{value:.0f}" if known(value) else ""


def collect(args: Args) -> tuple[dict, set, set]:
    """The rows of the runs matching `args.pattern`, keyed by run_key: the runs on disk, and the
    recorded rows of those no longer on disk; the keys of the rows from disk; the keys of the
    finished runs (recorded ones are)."""
    on_disk, finished = {}, {}
    for run in report.load_matching(args.pattern):
        if report.RETURN_TAG not in run.scalars:
            continue
        row = figures(run, args)
        on_disk[run_key(row)] = row
        if run.finished:
            finished[run_key(row)] = row
    recorded = {run_key(r): r for r in read_recorded(args.recorded)}
    if args.record:
        record_new(args.recorded, FIELDS, finished, recorded)
    name_glob = os.path.basename(args.pattern)
    rows = dict(on_disk)
    for key, row in recorded.items():  # a run on disk replaces its row
        if key not in rows and fnmatch.fnmatch(key + "__0", name_glob):
            rows[key] = row
    return rows, set(on_disk), set(rows) - (set(on_disk) - set(finished))


def main(args: Args) -> int:
    rows, on_disk, _ = collect(args)
    print(
        f"| run | steps | first mean-{args.window} >= {args.high:g} | lowest after | longest below {args.low:g} "
        f"(steps) | holds (< {args.long} steps below) | mean-{args.window} at 50% | final |\n|-|-|-|-|-|-|-|-|"
    )
    failed = 0
    for key, row in sorted(rows.items()):
        source = "" if key in on_disk else " (recorded)"
        returns = f"{cell(row['half'])} | {cell(row['final'])}"
        if not known(row["learned_at"]):
            print(f"| {key}{source} | {row['last_step']:.0f} | never | | | | {returns} |")
            continue
        holds = row["longest_below"] < args.long
        failed += not holds
        print(
            f"| {key}{source} | {row['last_step']:.0f} | {row['learned_at']:.0f} | {row['lowest_after']:.0f} | "
            f"{row['longest_below']:.0f} | {'yes' if holds else 'NO'} | {returns} |"
        )
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main(tyro.cli(Args)))
