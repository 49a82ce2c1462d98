"""The baselines table: recurrent PPO against the feed-forward reference and CleanRL's published
numbers, with the anchor's statistic (each seed's mean of its last 100 training episodes, then
mean +- std over seeds).

    python benchmarks/tables/baselines.py [--runs-dir runs] [--record] [--plot baselines.png]

Groups are (env, exp name): the sweep's ppo_vanilla_baseline and ppo_vanilla_baseline_nomem,
and benchmarks/learning/ppo_mlp_reference.py's ppo_mlp_reference. Per seed: the last-100 mean, the
mean-20 at 50k, 150k, 500k and 1M steps (cleancrit.report's return at a step) and the training
seconds. ``--record`` appends the finished seeds that the CSV lacks to
benchmarks/recorded_baselines.csv, whose rows stand in for run directories no longer on disk.

The aggregate: each seed's last-100 mean normalised per task as (x - random) / (reference -
random), where reference is the feed-forward reference's mean over its seeds and random the mean
return of a uniformly random policy (20 episodes, measured here); the IQM over every (task, seed)
with a 95% stratified-bootstrap interval (cleancrit.report's). ``--plot`` draws each task's
learning curves (the mean over seeds and its 95% t-band) from the runs on disk.

The memory table, per masked task (cleancrit/<Task>-P-v5 or -V-v5): each seed's normalised
memory score (recurrent - memoryless) / (full state - memoryless), the full state being the
default agent's run of the same seed on <Task>-v5 ("n/a" where that run is not above the
memoryless one: then there is no gap for memory to close), and whether the recurrent agent is
above the memoryless one outside the seed spread (its mean - std above the other's mean + std).
"""

import csv
import dataclasses
import math
import os
import re
import sys

import gymnasium as gym
import numpy as np
import tyro

from cleancrit import report
from cleancrit.envs import check_env_id

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from seed_intervals import cpu_name  # noqa: E402

GROUPS = ("ppo_vanilla_baseline", "ppo_vanilla_baseline_nomem", "ppo_mlp_reference")
"""The study's groups, listed first; other ppo_vanilla_baseline<suffix> groups (baselines.sh
variant) follow them."""
FULL_STATE = "ppo_vanilla_baseline_rtanh"
"""The default agent's full-state runs (heads on tanh(h)), the memory score's upper end."""
AT = (50_000, 150_000, 500_000, 1_000_000)
# CleanRL's ppo_continuous_action.py, MuJoCo v4, 1M steps, 3 seeds: last-100 mean, mean +- std
# over seeds (its docs/benchmark/ppo_continuous_action.md)
CLEANRL = {"HalfCheetah": (1442, 46), "Walker2d": (2288, 572), "Hopper": (2383, 272), "InvertedPendulum": (963, 22)}
FIELDS = ("env_id", "exp_name", "seed", "last100", *(f"mean20_at_{s // 1000}k" for s in AT), "train_s", "cpu")


@dataclasses.dataclass
class Args:
    runs_dir: str = "runs"
    """folder of run directories"""
    recorded: str = "benchmarks/recorded_baselines.csv"
    """per-seed figures of earlier runs (empty string: runs/ only)"""
    record: bool = False
    """append the finished runs on disk that the CSV lacks to it"""
    plot: str | None = None
    """write each task's learning curves to this PNG"""
    random_episodes: int = 20
    """episodes of a uniformly random policy per task, for the normalised scores"""


def seed_row(run: report.Run) -> dict:
    series = run.scalars.get(report.RETURN_TAG)
    last100 = float(series.values[-100:].mean()) if series is not None and len(series.values) else math.nan
    row = {"env_id": run.env_id, "exp_name": run.exp_name, "seed": run.seed, "last100": last100}
    for step in AT:  # a run asked for `step` steps ends a rollout short of it: its end stands in
        at = min(step, run.last_step) if report.nominal_length(run) >= step else step
        row[f"mean20_at_{step // 1000}k"] = report.run_return(run, at, 20)
    return row | {"train_s": run.training_seconds(), "cpu": cpu_name()}


def cleanrl_anchor(env_id: str) -> tuple[int, int] | None:
    """CleanRL's figure for a full-state task; a masked cleancrit/ task has none (it sees less)."""
    return None if "/" in env_id else CLEANRL.get(env_id.split("-")[0])


