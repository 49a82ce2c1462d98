"""Fig. 8 from the runs on disk and the recorded ones: the return at 50% of training against vanilla.

    python benchmarks/tables/fig8.py ["runs/InvertedPendulum-v5__*_fig8*"]

The runs of benchmarks/learning/fig8.sh, finished ones only, as benchmarks/tables/stability.py
finds them (a recorded row of benchmarks/recorded_offpolicy.csv stands in for a run no longer on
disk, so seeds run in different sessions add up). Per algorithm and variant: the mean-20 at 50% of
the configured length and at the end, and their percent change against the algorithm's vanilla
group with the 95% Welch interval, as cleancrit.report computes them.
"""

import collections
import dataclasses
import os
import sys

import tyro

from cleancrit import report

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import stability  # noqa: E402


@dataclasses.dataclass
class Args:
    pattern: tyro.conf.Positional[str] = "runs/InvertedPendulum-v5__*_fig8*"
    """glob of run directories (and of the recorded rows' run names)"""
    recorded: str = stability.RECORDED
    """the CSV of recorded runs"""


def split_exp_name(exp_name: str) -> tuple[str, str]:
    """'td3_motif+criticality_fig8_d0.01' -> ('td3', 'motif+criticality_fig8_d0.01')."""
    algo, _, variant = exp_name.partition("_")
    return algo, variant


def table(rows: list[dict]) -> str:
    """One line per (env, algorithm, variant), vanilla first; changes against that algorithm's
    `<algo>_vanilla_fig8` group."""
    groups = collections.defaultdict(list)
    for row in rows:
        groups[(row["env_id"], *split_exp_name(row["exp_name"]))].append(row)
    lines = [
        "| env | algo | variant | seeds | mean-20 at 50% (± std) | change at 50% [95%] | final (± std) "
        "| change at the end [95%] |",
        "|-|-|-|-|-|-|-|-|",
    ]
    order = sorted(groups, key=lambda k: (k[0], k[1], k[2] != "vanilla_fig8", k[2]))
    for env_id, algo, variant in order:
        members = groups[(env_id, algo, variant)]
        half = report.summary([r["half"] for r in members])
        final = report.summary([r["final"] for r in members])
        vanilla = groups.get((env_id, algo, "vanilla_fig8")) if variant != "vanilla_fig8" else None
        changes = [
            report.fmt_pct(*report.change_against(stat, report.summary([r[key] for r in vanilla]))) if vanilla else ""
            for stat, key in ((half, "half"), (final, "final"))
        ]
        seeds = ",".join(str(int(r["seed"])) for r in sorted(members, key=lambda r: r["seed"]))
        lines.append(
            f"| {env_id} | {algo} | {variant} | {seeds} | {report.fmt(half)} | {changes[0]} | "
            f"{report.fmt(final)} | {changes[1]} |"
        )
    return "\n".join(lines)


def main(args: Args) -> int:
    rows, _, finished = stability.collect(stability.Args(args.pattern, recorded=args.recorded))
    if not finished:
        print(f"fig8: no finished runs match {args.pattern!r} on disk or in {args.recorded}", file=sys.stderr)
        return 1
    print(table([rows[key] for key in sorted(finished)]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(tyro.cli(Args)))
