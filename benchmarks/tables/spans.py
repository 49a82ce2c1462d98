"""The mean of chosen logged scalars over spans of training, one row per run: how far each PPO
update moves the policy (losses/approx_kl, losses/clipfrac), how wide it still is
(losses/entropy) and whether the core drifts (crit/rho_I_plus_dtW, crit/hidden_rms).

    python benchmarks/tables/spans.py --pattern "runs/Ant-v5__*__1__*" --edges 0 150000 500000 1000000

A span is [edge, next edge) in environment steps; a tag a run does not log is left blank.
"""

import dataclasses

import numpy as np
import tyro

from cleancrit import report


@dataclasses.dataclass
class Args:
    pattern: str = "runs/*"
    """glob of run directories"""
    edges: tuple[int, ...] = (0, 150_000, 500_000, 1_000_000)
    """span edges in environment steps: span i is [edges[i], edges[i+1])"""
    tags: tuple[str, ...] = (
        "losses/approx_kl",
        "losses/clipfrac",
        "losses/entropy",
        "crit/rho_I_plus_dtW",
        "crit/hidden_rms",
    )
    """the logged scalars to average"""


def span_means(series: report.Series, edges) -> list[float]:
    """The mean of the values logged at steps in each [edges[i], edges[i+1]); nan where none."""
    steps, values = np.asarray(series.steps), np.asarray(series.values, dtype=float)
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = values[(steps >= lo) & (steps < hi)]
        out.append(float(inside.mean()) if len(inside) else float("nan"))
    return out


def main(args: Args):
    if len(args.edges) < 2 or list(args.edges) != sorted(set(args.edges)):
        raise SystemExit("spans: --edges needs at least two increasing steps")
    spans = [f"{lo // 1000}k-{hi // 1000}k" for lo, hi in zip(args.edges[:-1], args.edges[1:])]
    print(f"| run | {' | '.join(args.tags)} |\n|-|{'-|' * len(args.tags)}")
    print(f"| (spans: {' / '.join(spans)}) |{' |' * len(args.tags)}")
    for run in report.load_matching(args.pattern):
        cells = []
        for tag in args.tags:
            if tag not in run.scalars:
                cells.append("")
                continue
            cells.append(" / ".join(f"{m:.3g}" for m in span_means(run.scalars[tag], args.edges)))
        print(f"| {run.name} | {' | '.join(cells)} |")


if __name__ == "__main__":
    main(tyro.cli(Args))
