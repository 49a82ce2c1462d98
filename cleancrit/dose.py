"""The regularizer's dose-response, for cleancrit.report: one table row per regularized group and
a figure per algorithm and env of the outcome against the dose (docs/METHOD.md §4).

A group's dose is read from its config.json: with the shared or a separate Adam (Algorithm 1)
the dose is lambda (both lambdas equal); with ``--reg-optimizer sgd`` it is lambda x the SGD
step size, the factor the regularizer's step scales with. Groups with unequal lambdas (the
defaults, the one-term ablations) are rows of the table, not points of the curves. Vanilla is
the baseline: a band in the figure, the first row of the table.
"""

from __future__ import annotations

import math
import os

import numpy as np

from cleancrit import stats
from cleancrit.plots import plt

END_TAGS = ("crit/p4", "crit/p5", "crit/p9", "crit/p10", "crit/lyapunov_max", "crit/rho_I_plus_dtW")
VIOLATION_TAG = "crit/mean_violation"
PANELS = (
    ("final_return", "final return"),
    ("steps_to_threshold", "steps to threshold"),
    ("crit/p4", "p4 at the end"),
    ("violation_end", "mean violation at the end"),
    ("crit/lyapunov_max", "largest Lyapunov exponent at the end"),
    ("crit/rho_I_plus_dtW", "rho(I + dt W) at the end"),
)


def dose_of(config: dict) -> tuple[str, float | None]:
    """(series name, dose) of a run's config; dose None when the lambdas differ."""
    reg = config.get("reg") or {}
    if not reg.get("crit", True):
        return "vanilla", 0.0  # the regularizer off: dose 0
    if reg.get("crit_mode") == "lyapunov":  # the global mode: its own dial, not a motif dose
        return f"lyapunov, target {reg.get('lyap_target', 0.0):g}, lambda_lyap {reg.get('lambda_lyap', 1.0):g}", None
    optimizer = reg.get("reg_optimizer", config.get("reg_optimizer", "shared"))
    series = f"{optimizer}, {reg.get('crit_grad', 'values')}"
    lm, lc = reg.get("lambda_motif"), reg.get("lambda_crit")
    if lm is None or lm != lc:
        return series, None
    return series, float(lm) * (float(reg.get("reg_sgd_lr", 1.0)) if optimizer == "sgd" else 1.0)


def ci95(values) -> tuple[float, float, int]:
    """Mean, half-width of the 95% t-interval (NaN for fewer than two values), count."""
    n = int(sum(x is not None and np.isfinite(x) for x in values))
    return (*stats.t_interval(values), n) if n else (math.nan, math.nan, 0)


def end_value(run, tag: str, first: bool = False) -> float:
    series = run.scalars.get(tag)
    if series is None or not len(series.values):
        return math.nan
    return float(series.values[0 if first else -1])


def dose_rows(groups, baseline, threshold: float, final_return, steps_to) -> list[dict]:
    """One row per group (the baseline first): its dose and the per-seed outcomes, as
    (mean, 95% half-width, n). ``final_return(run)`` and ``steps_to(run, threshold)`` are the
    report's own definitions."""
    rows = []
    for g in [baseline] + [g for g in groups if g is not baseline]:
        config = g.runs[0].config
        reg = config.get("reg") or {}
        series, dose = dose_of(config)
        row = {
            "label": g.label,
            "variant": g.variant,
            "series": None if g is baseline else series,
            "dose": 0.0 if g is baseline else dose,
            "lambda_motif": reg.get("lambda_motif"),
            "lambda_crit": reg.get("lambda_crit"),
            "seeds": [r.seed for r in g.runs],
            "final_return": ci95([final_return(r) for r in g.runs]),
            "steps_to_threshold": ci95([steps_to(r, threshold) for r in g.runs]),
            "reached": int(sum(np.isfinite(steps_to(r, threshold)) for r in g.runs)),
            "violation_start": ci95([end_value(r, VIOLATION_TAG, first=True) for r in g.runs]),
            "violation_end": ci95([end_value(r, VIOLATION_TAG) for r in g.runs]),
        }
        row.update({tag: ci95([end_value(r, tag) for r in g.runs]) for tag in END_TAGS})
        rows.append(row)
    return rows


def fmt_ci(stat, digits: int, general: bool = False) -> str:
    """mean ± half-width, to ``digits`` decimals, or significant digits when ``general`` (for
    values that span magnitudes: the paper's core starts with a violation near 1e-6)."""
    mean, half, n = stat
    if n == 0:
        return "n/a"
    f = "g" if general else "f"
    return f"{mean:.{digits}{f}}" + ("" if math.isnan(half) else f" ± {half:.{digits}{f}}")


