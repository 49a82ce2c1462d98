"""The headline study's table (benchmarks/learning/headline.sh): each variant of recurrent PPO
against the vanilla runs at the same defaults, per task, with the paper's statistics, and the
aggregate over tasks.

    python benchmarks/tables/headline.py [--runs-dir runs] [--record]

Groups: every ``ppo_*_headline*`` exp name, and per task the vanilla one: the first of
``--baselines`` the task has (ppo_vanilla_baseline_rtanh and, on the masked tasks,
ppo_vanilla_baseline from benchmarks/learning/baselines.sh; ppo_vanilla_headline on
MountainCar), labelled "vanilla". Per seed: the last-100 mean
(the baselines' statistic), the mean-20 at 50% of training (Fig. 8's), the crit/ diagnostics
at the end (p4..p10, the mean violation, the largest Lyapunov exponent, rho(I + dt W), the state
RMS) and the mean-20 curve every 10k steps with the training seconds there. ``--record`` appends
the finished runs the CSV lacks to benchmarks/recorded_headline.csv, whose rows stand in for run
directories no longer on disk (a run on disk replaces its row).

Table 1's statistic: the threshold is the lower of the two converged scores (the mean over
seeds of the final mean-20, variant and vanilla); steps and training seconds to it are each
seed's first 10k-step point at or above it, averaged over the seeds that reach it.

The aggregate: each seed's last-100 normalised per task by (x - random) / (reference - random),
as benchmarks/tables/baselines.py (the reference: the feed-forward runs' mean in
benchmarks/recorded_baselines.csv), the IQM over (task, seed) with a 95% stratified-bootstrap
interval, and the probability that a variant's run beats a vanilla run on the same task
(last-100; cleancrit.stats.probability_of_improvement), over the tasks both have.
"""

import csv
import dataclasses
import fnmatch
import math
import os
import sys

import numpy as np
import tyro

from cleancrit import report, stats

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from baselines import random_return, read_recorded, record_new  # noqa: E402
from seed_intervals import cpu_name  # noqa: E402

GRID = 10_000  # steps between the recorded curve's points
END_TAGS = {  # column: the crit/ tag whose last value it records
    "p4": "crit/p4",
    "p5": "crit/p5",
    "p9": "crit/p9",
    "p10": "crit/p10",
    "violation": "crit/mean_violation",
    "lyapunov": "crit/lyapunov_max",
    "rho": "crit/rho_I_plus_dtW",
    "hidden_rms": "crit/hidden_rms",
}
FIELDS = ("env_id", "exp_name", "seed", "last100", "final20", "half20", *END_TAGS, "train_s", "curve", "curve_s", "cpu")


@dataclasses.dataclass
class Args:
    runs_dir: str = "runs"
    """folder of run directories"""
    baselines: tuple[str, ...] = ("ppo_vanilla_baseline_rtanh", "ppo_vanilla_baseline", "ppo_vanilla_headline")
    """exp names of the vanilla group; per task the first one it has"""
    include: str = "ppo_*_headline*"
    """exp names of the variants (a glob)"""
    recorded: str = "benchmarks/recorded_headline.csv"
    """per-seed figures of earlier runs (empty string: runs/ only)"""
    references: str = "benchmarks/recorded_baselines.csv"
    """the feed-forward reference's seeds, for the normalised scores"""
    record: bool = False
    """append the finished runs on disk that the CSV lacks to it"""
    random_episodes: int = 20
    """episodes of a uniformly random policy per task, for the normalised scores"""
    reps: int = 2000
    """bootstrap resamples"""