def in_study(exp_name: str) -> bool:
    return exp_name in GROUPS or exp_name.startswith("ppo_vanilla_baseline")


def read_recorded(path: str) -> list[dict]:
    if not path or not os.path.exists(path):
        return []
    with open(path) as f:
        return [
            {k: (v if k in ("env_id", "exp_name", "cpu") else float(v) if v else math.nan) for k, v in row.items()}
            for row in csv.DictReader(f)
        ]


def record_new(path: str, fields: tuple, on_disk: dict, recorded: dict) -> None:
    """Append the rows of ``on_disk`` ({key: row}) whose keys ``recorded`` lacks to the CSV at
    ``path`` (its header first when the file is new)."""
    new = [row for key, row in sorted(on_disk.items()) if key not in recorded]
    exists = os.path.exists(path)
    with open(path, "a", newline="") as f:
        writer = csv.DictWriter(f, fields)
        if not exists:
            writer.writeheader()
        writer.writerows(new)
    print(f"recorded {len(new)} seeds in {path}")


def with_recorded(on_disk: dict, path: str, fields: tuple, record: bool) -> dict:
    """The rows of the CSV at ``path`` keyed (env_id, exp_name, seed), with the finished runs on
    disk (``on_disk``, the same keys) over them; ``record`` first appends the on-disk rows the CSV
    lacks to it."""
    recorded = {(r["env_id"], r["exp_name"], int(r["seed"])): r for r in read_recorded(path)}
    if record:
        record_new(path, fields, on_disk, recorded)
    return recorded | on_disk  # a run on disk replaces its recorded row


def mean_std(values) -> str:
    v = np.array([x for x in values if np.isfinite(x)])
    if not len(v):
        return "-"
    return f"{v.mean():.0f}" + (f" +- {v.std(ddof=1):.0f}" if len(v) > 1 else "") + f" (n={len(v)})"


def random_return(env_id: str, episodes: int, seed: int = 0) -> float:
    """The mean return of uniformly random actions over ``episodes`` episodes."""
    check_env_id(env_id)
    env = gym.make(env_id)
    env.action_space.seed(seed)
    total = 0.0
    for i in range(episodes):
        env.reset(seed=seed + i)
        done = False
        while not done:
            _, reward, term, trunc, _ = env.step(env.action_space.sample())
            total, done = total + float(reward), term or trunc
    env.close()
    return total / episodes


def aggregate(rows: dict, episodes: int, reps: int = 2000) -> list[str]:
    """The normalised-score table: per group, the IQM over (task, seed) with its interval."""

    def by(env, group):
        return [r["last100"] for (e, g, _), r in rows.items() if e == env and g == group]

    tasks = sorted({e for (e, g, _) in rows if g == "ppo_mlp_reference"})
    lines = ["| task | random | reference | group | normalised last-100, per seed |", "|---|---|---|---|---|"]
    per_group: dict[str, list[np.ndarray]] = {}
    for env in tasks:
        lo, hi = random_return(env, episodes), float(np.nanmean(by(env, "ppo_mlp_reference")))
        for group in sorted({g for (e, g, _) in rows if e == env and g != "ppo_mlp_reference"}):
            scores = (np.array(by(env, group)) - lo) / (hi - lo)
            per_group.setdefault(group, []).append(scores[np.isfinite(scores)])
            lines.append(f"| {env} | {lo:.0f} | {hi:.0f} | {group} | " + " / ".join(f"{x:.2f}" for x in scores) + " |")
    lines += ["", "| group | tasks | runs | IQM of normalised last-100 [95% CI] |", "|---|---|---|---|"]
    for group, scores in sorted(per_group.items()):
        scores = [s for s in scores if len(s)]
        ci = report.stratified_bootstrap(scores, reps, seed=0)["IQM"]
        lines.append(
            f"| {group} | {len(scores)} | {sum(map(len, scores))} | "
            f"{ci['estimate']:.2f} [{ci['low']:.2f}, {ci['high']:.2f}] |"
        )
    return lines


