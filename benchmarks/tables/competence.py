"""The competence table: recurrent TD3 and SAC at --preset cpu against their feed-forward
yardsticks on HalfCheetah-v5, and against --no-memory on cleancrit/HalfCheetah-P-v5
(benchmarks/learning/offpolicy_competence.sh, 300k steps).

    python benchmarks/tables/competence.py [--runs-dir runs] [--record]

Groups per algorithm A: A_vanilla_competence (recurrent), A_vanilla_competence_nomem and
A_mlp_reference (benchmarks/learning/offpolicy_mlp_reference.py). Per seed: the mean-20 at 100k
and 200k, the end (the mean of the run's last 20 training episodes) and the training seconds.
``--record`` appends the finished seeds that the CSV lacks to benchmarks/recorded_competence.csv,
whose rows stand in for run directories no longer on disk; probes (exp names
A_vanilla_competence_probe*: a flag tried beside the study) are recorded and listed apart.

The verdicts, on the end return: on a full-state task the recurrent agent's share of its
yardstick, mean over mean (the goal: 0.8 or more; "n/a" where the yardstick's mean is not
positive), and per seed against the yardstick's same seed; on a masked task whether the
recurrent agent is above the memoryless one outside the seed spread.
"""

import dataclasses
import os
import sys

import numpy as np
import tyro

from cleancrit import report

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from baselines import above_outside_spread, mean_std, with_recorded  # noqa: E402
from seed_intervals import cpu_name  # noqa: E402

ALGOS = ("td3", "sac")
AT = (100_000, 200_000)
FIELDS = ("env_id", "exp_name", "seed", *(f"mean20_at_{s // 1000}k" for s in AT), "end", "last_step", "train_s", "cpu")
SHARE_GOAL = 0.8
"""The recurrent agent's end return as a share of the yardstick's that the issue asks for."""


@dataclasses.dataclass
class Args:
    runs_dir: str = "runs"
    """folder of run directories"""
    recorded: str = "benchmarks/recorded_competence.csv"
    """per-seed figures of earlier runs (empty string: runs/ only)"""
    record: bool = False
    """append the finished runs on disk that the CSV lacks to it"""


def groups(algo: str) -> dict[str, str]:
    return {
        "recurrent": f"{algo}_vanilla_competence",
        "no memory": f"{algo}_vanilla_competence_nomem",
        "feed-forward": f"{algo}_mlp_reference",
    }


def seed_row(run: report.Run) -> dict:
    row = {"env_id": run.env_id, "exp_name": run.exp_name, "seed": run.seed}
    row |= {f"mean20_at_{s // 1000}k": report.run_return(run, s, 20) for s in AT}
    row |= {"end": report.run_return(run, run.last_step, 20), "last_step": run.last_step}
    return row | {"train_s": run.training_seconds(), "cpu": cpu_name()}


def share(rec: dict, ref: dict) -> str:
    """The recurrent end return over the yardstick's: mean over mean, then seed by seed."""
    if not rec or not ref:
        return "-"
    ref_mean = np.nanmean(list(ref.values()))
    if not ref_mean > 0:
        return "n/a"
    mean = np.nanmean(list(rec.values())) / ref_mean
    per_seed = [f"{rec[s] / ref[s]:.2f}" if ref[s] > 0 else "n/a" for s in sorted(rec.keys() & ref.keys())]
    verdict = "meets" if mean >= SHARE_GOAL else "short of"
    return f"{mean:.2f} ({verdict} {SHARE_GOAL}; per seed {' / '.join(per_seed) or '-'})"


def table(rows: dict) -> list[str]:
    """One line per (task, algorithm): each group's mean +- std over seeds and the verdict."""
    lines = [
        "| task | algo | recurrent | feed-forward | no memory | mean-20 at 100k / 200k, recurrent | verdict |",
        "|---|---|---|---|---|---|---|",
    ]
    for env in sorted({e for e, _, _ in rows}):
        for algo in ALGOS:
            names = groups(algo)
            ends = {
                k: {s: r["end"] for (e, g, s), r in rows.items() if e == env and g == name} for k, name in names.items()
            }
            if not any(ends.values()):
                continue
            rec_rows = [r for (e, g, _), r in rows.items() if e == env and g == names["recurrent"]]
            early = " / ".join(mean_std([r[f"mean20_at_{s // 1000}k"] for r in rec_rows]) for s in AT)
            if "/" in env:  # a masked cleancrit/ task: memory is the question
                verdict = "above no memory outside the spread: " + above_outside_spread(
                    ends["recurrent"].values(), ends["no memory"].values()
                )
            else:
                verdict = "share of feed-forward: " + share(ends["recurrent"], ends["feed-forward"])
            cells = [mean_std(ends[k].values()) for k in ("recurrent", "feed-forward", "no memory")]
            lines.append(f"| {env} | {algo} | " + " | ".join(cells) + f" | {early or '-'} | {verdict} |")
    return lines


def probe_table(rows: dict, study: set[str]) -> list[str]:
    """The groups outside the study (probes), each with its mean-20 at 100k, 200k and the end."""
    others = sorted({(e, g) for e, g, _ in rows if g not in study})
    lines = ["", "| task | probe | 100k / 200k / end, mean +- std over seeds |", "|---|---|---|"] if others else []
    for env, group in others:
        seeds = [r for (e, g, _), r in rows.items() if (e, g) == (env, group)]
        cells = [mean_std([r[k] for r in seeds]) for k in (*(f"mean20_at_{s // 1000}k" for s in AT), "end")]
        lines.append(f"| {env} | {group} | " + " / ".join(cells) + " |")
    return lines


def main(args: Args) -> int:
    names = {name for algo in ALGOS for name in groups(algo).values()}
    try:
        paths = report.find_runs(args.runs_dir, "*HalfCheetah*")
    except report.ReportError:
        paths = []
    probes = tuple(f"{algo}_vanilla_competence_probe" for algo in ALGOS)  # variants beside the study
    runs = [
        r
        for r in map(report.load_run, paths)
        if r is not None and r.finished and (r.exp_name in names or r.exp_name.startswith(probes))
    ]
    rows = with_recorded(
        {(r.env_id, r.exp_name, r.seed): seed_row(r) for r in runs}, args.recorded, FIELDS, args.record
    )
    if not rows:
        print(f"no finished competence runs under {args.runs_dir!r} or in {args.recorded!r}", file=sys.stderr)
        return 1
    print("\n".join(table(rows) + probe_table(rows, names)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(tyro.cli(Args)))