def dose_table(rows: list[dict], threshold: float) -> list[str]:
    lines = [
        f"| group | dose | seeds | steps to {threshold:g} (reached) | final return | p4 | p5 | p9 | p10 | "
        "violation start -> end | Lyapunov | rho(I+dtW) |",
        "|" + "---|" * 12,
    ]
    for r in rows:
        dose = (
            "baseline"
            if r["series"] is None
            else (
                f"{r['dose']:g} ({r['series']})"
                if r["dose"] is not None
                else r["series"]
                if r["series"].startswith("lyapunov")
                else f"lambdas {r['lambda_motif']:g}, {r['lambda_crit']:g} ({r['series']})"
            )
        )
        lines.append(
            f"| {r['label']} | {dose} | {len(r['seeds'])} | {fmt_ci(r['steps_to_threshold'], 0)} "
            f"({r['reached']}/{len(r['seeds'])}) | {fmt_ci(r['final_return'], 1)} | "
            + " | ".join(fmt_ci(r[t], 3) for t in ("crit/p4", "crit/p5", "crit/p9", "crit/p10"))
            + f" | {fmt_ci(r['violation_start'], 3, True)} -> {fmt_ci(r['violation_end'], 3, True)} | "
            f"{fmt_ci(r['crit/lyapunov_max'], 3)} | {fmt_ci(r['crit/rho_I_plus_dtW'], 3)} |"
        )
    return lines


def dose_figure(rows: list[dict], title: str, path: str) -> bool:
    """Outcome against dose, one line per series, the baseline as a band; False when no series
    has two doses."""
    series = {}
    for r in rows[1:]:
        if r["dose"] is not None and r["dose"] > 0:
            series.setdefault(r["series"], []).append(r)
    series = {k: sorted(v, key=lambda r: r["dose"]) for k, v in series.items() if len(v) > 1}
    if not series:
        return False
    fig, axes = plt.subplots(2, 3, figsize=(13.5, 7.0), dpi=100)
    base = rows[0]
    for ax, (key, name) in zip(axes.flat, PANELS):
        mean, half, _ = base[key]
        if np.isfinite(mean):
            ax.axhline(mean, color="k", lw=1, label=f"{base['label']} (n={base[key][2]})")
            if np.isfinite(half):
                ax.axhspan(mean - half, mean + half, color="k", alpha=0.12, lw=0)
        for label, rs in series.items():
            x = [r["dose"] for r in rs]
            y = [r[key][0] for r in rs]
            err = [0.0 if math.isnan(r[key][1]) else r[key][1] for r in rs]
            ax.errorbar(x, y, yerr=err, marker="o", capsize=3, label=label)
        ax.set(xscale="log", title=name, xlabel="dose (lambda; x step size for sgd)")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(title + " (mean and 95% interval over seeds)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True


def dose_section(groups, vanilla_of, threshold_arg, final_return, steps_to, out_dir, slug) -> tuple[list[str], dict]:
    """The report's dose-response section and its numbers, per algorithm and env with a baseline
    and at least one regularized group."""
    lines, numbers = [], {}
    for algo, env in sorted({(g.algo, g.env_id) for g in groups}):
        present = [g for g in groups if g.algo == algo and g.env_id == env]
        regularized = [g for g in present if (g.runs[0].config.get("reg") or {}).get("crit") and g.variant != "vanilla"]
        baseline = next((b for g in regularized if (b := vanilla_of(groups, g)) is not None), None)
        if baseline is None or len(regularized) < 2:
            continue
        base_final = ci95([final_return(r) for r in baseline.runs])[0]
        threshold = threshold_arg if threshold_arg is not None else 0.9 * base_final
        rows = dose_rows(regularized, baseline, threshold, final_return, steps_to)
        rows = [rows[0]] + sorted(rows[1:], key=lambda r: (r["series"], r["dose"] is None, r["dose"] or 0.0))
        name = f"dose_{slug(algo)}_{slug(env)}.png"
        lines += [f"**{algo.upper()} {env}**, baseline `{baseline.exp_name}`, threshold {threshold:g}", ""]
        lines += dose_table(rows, threshold) + [""]
        if dose_figure(rows, f"{algo.upper()} {env}", os.path.join(out_dir, name)):
            lines += [f"![dose-response {algo} {env}]({name})", ""]
        numbers[f"{algo} {env}"] = {"baseline": baseline.exp_name, "threshold": threshold, "rows": rows}
    return lines, numbers