def seed_row(run: report.Run) -> dict:
    series = run.scalars[report.RETURN_TAG]
    points = np.arange(GRID, run.last_step + 1, GRID)
    curve = report.return_at(series, points, 20)
    at = np.minimum(np.searchsorted(series.steps, points), len(series.steps) - 1)  # the episode ending there
    seconds = [run.seconds_at(p, series.wall_times[i]) for p, i in zip(points, at)]
    row = {
        "env_id": run.env_id,
        "exp_name": run.exp_name,
        "seed": run.seed,
        "last100": float(series.values[-100:].mean()),
        "final20": report.run_return(run, run.last_step, 20),
        "half20": report.run_return(run, 0.5 * report.nominal_length(run), 20),
    }
    for column, tag in END_TAGS.items():
        row[column] = float(run.scalars[tag].values[-1]) if tag in run.scalars else math.nan
    return row | {
        "train_s": run.training_seconds(),
        "curve": ";".join(f"{v:.1f}" for v in curve),
        "curve_s": ";".join(f"{s:.0f}" for s in seconds),
        "cpu": cpu_name(),
    }


def parse(row: dict) -> dict:
    """A CSV row with its numbers as floats and its curves as arrays."""
    out = {
        k: v if k in ("env_id", "exp_name", "cpu", "curve", "curve_s") else math.nan if v in ("", None) else float(v)
        for k, v in row.items()
    }
    for key in ("curve", "curve_s"):
        out[key] = np.array([float(x) for x in row[key].split(";")]) if row[key] else np.array([])
    return out


def to_threshold(row: dict, threshold: float) -> tuple[float, float]:
    """(steps, training seconds) at the first curve point at or above ``threshold``."""
    hits = np.flatnonzero(row["curve"] >= threshold)
    return (GRID * (hits[0] + 1), row["curve_s"][hits[0]]) if len(hits) else (math.nan, math.nan)


def mean_std(values, digits: int = 0) -> str:
    v = np.array([x for x in values if np.isfinite(x)])
    if not len(v):
        return "-"
    return f"{v.mean():.{digits}f}" + (f" +- {v.std(ddof=1):.{digits}f}" if len(v) > 1 else "")


def table(rows: dict, baseline: str) -> list[str]:
    """Per task and group, one row; a variant's Table 1 columns give its seeds and vanilla's
    at the variant's threshold, "reached" the seeds that reached it (variant / vanilla)."""
    lines = [
        "| task | variant | seeds | last-100 | mean-20 at 50% | threshold | reached | steps to it | vanilla's steps "
        "| seconds to it | vanilla's seconds | p4 / p9 at the end | violation | Lyapunov | rho(I + W) | state RMS |",
        "|" + "---|" * 16,
    ]
    for env in sorted({e for (e, _, _) in rows}):
        vanilla = [r for (e, g, _), r in sorted(rows.items()) if e == env and g == baseline]
        for group in [baseline] + sorted({g for (e, g, _) in rows if e == env and g != baseline}):
            seeds = [r for (e, g, _), r in sorted(rows.items()) if e == env and g == group]
            if not seeds:
                continue
            threshold = min(
                np.mean([r["final20"] for r in seeds]), np.mean([r["final20"] for r in vanilla] or [np.inf])
            )
            hits = [h for h in (to_threshold(r, threshold) for r in seeds) if np.isfinite(h[0])]
            base = [h for h in (to_threshold(r, threshold) for r in vanilla) if np.isfinite(h[0])]
            lines.append(
                f"| {env} | {group} | {len(seeds)} | {mean_std([r['last100'] for r in seeds])} "
                f"| {mean_std([r['half20'] for r in seeds])} | {threshold:.0f} "
                f"| {len(hits)} of {len(seeds)} / {len(base)} of {len(vanilla)} "
                f"| {mean_std([h[0] for h in hits])} | {mean_std([h[0] for h in base])} "
                f"| {mean_std([h[1] for h in hits])} | {mean_std([h[1] for h in base])} "
                f"| {mean_std([r['p4'] for r in seeds], 3)} / {mean_std([r['p9'] for r in seeds], 3)} "
                f"| {mean_std([r['violation'] for r in seeds], 3)} | {mean_std([r['lyapunov'] for r in seeds], 3)} "
                f"| {mean_std([r['rho'] for r in seeds], 2)} | {mean_std([r['hidden_rms'] for r in seeds], 2)} |"
            )
    return lines


