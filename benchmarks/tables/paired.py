"""Variants against a baseline seed by seed: steps to a score, final return and the core's state,
with paired Wilcoxon signed-rank tests and 95% intervals of the median difference.

    python benchmarks/tables/paired.py --env-id InvertedPendulum-v5 --threshold 900 \\
        --baseline ppo_vanilla_eq18lead --include "*_eq18lead"

Runs are read by cleancrit.report (its steps-to-score and return-at-step); statistics come from
cleancrit.stats. A seed that never reaches the score counts as the run's length in the paired
steps test (a lower bound, so the test can only understate how much slower it was) and is
marked with >=. lambda_max and rms h are crit/lyapunov_max and crit/hidden_rms: their mean over
the second half of training and their last value.
"""

import dataclasses
import fnmatch
import math
import os
import sys

import numpy as np
import tyro

from cleancrit import report, stats

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lyapunov_window import second_half  # noqa: E402  (one "second half" for every table)


@dataclasses.dataclass
class Args:
    env_id: str = "InvertedPendulum-v5"
    """the task, as the scripts' --env-id spells it"""
    baseline: str = "ppo_vanilla"
    """exp name of the baseline group"""
    include: str = "*"
    """glob on the exp names of the variants to compare with it"""
    threshold: float = 900.0
    """score: the mean of the last `window` episodic returns reaching it"""
    window: int = 20
    """episodes in the rolling mean"""
    runs_dir: str = "runs"
    """folder of run directories"""


@dataclasses.dataclass
class SeedRow:
    seed: int
    steps: float  # NaN: not reached
    length: int
    final: float
    seconds: float
    lyap_half: float
    lyap_last: float
    h_half: float
    h_last: float
    p4: float
    p9: float


def second_half_and_last(run: report.Run, tag: str) -> tuple[float, float]:
    """The mean over the second half (lyapunov_window's) and the last value of ``tag``."""
    read = second_half(run, tag)
    if read is None:
        return math.nan, math.nan
    values, late = read
    return (float(late.mean()) if len(late) else math.nan), float(values[-1])


def last(run: report.Run, tag: str) -> float:
    series = run.scalars.get(tag)
    return float(series.values[-1]) if series is not None and len(series.values) else math.nan


def seed_row(run: report.Run, args: Args) -> SeedRow:
    steps, _ = report.time_to_threshold(run, args.threshold, args.window)
    return SeedRow(
        run.seed,
        steps,
        report.nominal_length(run),
        report.run_return(run, run.last_step, args.window),
        run.training_seconds(),
        *second_half_and_last(run, "crit/lyapunov_max"),
        *second_half_and_last(run, "crit/hidden_rms"),
        last(run, "crit/p4"),
        last(run, "crit/p9"),
    )


def interval(values, digits: int = 0, scale: float = 1.0) -> str:
    mean, half = stats.t_interval(np.asarray(values) / scale)
    if math.isnan(mean):
        return "-"
    return f"{mean:.{digits}f}" + ("" if math.isnan(half) else f" +- {half:.{digits}f}")


def paired_line(name: str, base: list[float], other: list[float], digits: int = 0) -> str:
    c = stats.paired_comparison(base, other)
    if c["median_diff"] is None:
        return f"| {name} | no pairs |"
    ci = "-" if c["low"] is None else f"[{c['low']:.{digits}f}, {c['high']:.{digits}f}]"
    p = "-" if c["p"] is None else f"{c['p']:.3f}"
    return (
        f"| {name} | {c['n']} | {c['below']} lower, {c['above']} higher | {c['median_diff']:+.{digits}f} | {ci} | {p} |"
    )


def steps_cell(row: SeedRow) -> str:
    return f"{row.steps:,.0f}" if np.isfinite(row.steps) else f">= {row.length:,}"


def compare(base: dict[int, SeedRow], other: dict[int, SeedRow], name: str, args: Args) -> list[str]:
    seeds = sorted(set(base) & set(other))
    lines = [
        f"### {name} against {args.baseline} ({args.env_id}, seeds {', '.join(map(str, seeds))})",
        "",
        f"| seed | steps to {args.threshold:g}, base / variant | final mean-{args.window}, base / variant | "
        "lambda_max 2nd half, base / variant | rms h 2nd half, base / variant | p4 / p9 at the end, base; variant | "
        "train s, base / variant |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in seeds:
        b, v = base[s], other[s]
        lines.append(
            f"| {s} | {steps_cell(b)} / {steps_cell(v)} | {b.final:.0f} / {v.final:.0f} | "
            f"{b.lyap_half:+.3f} / {v.lyap_half:+.3f} | {b.h_half:.3f} / {v.h_half:.3f} | "
            f"{b.p4:.4f} / {b.p9:.4f}; {v.p4:.4f} / {v.p9:.4f} | {b.seconds:.0f} / {v.seconds:.0f} |"
        )
    B, V = [base[s] for s in seeds], [other[s] for s in seeds]
    reached = lambda rows: sum(np.isfinite(r.steps) for r in rows)  # noqa: E731
    censored = lambda rows: [r.steps if np.isfinite(r.steps) else r.length for r in rows]  # noqa: E731
    lines += [
        "",
        f"Reached {args.threshold:g}: {reached(B)} / {reached(V)} of {len(seeds)}. "
        f"Means +- 95% t-interval, base / variant: steps (reached) {interval([r.steps for r in B], 1, 1e3)}k / "
        f"{interval([r.steps for r in V], 1, 1e3)}k; final {interval([r.final for r in B])} / "
        f"{interval([r.final for r in V])}; lambda_max 2nd half {interval([r.lyap_half for r in B], 3)} / "
        f"{interval([r.lyap_half for r in V], 3)}; rms h 2nd half {interval([r.h_half for r in B], 3)} / "
        f"{interval([r.h_half for r in V], 3)}; train s {interval([r.seconds for r in B])} / "
        f"{interval([r.seconds for r in V])}.",
        "",
        "| paired (variant - base) | pairs | seeds | median difference (Hodges-Lehmann) | 95% interval | Wilcoxon p |",
        "|---|---|---|---|---|---|",
        paired_line(f"steps to {args.threshold:g} (unreached = run length)", censored(B), censored(V)),
        paired_line(f"final mean-{args.window}", [r.final for r in B], [r.final for r in V]),
        paired_line("lambda_max, 2nd half", [r.lyap_half for r in B], [r.lyap_half for r in V], 3),
        paired_line("rms h, 2nd half", [r.h_half for r in B], [r.h_half for r in V], 3),
        "",
    ]
    return lines


def main(args: Args) -> int:
    try:
        paths = report.find_runs(args.runs_dir)
    except report.ReportError as e:
        raise SystemExit(f"paired: {e}") from None
    runs = [r for r in map(report.load_run, paths) if r is not None and r.env_id == args.env_id and r.complete]
    groups: dict[str, dict[int, SeedRow]] = {}
    for run in sorted(runs, key=lambda r: r.start_time):  # a later run of the same seed wins
        if run.exp_name == args.baseline or fnmatch.fnmatch(run.exp_name, args.include):
            groups.setdefault(run.exp_name, {})[run.seed] = seed_row(run, args)
    if args.baseline not in groups:
        raise SystemExit(f"paired: no finished {args.env_id} runs named {args.baseline!r} under {args.runs_dir}")
    for name in sorted(set(groups) - {args.baseline}):
        print("\n".join(compare(groups[args.baseline], groups[name], name, args)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(tyro.cli(Args)))