def above_outside_spread(values, others) -> str:
    """Whether ``values`` sit above ``others`` outside the seed spread: "yes" when their mean - std
    is above the others' mean + std (sample std, finite values), "no" when not, "-" with fewer
    than two of either."""
    a, b = (np.array([x for x in v if np.isfinite(x)]) for v in (values, others))
    if len(a) < 2 or len(b) < 2:
        return "-"
    return "yes" if a.mean() - a.std(ddof=1) > b.mean() + b.std(ddof=1) else "no"


def memory_table(rows: dict) -> list[str]:
    """Per masked task: recurrent and memoryless last-100 (mean +- std), the per-seed memory
    scores against the full-state run of the same seed, and whether the two spreads separate."""
    lines = [
        "| task | recurrent | memoryless | full state | memory score, per seed | recurrent above outside the spread |",
        "|---|---|---|---|---|---|",
    ]

    def last100(env_id, group):
        return {s: r["last100"] for (e, g, s), r in rows.items() if e == env_id and g == group}

    for env in sorted({e for (e, _, _) in rows}):
        masked = re.fullmatch(r"cleancrit/(\w+)-[PV]-v5", env)
        if not masked:
            continue
        rec, mem = last100(env, GROUPS[0]), last100(env, GROUPS[1])
        full = last100(f"{masked[1]}-v5", FULL_STATE)
        scores = [
            f"{(rec[s] - mem[s]) / (full[s] - mem[s]):.2f}" if full[s] > mem[s] else "n/a"
            for s in sorted(rec.keys() & mem.keys() & full.keys())
        ]
        lines.append(
            f"| {env} | {mean_std(rec.values())} | {mean_std(mem.values())} | {mean_std(full.values())} | "
            + (" / ".join(scores) or "-")
            + f" | {above_outside_spread(rec.values(), mem.values())} |"
        )
    return lines


def plot(runs: list[report.Run], path: str) -> None:
    """Each task's learning curves, every study group in one panel."""
    notes: list[str] = []
    groups = report.group_runs(runs, notes)
    envs = sorted({g.env_id for g in groups})
    fig, axes = report.panel_grid(len(envs))
    settings = report.Args(runs_dir="")
    for ax, env in zip(axes, envs):
        report.plot_curves(ax, [g for g in groups if g.env_id == env], report.RETURN_TAG, settings)
        ax.set(title=env, ylabel="episodic return (mean of last 20)")
    fig.tight_layout()
    fig.savefig(path)
    report.plt.close(fig)
    print(f"wrote {path}")


def main(args: Args) -> int:
    try:
        paths = report.find_runs(args.runs_dir, "*__ppo_*")
    except report.ReportError:
        paths = []
    loaded = [r for r in map(report.load_run, paths) if r is not None and in_study(r.exp_name)]
    runs = [r for r in loaded if r.finished]
    on_disk = {(r.env_id, r.exp_name, r.seed): seed_row(r) for r in runs}
    rows = with_recorded(on_disk, args.recorded, FIELDS, args.record)
    print(
        "| task | group | seeds | last-100 mean | "
        + " | ".join(f"mean-20 at {s // 1000}k" for s in AT)
        + " | train s | CleanRL (v4, 1M) |\n|"
        + "---|" * (6 + len(AT))
    )
    for env in sorted({k[0] for k in rows}):
        anchor = cleanrl_anchor(env)
        variants = sorted({g for (e, g, _) in rows if e == env and g not in GROUPS})
        for group in (*GROUPS, *variants):
            seeds = [row for (e, g, _), row in sorted(rows.items()) if e == env and g == group]
            if not seeds:
                continue
            cells = [mean_std([r["last100"] for r in seeds])]
            cells += [mean_std([r[f"mean20_at_{s // 1000}k"] for r in seeds]) for s in AT]
            cells.append(mean_std([r["train_s"] for r in seeds]))
            cleanrl = f"{anchor[0]} +- {anchor[1]}" if anchor and group in GROUPS[::2] else ""
            print(f"| {env} | {group} | {len(seeds)} | " + " | ".join(cells) + f" | {cleanrl} |")
    print()
    print("\n".join(memory_table(rows)))
    print()
    print("\n".join(aggregate(rows, args.random_episodes)))
    if args.plot:
        plot(loaded, args.plot)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(tyro.cli(Args)))
