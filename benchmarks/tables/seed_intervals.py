"""Per group of seeds: steps to a score and final return with 95% t-intervals, and the largest
Lyapunov exponent over the second half of training. Seeds come from runs/ and from a CSV of
seeds measured earlier whose run directories are no longer on this disk (the tables of
benchmarks/results/, `benchmarks/recorded_seeds.csv`); a run on disk replaces its CSV row.

    python benchmarks/tables/seed_intervals.py --pattern "runs/InvertedPendulum-v5__ppo_*_dr*" --threshold 900
    python benchmarks/tables/seed_intervals.py --pattern "runs/cleancrit-CartPoleNoVel*" --threshold 475 \
        --env-id cleancrit/CartPoleNoVel-v1
    python benchmarks/tables/seed_intervals.py --pattern "runs/InvertedPendulum-v5__*" --record  # keep new runs

"steps to T" averages the seeds that reached T (the column says how many did); the interval is
the mean +- t(0.975, n - 1) s / sqrt(n). Runs without done.json (unfinished) are left out; a
missing second-half value means the CSV did not record it or the run did not log the tag.
"""

import csv
import dataclasses
import fnmatch
import glob
import math
import os
import platform
import sys

import tyro

from cleancrit import report, stats

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lyapunov_window import second_half  # noqa: E402


@dataclasses.dataclass
class Args:
    pattern: str = "runs/*"
    """glob of run directories"""
    threshold: float = 900.0
    """score: first step at which the mean of the last `window` episodic returns reaches it"""
    window: int = 20
    """episodes in the rolling mean"""
    recorded: str = "benchmarks/recorded_seeds.csv"
    """CSV of seeds measured earlier (empty string: runs/ only)"""
    env_id: str = "InvertedPendulum-v5"
    """the task: the CSV rows and runs to take (the env id as the scripts' --env-id spells it)"""
    include: str = "*"
    """glob on the experiment name: the groups to show"""
    per_seed: bool = False
    """also print one row per seed"""
    record: bool = False
    """append the finished runs on disk that the CSV lacks to it (run directories do not outlive
    a machine; the CSV keeps their numbers beside benchmarks/results/' tables)"""


@dataclasses.dataclass
class Seed:
    exp_name: str
    seed: int
    steps_to: float  # nan: not reached
    final: float
    best: float
    lyap_half: float  # crit/lyapunov_max, second-half mean (nan: not known)
    estimate_half: float  # crit/lyap_estimate, second-half mean (nan: not logged)
    source: str
    lyap_last: float = math.nan  # crit/lyapunov_max's last value


def second_half_mean(run: report.Run, tag: str) -> float:
    read = second_half(run, tag)
    return math.nan if read is None else float(read[1].mean())


def from_run(path: str, env_id: str, threshold: float, window: int) -> Seed | None:
    run = report.load_run(path)
    if run is None or "charts/episodic_return" not in run.scalars or run.env_id != env_id:
        return None
    series = run.scalars["charts/episodic_return"]
    returns = series.values
    best = max(returns[max(0, i + 1 - window) : i + 1].mean() for i in range(len(returns)))  # as summarize.py
    hit = stats.steps_to_score(series.steps, returns, threshold, window)
    lyap = run.scalars.get("crit/lyapunov_max")
    return Seed(
        exp_name=run.exp_name,
        seed=run.seed,
        steps_to=float(series.steps[hit]) if hit is not None else math.nan,
        final=float(returns[-window:].mean()),
        best=float(best),
        lyap_half=second_half_mean(run, "crit/lyapunov_max"),
        estimate_half=second_half_mean(run, "crit/lyap_estimate"),
        source="runs",
        lyap_last=float(lyap.values[-1]) if lyap is not None and len(lyap.values) else math.nan,
    )


def from_csv(path: str, env_id: str) -> list[Seed]:
    def number(text: str) -> float:
        return float(text) if text.strip() else math.nan

    with open(path) as f:
        return [
            Seed(
                row["exp_name"],
                int(row["seed"]),
                number(row["steps_to_threshold"]),
                number(row["final"]),
                number(row["best"]),
                number(row["lyapunov_half_mean"]),
                number(row["lyap_estimate_half_mean"]),
                "csv",
                number(row["lyapunov_last"]),
            )
            for row in csv.DictReader(f)
            if row["env_id"] == env_id
        ]


