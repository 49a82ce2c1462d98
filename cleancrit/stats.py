"""Statistics over seeds, shared by the report and the benchmark tools.

    from cleancrit import stats
    stats.t_interval([52e3, 47e3, 61e3])          # (mean, half-width of the 95% t-interval)
    stats.welch_half_width(std_a, n_a, std_b, n_b) # half-width of the 95% interval of mean_a - mean_b
    stats.paired_comparison(vanilla, variant)      # seed by seed: Wilcoxon signed-rank test and
                                                   # the 95% interval of the median difference

Seeds are samples, not replicas: a t-interval says where the mean over seeds lies; the paired
comparison asks whether, seed for seed, one variant differs from another, without assuming the
differences are normal.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.stats


def t_interval(values, confidence: float = 0.95) -> tuple[float, float]:
    """(mean, half-width) of the t-interval over the finite values; half-width NaN below two."""
    values = np.asarray([v for v in values if v is not None and np.isfinite(v)], dtype=float)
    if not len(values):
        return math.nan, math.nan
    if len(values) < 2:
        return float(values.mean()), math.nan
    sem = values.std(ddof=1) / math.sqrt(len(values))
    return float(values.mean()), float(scipy.stats.t.ppf(0.5 + confidence / 2, len(values) - 1) * sem)


def welch_half_width(std_a, n_a: int, std_b, n_b: int, confidence: float = 0.95) -> float:
    """Half-width of Welch's interval for a difference of two means, from each sample's std
    (ddof=1) and size: t(df) x sqrt(s_a^2/n_a + s_b^2/n_b), df by Welch-Satterthwaite. NaN when
    either sample has fewer than two values; 0 when both have no spread."""
    if n_a < 2 or n_b < 2 or std_a is None or std_b is None:
        return math.nan
    va, vb = std_a**2 / n_a, std_b**2 / n_b
    if va + vb == 0:
        return 0.0
    df = (va + vb) ** 2 / (va**2 / (n_a - 1) + vb**2 / (n_b - 1))
    return float(scipy.stats.t.ppf(0.5 + confidence / 2, df) * math.sqrt(va + vb))


def signed_rank_null(n: int) -> np.ndarray:
    """counts[s]: how many of the 2^n sign patterns give the signed-rank statistic T+ = s, for n
    differences without ties or zeros (T+ = the sum of the ranks of the positive ones)."""
    counts = np.zeros(n * (n + 1) // 2 + 1)
    counts[0] = 1.0
    for rank in range(1, n + 1):  # each rank is either in the positive set or not
        counts[rank:] = counts[rank:] + counts[:-rank].copy()
    return counts


def signed_rank_critical_value(n: int, alpha: float = 0.05) -> int | None:
    """The largest c with P(T+ <= c) <= alpha / 2 (the two-sided table value); None when even
    c = 0 is too likely (n <= 5 at alpha 0.05)."""
    cdf = np.cumsum(signed_rank_null(n)) / 2.0**n
    below = np.flatnonzero(cdf <= alpha / 2)
    return int(below[-1]) if len(below) else None


def paired_comparison(baseline, variant, alpha: float = 0.05) -> dict:
    """Seed-by-seed differences d = variant - baseline (pairs with a missing value dropped).

    Returns n, the number of pairs with d < 0 and d > 0, the Hodges-Lehmann estimate of the
    median difference (the median of the Walsh averages (d_i + d_j) / 2, i <= j), its
    distribution-free 1 - alpha interval (the Walsh averages at the signed-rank critical value
    from either end; None for fewer than six pairs) and the two-sided p-value of the Wilcoxon
    signed-rank test (scipy: exact without ties, zero differences dropped; None when all are 0)."""
    b, v = np.asarray(baseline, dtype=float), np.asarray(variant, dtype=float)
    keep = np.isfinite(b) & np.isfinite(v)
    d = v[keep] - b[keep]
    n = len(d)
    out = {"n": n, "below": int((d < 0).sum()), "above": int((d > 0).sum())}
    if not n:
        return out | {"median_diff": None, "low": None, "high": None, "p": None}
    i, j = np.triu_indices(n)
    walsh = np.sort((d[i] + d[j]) / 2.0)
    c = signed_rank_critical_value(n, alpha)
    low, high = (None, None) if c is None else (float(walsh[c]), float(walsh[len(walsh) - 1 - c]))
    p = None if not np.any(d) else float(scipy.stats.wilcoxon(d).pvalue)
    return out | {"median_diff": float(np.median(walsh)), "low": low, "high": high, "p": p}


def steps_to_score(steps, returns, threshold: float, window: int = 20) -> int | None:
    """Index of the first episode end at which the mean of the last ``window`` episodic returns
    reaches ``threshold``, counted once ``window`` episodes have ended (all of a run's episodes
    when it has fewer); None if it never does. ``steps`` and ``returns`` are one entry per
    episode, in order. The one "steps to a score" of the report and the benchmark tools."""
    returns = np.asarray(returns, dtype=float)
    if not len(returns) or not np.isfinite(threshold):
        return None
    cumulative = np.concatenate([[0.0], np.cumsum(returns)])
    ends = np.arange(max(min(window, len(returns)), 1), len(returns) + 1)
    means = (cumulative[ends] - cumulative[np.maximum(ends - window, 0)]) / (ends - np.maximum(ends - window, 0))
    hits = np.flatnonzero(means >= threshold)
    return int(ends[hits[0]] - 1) if len(hits) else None


def probability_of_improvement(variant_per_task, baseline_per_task, reps: int = 2000, seed: int = 0) -> dict:
    """rliable's probability of improvement of a variant over a baseline: per task, the share of
    (variant run, baseline run) pairs in which the variant's score is higher, ties counted half,
    averaged over tasks; its 95% percentile interval from a stratified bootstrap (the runs of
    each side resampled with replacement within each task). Each argument: one array of run
    scores per task, in the same task order."""
    if not variant_per_task or len(variant_per_task) != len(baseline_per_task):
        raise ValueError("one score array per task for both the variant and the baseline")

    def share(x: np.ndarray, y: np.ndarray) -> np.ndarray:  # x [..., n], y [..., m] -> [...]
        diff = x[..., :, None] - y[..., None, :]
        return ((diff > 0) + 0.5 * (diff == 0)).mean(axis=(-2, -1))

    tasks = [
        (np.asarray(x, dtype=float), np.asarray(y, dtype=float)) for x, y in zip(variant_per_task, baseline_per_task)
    ]
    estimate = np.mean([share(x, y) for x, y in tasks])
    rng = np.random.default_rng(seed)
    resampled = np.mean(
        [
            share(x[rng.integers(0, len(x), (reps, len(x)))], y[rng.integers(0, len(y), (reps, len(y)))])
            for x, y in tasks
        ],
        axis=0,
    )
    return {
        "estimate": float(estimate),
        "low": float(np.percentile(resampled, 2.5)),
        "high": float(np.percentile(resampled, 97.5)),
    }