def aggregate(rows: dict, baseline: str, references: dict, episodes: int, reps: int) -> list[str]:
    """Per variant: the IQM of the normalised last-100 over the tasks it shares with vanilla and
    the reference, and the probability of improvement over vanilla over every task it shares
    with vanilla (a task without a reference, as the masked ones, counts there too)."""

    def scores(env, group):
        return np.array([r["last100"] for (e, g, _), r in rows.items() if e == env and g == group])

    lines = [
        "| variant | tasks with a reference | runs there | IQM of normalised last-100 [95% CI] "
        "| P(beats vanilla) [95% CI] | tasks with vanilla |",
        "|---|---|---|---|---|---|",
    ]
    with_vanilla = sorted({e for (e, _, _) in rows if len(scores(e, baseline))})
    shared = [e for e in with_vanilla if e in references]
    bounds = {env: (random_return(env, episodes), references[env]) for env in shared}  # (random, reference)
    for group in [baseline] + sorted({g for (_, g, _) in rows if g != baseline}):
        compared = [e for e in with_vanilla if len(scores(e, group))]
        if not compared:
            continue
        better = stats.probability_of_improvement(
            [scores(e, group) for e in compared], [scores(e, baseline) for e in compared], reps
        )
        tasks = [e for e in shared if len(scores(e, group))]
        if tasks:
            norm = [(scores(env, group) - bounds[env][0]) / (bounds[env][1] - bounds[env][0]) for env in tasks]
            iqm = report.stratified_bootstrap(norm, reps, seed=0)["IQM"]
            iqm_cells = (
                f"{len(tasks)} | {sum(map(len, norm))} | {iqm['estimate']:.2f} [{iqm['low']:.2f}, {iqm['high']:.2f}]"
            )
        else:
            iqm_cells = "0 | 0 | -"
        lines.append(
            f"| {group} | {iqm_cells} "
            f"| {better['estimate']:.2f} [{better['low']:.2f}, {better['high']:.2f}] | {len(compared)} |"
        )
    return lines


def label_vanilla(rows: dict, baselines: tuple[str, ...]) -> dict:
    """The rows with each task's vanilla group (the first of ``baselines`` it has) renamed
    "vanilla" and the task's other ``baselines`` groups left out."""
    out = {}
    for env in {e for (e, _, _) in rows}:
        groups = {g for (e, g, _) in rows if e == env}
        vanilla = next((b for b in baselines if b in groups), None)
        for (e, g, seed), r in rows.items():
            if e == env and (g == vanilla or g not in baselines):
                out[(e, "vanilla" if g == vanilla else g, seed)] = r
    return out


def main(args: Args) -> int:
    def in_study(exp_name: str) -> bool:
        return exp_name in args.baselines or fnmatch.fnmatch(exp_name, args.include)

    try:
        paths = report.find_runs(args.runs_dir, "*__ppo_*")
    except report.ReportError:
        paths = []
    runs = [r for r in map(report.load_run, paths) if r is not None and r.finished and in_study(r.exp_name)]
    on_disk = {(r.env_id, r.exp_name, r.seed): seed_row(r) for r in runs}
    recorded = {}
    if args.recorded and os.path.exists(args.recorded):
        with open(args.recorded) as f:
            recorded = {(r["env_id"], r["exp_name"], int(r["seed"])): r for r in csv.DictReader(f)}
    if args.record:
        record_new(args.recorded, FIELDS, on_disk, recorded)
    rows = label_vanilla({k: parse(v) for k, v in (recorded | on_disk).items() if in_study(k[1])}, args.baselines)
    reference_runs = [r for r in read_recorded(args.references) if r["exp_name"] == "ppo_mlp_reference"]
    references = {
        e: float(np.mean([r["last100"] for r in reference_runs if r["env_id"] == e]))
        for e in {r["env_id"] for r in reference_runs}
    }
    print("\n".join(table(rows, "vanilla")))
    print()
    print("\n".join(aggregate(rows, "vanilla", references, args.random_episodes, args.reps)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(tyro.cli(Args)))