def cpu_name() -> str:
    """This machine's CPU model (runs on another CPU follow another trajectory: other kernels)."""
    try:
        with open("/proc/cpuinfo") as f:
            return next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), "unknown")
    except OSError:  # not Linux
        return platform.processor() or "unknown"


def record(path: str, env_id: str, seeds: list[Seed]) -> None:
    """Append ``seeds`` to the CSV (the current code trains with the hand-written backward)."""

    def cell(value: float, digits: int) -> str:
        return "" if math.isnan(value) else f"{value:.{digits}f}"

    with open(path, "a") as f:
        for s in seeds:
            steps = "" if math.isnan(s.steps_to) else f"{s.steps_to:.0f}"
            f.write(
                f"{env_id},{s.exp_name},{s.seed},handwritten,{steps},{s.final:.1f},{s.best:.1f},"
                f"{cell(s.lyap_last, 3)},{cell(s.lyap_half, 3)},{cell(s.estimate_half, 3)},{cpu_name()}\n"
            )
        print(f"recorded {len(seeds)} runs in {path}")


def interval(values: list[float]) -> str:
    mean, half = stats.t_interval(values)
    if math.isnan(mean):
        return "-"
    return f"{mean:.0f}" if math.isnan(half) else f"{mean:.0f} +- {half:.0f}"


def spread(values: list[float]) -> str:
    known = [v for v in values if not math.isnan(v)]
    if not known:
        return "-"
    return ", ".join(f"{v:+.3f}" for v in known) + (
        f" ({len(known)} of {len(values)})" if len(known) < len(values) else ""
    )


def main(args: Args) -> None:
    seeds = {}
    if args.recorded:
        seeds = {(s.exp_name, s.seed): s for s in from_csv(args.recorded, args.env_id)}
    new = []
    for path in sorted(glob.glob(args.pattern)):
        if not os.path.exists(os.path.join(path, "done.json")):  # unfinished (or still running)
            continue
        if s := from_run(path, args.env_id, args.threshold, args.window):
            if (s.exp_name, s.seed) not in seeds:
                new.append(s)
            seeds[(s.exp_name, s.seed)] = s
    if args.record and new:
        record(args.recorded, args.env_id, new)
    groups: dict[str, list[Seed]] = {}
    for s in sorted(seeds.values(), key=lambda s: (s.exp_name, s.seed)):
        if fnmatch.fnmatch(s.exp_name, args.include):
            groups.setdefault(s.exp_name, []).append(s)
    t = f"{args.threshold:g}"
    if args.per_seed:
        print(
            f"| group | seed | from | steps to {t} | final (best) | lyapunov_max, 2nd half | lyap_estimate, 2nd half |"
        )
        print("|-|-|-|-|-|-|-|")
        for name, group in groups.items():
            for s in group:
                reached = "not reached" if math.isnan(s.steps_to) else f"{s.steps_to:.0f}"
                print(
                    f"| `{name}` | {s.seed} | {s.source} | {reached} | {s.final:.1f} ({s.best:.1f}) | "
                    f"{spread([s.lyap_half])} | {spread([s.estimate_half])} |"
                )
        print()
    print(
        f"| group | seeds | reached {t} | steps to {t} (reached seeds) | final mean-{args.window} | "
        "lyapunov_max, 2nd-half means | lyap_estimate, 2nd-half means |"
    )
    print("|-|-|-|-|-|-|-|")
    for name, group in groups.items():
        reached = [s.steps_to for s in group if not math.isnan(s.steps_to)]
        estimates = [s.estimate_half for s in group]
        print(
            f"| `{name}` | {','.join(str(s.seed) for s in group)} | {len(reached)} of {len(group)} | "
            f"{interval(reached)} | {interval([s.final for s in group])} | {spread([s.lyap_half for s in group])} | "
            f"{spread(estimates)} |"
        )


if __name__ == "__main__":
    main(tyro.cli(Args))
