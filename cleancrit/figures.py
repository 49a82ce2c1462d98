"""The paper's figures and tables from TensorBoard event files in runs/.

    python -m cleancrit.figures "runs/InvertedPendulum-v5__ppo_*" --out figures/ --threshold 900

Runs are grouped by (env, experiment name) from their directory name
``{env}__{exp_name}__{seed}__{time}``; seeds are averaged. Writes:
  learning_curves.png   episodic return against steps, mean and min-max band (Fig. 4)
  criticality.png       rho(I + dt W), largest Lyapunov exponent, hidden RMS (Fig. 6)
  scatter_<run>_{before,after}.png   the Fig. 5 motif scatter logged by the run
  figures.md            motif proportions first -> last (Table 2) and steps / wall time to the
                        threshold (Table 1), each as mean +- std with the seed count
"""

from __future__ import annotations

import dataclasses
import glob
import os
from collections import defaultdict

import numpy as np
import tyro
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from cleancrit.plots import plt


@dataclasses.dataclass
class Args:
    pattern: str = "runs/*"
    """glob of run directories"""
    out: str = "figures"
    """output folder"""
    threshold: float | None = None
    """score for the time-to-score table (mean of the last `window` episodic returns)"""
    window: int = 20
    """episodes in the rolling mean"""


def load(run_dir: str) -> EventAccumulator:
    ea = EventAccumulator(run_dir, size_guidance={"images": 0, "scalars": 0})
    ea.Reload()
    return ea


def scalars(ea, tag):
    if tag not in ea.Tags()["scalars"]:
        return np.array([]), np.array([]), np.array([])
    ev = ea.Scalars(tag)
    return (np.array([e.step for e in ev]), np.array([e.value for e in ev]),
            np.array([e.wall_time for e in ev]))


def rolling(values, window):
    c = np.cumsum(np.insert(values, 0, 0.0))
    n = np.minimum(np.arange(1, len(values) + 1), window)
    return (c[1:] - c[np.arange(1, len(values) + 1) - n]) / n


def curve_panel(ax, groups, tag, window=1, grid=None):
    for name, runs in sorted(groups.items()):
        series = [scalars(ea, tag) for ea in runs.values()]
        series = [(s, rolling(v, window)) for s, v, _ in series if len(s)]
        if not series:
            continue
        hi = min(s[-1] for s, _ in series)
        xs = np.linspace(0, hi, 100) if grid is None else grid
        ys = np.array([np.interp(xs, s, v) for s, v in series])
        ax.plot(xs, ys.mean(0), label=f"{name} (n={len(series)})")
        ax.fill_between(xs, ys.min(0), ys.max(0), alpha=0.2)
    ax.set(xlabel="environment steps", ylabel=tag)
    ax.legend(fontsize=7)


def steps_to(ea, threshold, window):
    """(steps, seconds since the run's first event) at which the rolling mean reaches threshold."""
    s, v, w = scalars(ea, "charts/episodic_return")
    hit = np.flatnonzero(rolling(v, window) >= threshold)
    if not len(hit):
        return None, None
    start = scalars(ea, "crit/p4")[2][0]  # logged at step 0, before training starts
    return int(s[hit[0]]), float(w[hit[0]] - start)


def fmt(values):
    values = [x for x in values if x is not None]
    return f"{np.mean(values):.4g} +- {np.std(values):.2g} (n={len(values)})" if values else "n/a"


def main(args: Args):
    os.makedirs(args.out, exist_ok=True)
    groups: dict[str, dict[str, EventAccumulator]] = defaultdict(dict)
    for d in sorted(glob.glob(args.pattern)):
        parts = os.path.basename(d).split("__")
        if os.path.isdir(d) and len(parts) == 4:
            groups[f"{parts[0]} {parts[1]}"][d] = load(d)
    if not groups:
        raise SystemExit(f"figures: no run directories match {args.pattern!r}")

    fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
    curve_panel(ax, groups, "charts/episodic_return", args.window)
    fig.tight_layout()
    fig.savefig(f"{args.out}/learning_curves.png")
    fig, axes = plt.subplots(1, 3, figsize=(15, 4), dpi=110)
    for ax, tag in zip(axes, ("crit/rho_I_plus_dtW", "crit/lyapunov_max", "crit/hidden_rms")):
        curve_panel(ax, groups, tag)
    fig.tight_layout()
    fig.savefig(f"{args.out}/criticality.png")

    lines = ["# Figures and tables", "", "![learning curves](learning_curves.png)", "",
             "![criticality](criticality.png)", "",
             "## Motif proportions, first -> last logged value (Table 2)", "",
             "| group | p4 | p5 | p9 | p10 |", "|-|-|-|-|-|"]
    for name, runs in sorted(groups.items()):
        cells = []
        for m in (4, 5, 9, 10):
            first = [scalars(ea, f"crit/p{m}")[1][0] for ea in runs.values() if len(scalars(ea, f"crit/p{m}")[1])]
            last = [scalars(ea, f"crit/p{m}")[1][-1] for ea in runs.values() if len(scalars(ea, f"crit/p{m}")[1])]
            cells.append(f"{fmt(first)} -> {fmt(last)}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    if args.threshold is not None:
        lines += ["", f"## Steps and wall time to a mean-{args.window} return of {args.threshold:g} "
                  "(Table 1; runs that never reach it are counted as missing)", "",
                  "| group | steps | seconds | reached |", "|-|-|-|-|"]
        for name, runs in sorted(groups.items()):
            hits = [steps_to(ea, args.threshold, args.window) for ea in runs.values()]
            reached = sum(h[0] is not None for h in hits)
            lines.append(f"| {name} | {fmt([h[0] for h in hits])} | {fmt([h[1] for h in hits])} | "
                         f"{reached}/{len(hits)} |")
    lines += ["", "## Motif scatter (Fig. 5)", ""]
    for name, runs in sorted(groups.items()):
        for d, ea in runs.items():
            for tag in ea.Tags()["images"]:
                png = f"scatter_{os.path.basename(d)}_{tag.rsplit('_', 1)[-1]}.png"
                with open(f"{args.out}/{png}", "wb") as f:
                    f.write(ea.Images(tag)[-1].encoded_image_string)
                lines.append(f"![{png}]({png})")
    with open(f"{args.out}/figures.md", "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"wrote {args.out}/figures.md, learning_curves.png, criticality.png and the scatter images")


if __name__ == "__main__":
    main(tyro.cli(Args))
