"""Summarise runs/ for the benchmark notes: steps to a score, final return, crit/ statistics.

    python benchmarks/tables/summarize.py "runs/InvertedPendulum-v5__*" --threshold 900

Runs with charts/eval_return (DDPG, TD3, SAC) get one more column: the first evaluation at or
above the threshold, the evaluation at half the run (the latest at or before it), the last and
the best (half: of the configured --total-timesteps). `--at 10000 25000` adds, for each step, the
latest evaluation at or before it and the mean of the last `window` episodes finished by then:

    python benchmarks/tables/summarize.py --pattern "runs/*_ip_*" --at 10000 25000 50000
"""

import dataclasses

import numpy as np
import tyro

from cleancrit import report, stats
from cleancrit.report import return_at


@dataclasses.dataclass
class Args:
    pattern: str = "runs/*"
    """glob of run directories"""
    threshold: float = 900.0
    """score: first step at which the mean of the last `window` episodic returns reaches it"""
    window: int = 20
    """episodes in the rolling mean"""
    success: bool = False
    """also report the success rate of the last 100 episodes (return > 0, as in MiniGrid)"""
    at: tuple[int, ...] = ()
    """steps at which to report the latest evaluation and the rolling mean (e.g. Fig. 8's 50%)"""


def steps_to(returns: report.Series, threshold, window):
    """The step of cleancrit.stats.steps_to_score over an episodic-return series (None: never)."""
    hit = stats.steps_to_score(returns.steps, returns.values, threshold, window)
    return None if hit is None else int(returns.steps[hit])


def main(args: Args):
    print(
        f"| run | steps to mean-{args.window} return >= {args.threshold:g} | final mean-{args.window} "
        f"return (best) | SPS | p4 p5 p9 p10 (first -> last) | mean violation (first -> last, ratio) | "
        f"rho(I+W) last | Lyapunov last |\n|-|-|-|-|-|-|-|-|"
    )
    for run in report.load_matching(args.pattern):
        tags = set(run.scalars)
        needed = {"charts/episodic_return", "charts/SPS", "crit/mean_violation", "crit/rho_I_plus_dtW"}
        if not needed <= tags:
            print(f"| {run.name} | missing tags: {', '.join(sorted(needed - tags))} | | | | | | |")
            continue
        rets = run.scalars["charts/episodic_return"]
        hit = steps_to(rets, args.threshold, args.window)
        values = rets.values
        final = np.mean(values[-args.window :])
        best = max(values[max(0, i + 1 - args.window) : i + 1].mean() for i in range(len(values)))
        sps = run.scalars["charts/SPS"].values[-1]
        p = [run.scalars[f"crit/p{m}"].values for m in (4, 5, 9, 10)]
        props = " ".join(f"{s[0]:.4f}" for s in p) + " -> " + " ".join(f"{s[-1]:.4f}" for s in p)
        v = run.scalars["crit/mean_violation"].values
        viol = f"{v[0]:.3g} -> {v[-1]:.3g} ({v[0] / max(v[-1], 1e-30):.2f}x)"
        rho = run.scalars["crit/rho_I_plus_dtW"].values[-1]
        lyap = run.scalars["crit/lyapunov_max"].values[-1] if "crit/lyapunov_max" in tags else float("nan")
        success = ""
        if args.success:
            last = values[-100:]
            success = f" success {np.mean(last > 0):.2f} of the last {len(last)} episodes |"
        evals = ""
        if "charts/eval_return" in tags:  # the off-policy scripts' deterministic evaluations
            ev = run.scalars["charts/eval_return"]
            reached = np.flatnonzero(ev.values >= args.threshold)
            first = int(ev.steps[reached[0]]) if len(reached) else None
            total = run.total_timesteps or int(ev.steps[-1])  # the configured length, also for an unfinished run
            early = np.flatnonzero(ev.steps <= total // 2)
            half = "n/a" if not len(early) else f"{ev.values[early[-1]]:.1f} at {ev.steps[early[-1]]}"
            evals = (
                f" eval: >= {args.threshold:g} first at {first if first is not None else 'not reached'}, "
                f"{half} (half), {ev.values[-1]:.1f} at {ev.steps[-1]} (last), "
                f"best {ev.values.max():.1f} |"
            )
        at = ""
        if args.at:  # the latest evaluation (a window of 1) and the rolling mean at each step
            eval_at = (
                return_at(run.scalars["charts/eval_return"], args.at, 1)
                if "charts/eval_return" in tags
                else np.full(len(args.at), np.nan)
            )
            mean_at = return_at(rets, args.at, args.window)
            for step, e, m in zip(args.at, eval_at, mean_at):
                at += (
                    f" at {step}: eval {'n/a' if np.isnan(e) else f'{e:.1f}'}, "
                    f"mean-{args.window} {'n/a' if np.isnan(m) else f'{m:.1f}'} |"
                )
        print(
            f"| {run.name} | {hit if hit is not None else 'not reached'} | {final:.1f} ({best:.1f}) | "
            f"{sps:.0f} | {props} | {viol} | {rho:.3f} | {lyap:.3f} |{success}{evals}{at}"
        )


if __name__ == "__main__":
    main(tyro.cli(Args))
