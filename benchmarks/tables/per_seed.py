"""The per-seed figures that the off-policy write-up quotes beside the group means, from the runs on disk.

    python benchmarks/tables/per_seed.py "runs/InvertedPendulum-v5__sac_*_fig8*"

Per run: its last step (so an unfinished run shows how far it is), the highest training mean of
the last `window` episodes at any episode end, the best single episode, the best and the last
deterministic evaluation (charts/eval_return), and the first and last logged value of each
criticality diagnostic in `tags` (report.finite_ends: a NaN is skipped).
Then, per experiment name, the range of each column over its seeds. Only runs on disk:
benchmarks/recorded_offpolicy.csv keeps the Fig. 8 statistic, not these.
"""

import collections
import dataclasses

import numpy as np
import tyro

from cleancrit import report


@dataclasses.dataclass
class Args:
    pattern: tyro.conf.Positional[str] = "runs/InvertedPendulum-v5__*_fig8*"
    """glob of run directories"""
    window: int = 20
    """episodes in the rolling mean"""
    tags: tuple[str, ...] = ("crit/lyapunov_max", "crit/rho_I_plus_dtW", "crit/p4", "crit/p9")
    """diagnostics shown as first -> last"""


def figures(run: report.Run, args: Args) -> dict:
    """One run's columns: name -> a number, or a (first, last) pair for a diagnostic."""
    episodes = run.scalars[report.RETURN_TAG]
    rolling = report.return_at(episodes, episodes.steps, args.window)
    evals = run.scalars.get(report.EVAL_RETURN_TAG)
    eval_values = evals.values if evals is not None and len(evals.values) else [np.nan]
    return {
        "steps": float(run.last_step),
        f"peak mean-{args.window}": float(np.nanmax(rolling)) if len(rolling) else np.nan,
        "best episode": float(np.max(episodes.values)) if len(episodes.values) else np.nan,
        "best eval": float(np.max(eval_values)),
        "last eval": float(eval_values[-1]),
        **{
            tag.removeprefix("crit/"): report.finite_ends(run.scalars[tag].values if tag in run.scalars else [])
            for tag in args.tags
        },
    }


def number(x: float) -> str:
    if not np.isfinite(x):
        return ""
    return f"{x:.0f}" if abs(x) >= 100 else f"{x:.3g}"


def cell(value) -> str:
    if isinstance(value, tuple):
        return "" if not np.isfinite(value[0]) else f"{number(value[0])} -> {number(value[1])}"
    return number(value)


def spread(values: list) -> str:
    """'lo..hi' over the seeds (each end of a first -> last pair on its own)."""
    if values and isinstance(values[0], tuple):
        firsts, lasts = zip(*values)
        return "" if not np.isfinite(firsts).any() else f"{spread(list(firsts))} -> {spread(list(lasts))}"
    finite = [v for v in values if np.isfinite(v)]
    if not finite:
        return ""
    lo, hi = min(finite), max(finite)
    return number(lo) if number(lo) == number(hi) else f"{number(lo)}..{number(hi)}"


def table(rows: dict[str, dict]) -> str:
    """The run rows, then one range row per experiment name (run names are env__exp__seed__time)."""
    columns = list(next(iter(rows.values())))
    lines = ["| run | " + " | ".join(columns) + " |", "|-|" + "-|" * len(columns)]
    groups = collections.defaultdict(list)
    for name, row in sorted(rows.items()):
        lines.append(f"| {name} | " + " | ".join(cell(row[c]) for c in columns) + " |")
        groups["__".join(name.split("__")[:2])].append(row)
    for group, members in sorted(groups.items()):
        cells = " | ".join(spread([m[c] for m in members]) for c in columns)
        lines.append(f"| **{group}**, {len(members)} seeds | {cells} |")
    return "\n".join(lines)


def main(args: Args) -> int:
    runs = [run for run in report.load_matching(args.pattern) if report.RETURN_TAG in run.scalars]
    rows = {run.name: figures(run, args) for run in runs}
    if not rows:
        print(f"error: no run directory with episodic returns matches {args.pattern!r}")
        return 2
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(tyro.cli(Args)))
