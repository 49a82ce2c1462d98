"""Summarise runs/ for the benchmark notes: steps to a score, final return, crit/ statistics.

    python benchmarks/tables/summarize.py "runs/InvertedPendulum-v5__*" --threshold 900

Runs with charts/eval_return (DDPG, TD3, SAC) get one more column: the first evaluation at or
above the threshold, the evaluation at half the run (the latest at or before it), the last and
the best (half: of the configured --total-timesteps). `--at 10000 25000` adds, for each step, the
latest evaluation at or before it and the mean of the last `window` episodes finished by then:

    python benchmarks/tables/summarize.py --pattern "runs/*_ip_*" --at 10000 25000 50000
"""

import dataclasses
import glob
import json
import os

import numpy as np
import tyro
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from cleancrit import stats
from cleancrit.report import Series, return_at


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


def steps_to(returns, threshold, window):
    """The step of cleancrit.stats.steps_to_score over TensorBoard episodic-return events."""
    hit = stats.steps_to_score([e.step for e in returns], [e.value for e in returns], threshold, window)
    return None if hit is None else returns[hit].step


def series(scalars):
    """TensorBoard scalar events as cleancrit.report's Series, for its return_at."""
    return Series(
        np.array([e.step for e in scalars]),
        np.array([e.value for e in scalars], dtype=float),
        np.array([e.wall_time for e in scalars]),
    )


def main(args: Args):
    print(
        f"| run | steps to mean-{args.window} return >= {args.threshold:g} | final mean-{args.window} "
        f"return (best) | SPS | p4 p5 p9 p10 (first -> last) | mean violation (first -> last, ratio) | "
        f"rho(I+W) last | Lyapunov last |\n|-|-|-|-|-|-|-|-|"
    )
    for d in sorted(glob.glob(args.pattern)):
        if not os.path.isdir(d):
            continue
        ea = EventAccumulator(d)
        ea.Reload()
        tags = set(ea.Tags()["scalars"])
        needed = {"charts/episodic_return", "charts/SPS", "crit/mean_violation", "crit/rho_I_plus_dtW"}
        if not needed <= tags:
            print(f"| {os.path.basename(d)} | missing tags: {', '.join(sorted(needed - tags))} | | | | | | |")
            continue
        rets = ea.Scalars("charts/episodic_return")
        hit = steps_to(rets, args.threshold, args.window)
        final = np.mean([e.value for e in rets[-args.window :]])
        values = np.array([e.value for e in rets])
        best = max(values[max(0, i + 1 - args.window) : i + 1].mean() for i in range(len(values)))
        sps = ea.Scalars("charts/SPS")[-1].value
        p = [ea.Scalars(f"crit/p{m}") for m in (4, 5, 9, 10)]
        props = " ".join(f"{s[0].value:.4f}" for s in p) + " -> " + " ".join(f"{s[-1].value:.4f}" for s in p)
        v = ea.Scalars("crit/mean_violation")
        viol = f"{v[0].value:.3g} -> {v[-1].value:.3g} ({v[0].value / max(v[-1].value, 1e-30):.2f}x)"
        rho = ea.Scalars("crit/rho_I_plus_dtW")[-1].value
        lyap = ea.Scalars("crit/lyapunov_max")[-1].value if "crit/lyapunov_max" in tags else float("nan")
        success = ""
        if args.success:
            last = [e.value for e in rets[-100:]]
            success = f" success {np.mean([r > 0 for r in last]):.2f} of the last {len(last)} episodes |"
        evals = ""
        if "charts/eval_return" in tags:  # the off-policy scripts' deterministic evaluations
            ev = ea.Scalars("charts/eval_return")
            first = next((e.step for e in ev if e.value >= args.threshold), None)
            total = ev[-1].step
            if os.path.exists(f"{d}/config.json"):  # the configured length, also for an unfinished run
                with open(f"{d}/config.json") as f:
                    total = json.load(f).get("total_timesteps", total)
            half = max((e for e in ev if e.step <= total // 2), key=lambda e: e.step, default=None)
            half = "n/a" if half is None else f"{half.value:.1f} at {half.step}"
            evals = (
                f" eval: >= {args.threshold:g} first at {first if first is not None else 'not reached'}, "
                f"{half} (half), {ev[-1].value:.1f} at {ev[-1].step} (last), "
                f"best {max(e.value for e in ev):.1f} |"
            )
        at = ""
        if args.at:  # the latest evaluation (a window of 1) and the rolling mean at each step
            eval_at = (
                return_at(series(ea.Scalars("charts/eval_return")), args.at, 1)
                if "charts/eval_return" in tags
                else np.full(len(args.at), np.nan)
            )
            mean_at = return_at(series(rets), args.at, args.window)
            for step, e, m in zip(args.at, eval_at, mean_at):
                at += (
                    f" at {step}: eval {'n/a' if np.isnan(e) else f'{e:.1f}'}, "
                    f"mean-{args.window} {'n/a' if np.isnan(m) else f'{m:.1f}'} |"
                )
        print(
            f"| {os.path.basename(d)} | {hit if hit is not None else 'not reached'} | {final:.1f} ({best:.1f}) | "
            f"{sps:.0f} | {props} | {viol} | {rho:.3f} | {lyap:.3f} |{success}{evals}{at}"
        )


if __name__ == "__main__":
    main(tyro.cli(Args))
