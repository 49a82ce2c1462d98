"""The paper's Section 5 figures and tables from the TensorBoard event files of a runs folder.

    python -m cleancrit.report runs/ --out report/
    python -m cleancrit.report runs/ --include "InvertedPendulum-v5__ppo_*" --out report/ip

Every directory under the folder that holds an event file is a run. Runs are grouped by
(algorithm, env, variant, exp name) from their config.json (falling back to the directory name
``<env>__<exp_name>__<seed>__<time>``); with the sweep's names (``<algo>_<variant>``) that is
(algorithm, env, variant). Seeds of a group are aggregated. Writes into --out:

  report.md                     everything below, with the definitions and a list of what is
                                missing or uneven (single seeds, unfinished runs, runs of
                                different lengths, missing tags, duplicate run directories),
                                and the tables: Table 1, Table 2, the dose-response, and
                                Fig. 6's first -> last of every spectral figure and |h|
  report.json                   the tables' numbers
  learning_curves_<algo>.png    return against steps, one panel per env, mean and 95% band
                                across seeds (Fig. 4; Fig. 8 for the off-policy algorithms)
  ablation_<algo>.png           vanilla / motif / criticality / motif+criticality means (Fig. 7)
  criticality_<algo>_<env>.png  rho(I + dt W), rho(W), largest Lyapunov exponent, mean
                                violation, hidden RMS against steps (Fig. 6)
  aggregate_<algo>.png          IQM, median and mean of normalized scores across envs with
                                stratified-bootstrap 95% intervals (rliable's method)
  scatter_*.png                 the Fig. 5 motif scatter logged before and after training
  dose_<algo>_<env>.png         final return, steps to a threshold and the motif and criticality
                                statistics against the regularizer's dose (cleancrit/dose.py)

Definitions (also written into report.md):
  return at step s   mean of the last `window` values of charts/episodic_return logged at
                     steps <= s (fewer if fewer episodes have ended; undefined before the first)
  final return       return at the run's last step (done.json's global_step, else its last event);
                     none for a run that stopped before its configured length
  return at 50%      return at step halfway * total_timesteps (the run's configured length)
  percent change     (mean_variant - mean_vanilla) / |mean_vanilla| * 100, means over seeds,
                     against the vanilla group of the same algorithm and env (the paper's
                     "convergence rate" improvement when taken at 50% of training), with
                     Welch's 95% interval of the difference in percent of |mean_vanilla|
  threshold          the lower of the two converged scores: min(mean final return of the
                     variant, mean final return of vanilla)
  steps / seconds to threshold   first step at which a run's return reaches the threshold, and
                     the training time until then (charts/train_time_s, which leaves out the
                     time between a stop and its resume; for runs without it, the wall time
                     from the run's first event to the event logged then)
"""

from __future__ import annotations

import fnmatch
import glob
import json
import math
import os
import re
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import scipy.stats
import tyro
from matplotlib.ticker import EngFormatter
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from cleancrit import cli, stats
from cleancrit.dose import dose_section
from cleancrit.plots import plt
from cleancrit.sweep import VARIANT_FLAGS

RETURN_TAG = "charts/episodic_return"
EVAL_RETURN_TAG = "charts/eval_return"
TRAIN_TIME_TAG = "charts/train_time_s"  # training seconds so far, over all sessions of a resumed run
MOTIF_TAGS = ("crit/p4", "crit/p5", "crit/p9", "crit/p10")
CRITICALITY_TAGS = {
    "crit/rho_I_plus_dtW": "rho(I + dt W) (Fig. 6)",
    "crit/rho_W": "rho(W)",
    "crit/lyapunov_max": "largest Lyapunov exponent",
    "crit/mean_violation": "mean violation of w_ij w_ji = w_ii w_jj",
    "crit/hidden_rms": "hidden-state RMS",
}
# Fig. 6's question, which spectral figure ends near 1: first -> last of each, in the report's table
SPECTRAL_TAGS = (
    "crit/rho_I_plus_dtW",
    "crit/rho_W",
    "crit/max_re_eig_W",
    "crit/rho_J_traj",
    "crit/lyapunov_max",
    "crit/hidden_rms",
    "crit/hidden_max_abs",
    "crit/scatter_q13",
)
SCATTER_TAGS = ("crit/motif_scatter_before", "crit/motif_scatter_after")
ABLATION_VARIANTS = ("vanilla", "motif", "criticality", "motif+criticality")
VARIANT_ORDER = tuple(VARIANT_FLAGS)  # the sweep's named variants, in its order
KNOWN_ALGOS = ("ppo", "vpg", "ddpg", "td3", "sac")
# config entries that may differ between the seeds of one group without making them different
# experiments
PER_RUN_KEYS = {
    "seed",
    "run_name",
    "threads",
    "cuda",
    "capture_video",
    "save_model",
    "resume",
    "checkpoint_every",
    "exp_name",
}


@dataclass
class Args:
    runs_dir: tyro.conf.Positional[str]
    """folder of run directories (searched recursively for TensorBoard event files)"""
    out: str = "report"
    """output folder for report.md, report.json and the PNG figures"""
    include: tuple[str, ...] = ("*",)
    """globs on run directory names (a run matching any is read), e.g. 'InvertedPendulum-v5__ppo_*'"""
    window: int = 20
    """episodes averaged in 'return at step s'"""
    return_tag: str = RETURN_TAG
    """the return series: charts/episodic_return (training episodes), or charts/eval_return
    (DDPG, TD3, SAC: each point already a mean of deterministic episodes; use --window 1)"""
    halfway: float = 0.5
    """fraction of training at which the convergence metric is read"""
    grid: int = 200
    """points per learning curve"""
    bootstrap_reps: int = 2000
    """bootstrap resamples for the aggregate intervals"""
    seed: int = 0
    """random seed of the bootstrap"""
    baseline: str | None = None
    """exp name of the vanilla group every variant of the same algorithm and env is compared
    with (needed when several vanilla groups exist; None: the sweep's naming decides)"""
    dose_threshold: float | None = None
    """return threshold of the dose-response table's 'steps to' column (None: 90% of the
    baseline's mean final return)"""


class Series(NamedTuple):
    steps: np.ndarray
    values: np.ndarray
    wall_times: np.ndarray


@dataclass
class Run:
    path: str
    algo: str
    env_id: str
    variant: str
    exp_name: str
    seed: int
    total_timesteps: int | None
    finished: bool
    last_step: int
    start_time: float
    scalars: dict[str, Series]
    images: dict[str, bytes] = field(default_factory=dict)
    config: dict = field(default_factory=dict)
    done_time_s: float | None = None  # done.json's training time over all sessions

    @property
    def name(self) -> str:
        return os.path.basename(self.path)

    def seconds_at(self, step: float, wall_time: float) -> float:
        """Training seconds up to ``step`` (an event at ``wall_time``): the logged training time
        (charts/train_time_s, the sessions of a resumed run without the time between them) at
        its first log at or after ``step``, else the wall time since the run's first event."""
        train = self.scalars.get(TRAIN_TIME_TAG)
        if train is None or not len(train.steps):
            return float(wall_time - self.start_time)
        i = min(int(np.searchsorted(train.steps, step)), len(train.steps) - 1)
        return float(train.values[i])

    def training_seconds(self) -> float:
        """The run's training time: done.json's, else the last logged, else first to last event."""
        if self.done_time_s is not None:
            return self.done_time_s
        train = self.scalars.get(TRAIN_TIME_TAG)
        if train is not None and len(train.values):
            return float(train.values[-1])
        return max(float(s.wall_times.max()) for s in self.scalars.values() if len(s.wall_times)) - self.start_time

    @property
    def complete(self) -> bool:
        """Finished (done.json), or, for runs from before done.json existed, logged up to at
        least 95% of the configured length (the algorithms stop at a whole number of updates)."""
        return self.finished or not self.total_timesteps or self.last_step >= 0.95 * self.total_timesteps


@dataclass
class Group:
    algo: str
    env_id: str
    variant: str
    exp_name: str
    total_timesteps: int | None
    runs: list[Run]
    length_in_label: bool = False  # set when groups differ only in their configured length

    @property
    def label(self) -> str:
        """The variant, with the exp name when it is not the sweep's <algo>_<variant>, and the
        configured length when that alone tells two groups apart."""
        label = self.variant if self.exp_name == f"{self.algo}_{self.variant}" else f"{self.variant} [{self.exp_name}]"
        return label + (f", {self.total_timesteps or '?'} steps" if self.length_in_label else "")


class ReportError(Exception):
    """Bad input: reported as one line, exit status 2."""


# ----------------------------------------------------------------------------- reading runs


def variant_of(config: dict, exp_name: str, algo: str) -> str:
    """The run's variant (crit_core.variant_name, written to config.json by cleancrit.run);
    for a run directory without one, the exp name's suffix if it names a sweep variant."""
    if config.get("variant"):
        return config["variant"]
    suffix = exp_name[len(algo) + 1 :] if exp_name.startswith(algo + "_") else exp_name
    return suffix if suffix in VARIANT_ORDER else "unknown"


def load_run(path: str) -> Run | None:
    """One run directory, or None when it has no TensorBoard event file."""
    if not any("tfevents" in f for f in os.listdir(path)):
        return None
    config = {}
    try:
        with open(os.path.join(path, "config.json")) as f:
            config = json.load(f)
    except (OSError, json.JSONDecodeError):
        pass
    done = None
    try:
        with open(os.path.join(path, "done.json")) as f:
            done = json.load(f)
    except (OSError, json.JSONDecodeError):
        pass
    parts = os.path.basename(path).split("__")
    env_id = config.get("env_id") or (parts[0] if len(parts) == 4 else "unknown")
    exp_name = config.get("exp_name") or (parts[1] if len(parts) == 4 else os.path.basename(path))
    seed = config.get("seed", int(parts[2]) if len(parts) == 4 and parts[2].isdigit() else -1)
    algo = config.get("algo") or next((a for a in KNOWN_ALGOS if exp_name.startswith(a + "_")), "unknown")

    accumulator = EventAccumulator(path, size_guidance={"scalars": 0, "images": 0})
    accumulator.Reload()
    tags = accumulator.Tags()
    scalars = {}
    for tag in tags["scalars"]:
        events = accumulator.Scalars(tag)
        order = np.argsort([e.step for e in events], kind="stable")  # steps in order, ties kept
        scalars[tag] = Series(
            np.array([events[i].step for i in order], dtype=np.int64),
            np.array([events[i].value for i in order], dtype=float),
            np.array([events[i].wall_time for i in order], dtype=float),
        )
    images = {tag: accumulator.Images(tag)[-1].encoded_image_string for tag in tags["images"] if tag in SCATTER_TAGS}
    first_times = [s.wall_times.min() for s in scalars.values() if len(s.wall_times)]
    try:
        first_times.append(accumulator.FirstEventTimestamp())  # the writer's creation
    except ValueError:
        pass
    last_steps = [int(s.steps.max()) for s in scalars.values() if len(s.steps)]
    last_step = int(done["global_step"]) if done and "global_step" in done else max(last_steps, default=0)
    return Run(
        path=path,
        algo=algo,
        env_id=env_id,
        variant=variant_of(config, exp_name, algo),
        exp_name=exp_name,
        seed=int(seed),
        total_timesteps=config.get("total_timesteps"),
        finished=done is not None,
        last_step=last_step,
        start_time=min(first_times) if first_times else math.nan,
        scalars=scalars,
        images=images,
        config=config,
        done_time_s=float(done["wall_time_s"]) if done and "wall_time_s" in done else None,
    )


def load_matching(pattern: str) -> list[Run]:
    """The runs whose directory matches a path glob (the benchmark tables' argument), in name
    order; a directory without event files is skipped."""
    paths = sorted(p for p in glob.glob(pattern) if os.path.isdir(p))
    return [run for run in map(load_run, paths) if run is not None]


def find_runs(runs_dir: str, include: str | tuple[str, ...] = "*") -> list[str]:
    """The run directories under runs_dir (those holding event files) whose name matches a glob
    of include."""
    if not os.path.isdir(runs_dir):
        raise ReportError(f"runs folder {runs_dir!r} does not exist")
    globs = (include,) if isinstance(include, str) else tuple(include)
    paths = []
    for root, _, files in os.walk(runs_dir):
        name = os.path.basename(root)
        if any("tfevents" in f for f in files) and any(fnmatch.fnmatch(name, g) for g in globs):
            paths.append(root)
    if not paths:
        raise ReportError(
            f"no run directories with TensorBoard event files under {runs_dir!r}" + matching(globs, "{!r}")
        )
    return sorted(paths)


def matching(globs: tuple[str, ...], quote: str) -> str:
    """' matching G1 or G2' for a report's sentences; nothing when every run was read."""
    return "" if globs == ("*",) else " matching " + " or ".join(quote.format(g) for g in globs)


def group_runs(runs: list[Run], notes: list[str]) -> list[Group]:
    """Groups by (algo, env, variant, exp name, configured length); one run per seed (the
    finished one, else the latest), the others named in the notes."""
    by_seed: dict[tuple, list[Run]] = defaultdict(list)
    for run in runs:
        by_seed[(run.algo, run.env_id, run.variant, run.exp_name, run.total_timesteps or 0, run.seed)].append(run)
    groups: dict[tuple, list[Run]] = defaultdict(list)
    for key, candidates in sorted(by_seed.items()):
        candidates.sort(key=lambda r: (r.finished, r.complete, r.start_time))
        chosen = candidates[-1]
        if len(candidates) > 1:
            why = "finished" if chosen.finished else "complete" if chosen.complete else "latest"
            notes.append(
                f"{chosen.env_id} {chosen.exp_name} seed {chosen.seed}: {len(candidates)} run directories; "
                f"used {chosen.name} ({why}), ignored " + ", ".join(r.name for r in candidates[:-1])
            )
        groups[key[:5]].append(chosen)
    order = {v: i for i, v in enumerate(VARIANT_ORDER)}
    out = sorted(
        (
            Group(*key[:4], total_timesteps=key[4] or None, runs=sorted(rs, key=lambda r: r.seed))
            for key, rs in groups.items()
        ),
        key=lambda g: (
            g.algo,
            g.env_id,
            order.get(g.variant, len(order)),
            g.variant,
            g.exp_name,
            g.total_timesteps or 0,
        ),
    )
    names = [(g.algo, g.env_id, g.variant, g.exp_name) for g in out]
    for g, name in zip(out, names):
        g.length_in_label = names.count(name) > 1
    return out


# ----------------------------------------------------------------------------- metrics


def return_at(series: Series, steps, window: int) -> np.ndarray:
    """Mean of the last `window` episodic returns logged at steps <= each of `steps`
    (NaN before the first episode ends)."""
    steps = np.asarray(steps)
    ends = np.searchsorted(series.steps, steps, side="right")
    starts = np.maximum(ends - window, 0)
    cumulative = np.concatenate([[0.0], np.cumsum(series.values)])
    count = np.maximum(ends - starts, 1)
    return np.where(ends > 0, (cumulative[ends] - cumulative[starts]) / count, np.nan)


def run_return(run: Run, step: float, window: int, tag: str = RETURN_TAG) -> float:
    """Return at `step`, NaN when the run logged no episode or has not reached that step."""
    series = run.scalars.get(tag)
    if series is None or not len(series.steps) or step > run.last_step:
        return math.nan
    return float(return_at(series, [step], window)[0])


def nominal_length(run: Run) -> int:
    return int(run.total_timesteps) if run.total_timesteps else run.last_step


def time_to_threshold(run: Run, threshold: float, window: int, tag: str = RETURN_TAG) -> tuple[float, float]:
    """(steps, seconds from the run's first event) at which the run's return first reaches
    `threshold`; NaN, NaN if it never does."""
    series = run.scalars.get(tag)
    if series is None:
        return math.nan, math.nan
    hit = stats.steps_to_score(series.steps, series.values, threshold, window)
    if hit is None:
        return math.nan, math.nan
    return float(series.steps[hit]), run.seconds_at(series.steps[hit], series.wall_times[hit])


def summary(values) -> dict:
    """Mean, sample std (ddof=1) and count of the finite values."""
    values = np.asarray([v for v in values if v is not None and np.isfinite(v)], dtype=float)
    if not len(values):
        return {"mean": None, "std": None, "n": 0}
    return {
        "mean": float(values.mean()),
        "std": float(values.std(ddof=1)) if len(values) > 1 else None,
        "n": int(len(values)),
    }


def fmt(stat: dict, digits: int = 1, of: int | None = None) -> str:
    """'mean ± std (n=k)'; n=k/of when some seeds are missing; 'n/a' when none."""
    if stat["n"] == 0:
        return "n/a" if of is None else f"n/a (0/{of})"
    n = f"{stat['n']}" if of is None or of == stat["n"] else f"{stat['n']}/{of}"
    std = f" ± {stat['std']:.{digits}f}" if stat["std"] is not None else ""
    return f"{stat['mean']:.{digits}f}{std} (n={n})"


def percent_change(value: float | None, reference: float | None) -> float | None:
    """(value - reference) / |reference| * 100; None when either is missing or reference is 0."""
    if value is None or reference is None or reference == 0:
        return None
    return (value - reference) / abs(reference) * 100.0


def change_against(stat: dict, vanilla: dict) -> tuple[float | None, float | None]:
    """The percent change of a group's mean against vanilla's, and the half-width of its 95%
    interval: Welch's interval of the difference of the means, in percent of |vanilla's mean|
    (None below two seeds a side)."""
    pct = percent_change(stat["mean"], vanilla["mean"])
    if pct is None:
        return None, None
    half = stats.welch_half_width(stat["std"], stat["n"], vanilla["std"], vanilla["n"])
    return pct, None if math.isnan(half) else half / abs(vanilla["mean"]) * 100.0


def fmt_pct(pct: float | None, half: float | None = None) -> str:
    """'+12.3%', with its 95% interval '+12.3% [-4.0, +28.6]' when ``half`` is given."""
    if pct is None:
        return "n/a"
    return f"{pct:+.1f}%" if half is None else f"{pct:+.1f}% [{pct - half:+.1f}, {pct + half:+.1f}]"


def iqm(scores: np.ndarray, axis=None):
    """Interquartile mean: the mean of the middle 50% of the runs (rliable's aggregate_iqm)."""
    return scipy.stats.trim_mean(scores, proportiontocut=0.25, axis=axis)


AGGREGATES = ("IQM", "median", "mean")


def aggregate_scores(tasks: list[np.ndarray]) -> dict[str, np.ndarray]:
    """rliable's aggregates over tasks' runs, each task [..., runs]: IQM over all runs pooled,
    median and mean over the tasks' mean scores (aggregate_median, aggregate_mean)."""
    task_means = np.stack([t.mean(-1) for t in tasks], axis=-1)
    return {
        "IQM": iqm(np.concatenate(tasks, axis=-1), axis=-1),
        "median": np.median(task_means, axis=-1),
        "mean": task_means.mean(-1),
    }


def stratified_bootstrap(scores_per_task: list[np.ndarray], reps: int, seed: int) -> dict:
    """Point estimates and 95% percentile intervals of the aggregates, resampling runs with
    replacement within each task: rliable's get_interval_estimates (StratifiedBootstrap,
    method 'percentile'), except that tasks may have different numbers of runs."""
    rng = np.random.default_rng(seed)
    points = aggregate_scores(scores_per_task)
    resampled = aggregate_scores([s[rng.integers(0, len(s), size=(reps, len(s)))] for s in scores_per_task])
    return {
        name: {
            "estimate": float(points[name]),
            "low": float(np.percentile(resampled[name], 2.5)),
            "high": float(np.percentile(resampled[name], 97.5)),
        }
        for name in AGGREGATES
    }


def mean_and_band(ys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Across seeds (rows), ignoring NaN: mean, 95% t-interval low/high (stats.t_interval; NaN
    where fewer than two seeds), seed count per column."""
    mean, half = np.array([stats.t_interval(column) for column in ys.T], dtype=float).reshape(-1, 2).T
    return mean, mean - half, mean + half, np.isfinite(ys).sum(0)


# ----------------------------------------------------------------------------- the tables


def vanilla_of(groups: list[Group], group: Group, baseline: str | None = None) -> Group | None:
    """The vanilla group for `group`'s algorithm and env: the one named `baseline` when given.
    Else, for the sweep's exp names (<algo>_<variant><suffix>): <algo>_vanilla<suffix>, the one
    with the same configured length if there are several. For other exp names: the only vanilla
    group there, if there is one."""
    candidates = [g for g in groups if g.algo == group.algo and g.env_id == group.env_id and g.variant == "vanilla"]
    if baseline is not None:
        return next((g for g in candidates if g.exp_name == baseline), None)
    prefix = f"{group.algo}_{group.variant}"
    if group.exp_name.startswith(prefix):
        wanted = f"{group.algo}_vanilla{group.exp_name[len(prefix) :]}"
        candidates = [g for g in candidates if g.exp_name == wanted]
        same_length = [g for g in candidates if g.total_timesteps == group.total_timesteps]
        if len(same_length) == 1:
            return same_length[0]
    return candidates[0] if len(candidates) == 1 else None


def finite_ends(values) -> tuple[float, float]:
    """The first and the last finite value of a logged series (a NaN such as scatter_q13's with no
    motif pair yet is skipped); NaN, NaN when there is none."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return (float(values[0]), float(values[-1])) if len(values) else (math.nan, math.nan)


def first_last(g: Group, tag: str) -> dict:
    """Summaries over the group's seeds of finite_ends of ``tag``."""
    ends = [finite_ends(r.scalars[tag].values) for r in g.runs if tag in r.scalars]
    ends = [e for e in ends if not math.isnan(e[0])]
    return {"first": summary([e[0] for e in ends]), "last": summary([e[1] for e in ends])}


def tables(groups: list[Group], args: Args, notes: list[str]) -> dict:
    """All the numbers of the report (report.json), per group and per comparison with vanilla."""
    rows, comparisons = [], []
    finals = {}
    for g in groups:
        final = [run_return(r, r.last_step, args.window, args.return_tag) if r.complete else math.nan for r in g.runs]
        half = [run_return(r, args.halfway * nominal_length(r), args.window, args.return_tag) for r in g.runs]
        finals[id(g)] = summary(final)
        motifs = {tag: first_last(g, tag) for tag in MOTIF_TAGS}
        spectra = {tag: first_last(g, tag) for tag in SPECTRAL_TAGS}
        train_time = [r.training_seconds() for r in g.runs]
        rows.append(
            {
                "algo": g.algo,
                "env_id": g.env_id,
                "variant": g.variant,
                "exp_name": g.exp_name,
                "label": g.label,
                "seeds": [r.seed for r in g.runs],
                "finished": sum(r.complete for r in g.runs),
                "steps": summary([r.last_step for r in g.runs]),
                "final_return": finals[id(g)],
                "return_at_halfway": summary(half),
                "training_time_s": summary(train_time),
                "motifs": motifs,
                "spectra": spectra,
                "_group": g,
            }
        )
    for row in rows:
        g = row["_group"]
        reference = vanilla_of(groups, g, args.baseline) if g.variant != "vanilla" else None
        row["vanilla"] = reference.exp_name if reference else None
        ref_row = next((r for r in rows if r["_group"] is reference), None)
        for stat, key in (("final_return", "final_change"), ("return_at_halfway", "halfway_change")):
            row[f"{key}_pct"], row[f"{key}_ci95_pct"] = (
                change_against(row[stat], ref_row[stat]) if ref_row else (None, None)
            )
        if g.variant != "vanilla" and reference is None:
            notes.append(
                f"{g.algo} {g.env_id} {g.label}: no (unique) vanilla group to compare with; "
                "percent changes and Table 1 left out"
            )
        if ref_row is None:
            continue
        if reference.total_timesteps != g.total_timesteps:
            notes.append(
                f"{g.algo} {g.env_id} {g.label}: compared with vanilla runs of another configured length "
                f"({reference.total_timesteps} against {g.total_timesteps} steps)"
            )
        means = [row["final_return"]["mean"], ref_row["final_return"]["mean"]]
        threshold = min(means) if None not in means else math.nan
        hits = [time_to_threshold(r, threshold, args.window, args.return_tag) for r in g.runs]
        ref_hits = [time_to_threshold(r, threshold, args.window, args.return_tag) for r in reference.runs]
        comparisons.append(
            {
                "algo": g.algo,
                "env_id": g.env_id,
                "variant": g.variant,
                "label": g.label,
                "vanilla": reference.exp_name,
                "threshold": None if math.isnan(threshold) else threshold,
                "steps": summary([h[0] for h in hits]),
                "seconds": summary([h[1] for h in hits]),
                "vanilla_steps": summary([h[0] for h in ref_hits]),
                "vanilla_seconds": summary([h[1] for h in ref_hits]),
                "seeds": len(g.runs),
                "vanilla_seeds": len(reference.runs),
            }
        )
    return {"groups": rows, "comparisons": comparisons}


def aggregates(groups: list[Group], args: Args, notes: list[str]) -> dict:
    """Per algorithm: normalized final returns and returns at 50% pooled across envs, IQM /
    median / mean with stratified-bootstrap intervals. Normalization per (algorithm, env):
    (x - lowest) / (highest - lowest) over every run's score of that algorithm and env in the
    report, so 0 is the worst run there and 1 the best."""
    out = {}
    for algo in sorted({g.algo for g in groups}):
        algo_groups = [g for g in groups if g.algo == algo]
        envs = sorted({g.env_id for g in algo_groups})
        out[algo] = {"envs": envs, "metrics": {}}
        for metric, step_of in (
            ("final_return", lambda r: r.last_step if r.complete else math.inf),
            ("return_at_halfway", lambda r: args.halfway * nominal_length(r)),
        ):
            scores = {
                id(g): np.array([run_return(r, step_of(r), args.window, args.return_tag) for r in g.runs])
                for g in algo_groups
            }
            bounds = {}
            for env in envs:
                pooled = np.concatenate([scores[id(g)] for g in algo_groups if g.env_id == env])
                pooled = pooled[np.isfinite(pooled)]
                if len(pooled) and pooled.max() > pooled.min():
                    bounds[env] = (pooled.min(), pooled.max())
                elif metric == "final_return":
                    notes.append(f"aggregate, {algo} {env}: all runs have the same (or no) score; env left out")
            per_label: dict[str, list[np.ndarray]] = defaultdict(list)
            env_count: dict[str, int] = defaultdict(int)
            for g in algo_groups:
                if g.env_id not in bounds:
                    continue
                lo, hi = bounds[g.env_id]
                normalized = (scores[id(g)] - lo) / (hi - lo)
                normalized = normalized[np.isfinite(normalized)]
                if len(normalized):
                    per_label[g.label].append(normalized)
                    env_count[g.label] += 1
            if metric == "final_return":
                scored_envs = len(bounds)
            out[algo]["metrics"][metric] = {
                label: {
                    "envs": env_count[label],
                    "runs": int(sum(len(s) for s in tasks)),
                    **stratified_bootstrap(tasks, args.bootstrap_reps, args.seed),
                }
                for label, tasks in per_label.items()
            }
        for label, entry in out[algo]["metrics"]["final_return"].items():
            if entry["envs"] < scored_envs:
                notes.append(f"aggregate, {algo} {label}: scores from {entry['envs']} of {scored_envs} envs only")
        out[algo]["probability_of_improvement"] = improvement_over_vanilla(groups, algo_groups, args)
    return out


def improvement_over_vanilla(groups: list[Group], algo_groups: list[Group], args: Args) -> dict:
    """Per variant label: cleancrit.stats.probability_of_improvement of its final returns over
    its vanilla group's (vanilla_of), over the envs where both have finished runs."""
    pairs: dict[str, tuple[list, list]] = defaultdict(lambda: ([], []))
    for g in algo_groups:
        base = vanilla_of(groups, g, args.baseline)
        if g.variant == "vanilla" or base is None:
            continue
        final = [
            np.array([run_return(r, r.last_step, args.window, args.return_tag) for r in grp.runs if r.complete])
            for grp in (g, base)
        ]
        final = [f[np.isfinite(f)] for f in final]
        if all(len(f) for f in final):
            pairs[g.label][0].append(final[0])
            pairs[g.label][1].append(final[1])
    return {
        label: {"envs": len(x), **stats.probability_of_improvement(x, y, args.bootstrap_reps, args.seed)}
        for label, (x, y) in pairs.items()
    }


# ----------------------------------------------------------------------------- figures


def slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.+-]+", "-", text).strip("-")


def panel_grid(count: int, width: float = 4.6, height: float = 3.4):
    cols = min(count, 4)
    rows = math.ceil(count / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows), dpi=100, squeeze=False)
    for ax in axes.flat[count:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:count])


def group_curve(g: Group, tag: str, grid: np.ndarray, window: int) -> np.ndarray:
    """[seeds, grid] values of `tag` (returns smoothed as in 'return at step'; other tags
    interpolated), NaN outside each run's logged range."""
    ys = np.full((len(g.runs), len(grid)), np.nan)
    for i, run in enumerate(g.runs):
        series = run.scalars.get(tag)
        if series is None or not len(series.steps):
            continue
        if tag in (RETURN_TAG, EVAL_RETURN_TAG):
            ys[i] = return_at(series, grid, window)
            ys[i, grid > run.last_step] = np.nan
        else:
            inside = (grid >= series.steps[0]) & (grid <= series.steps[-1])
            ys[i, inside] = np.interp(grid[inside], series.steps, series.values)
    return ys


def plot_curves(ax, groups: list[Group], tag: str, args: Args, band: bool = True) -> bool:
    """Mean across seeds (and a 95% t-interval band); False when no group logged the tag. The
    y-axis spans the seeds' own values: with two or three seeds the t-band reaches far outside
    them (t = 12.7 at n = 2) and would flatten every curve."""
    top = max((r.last_step for g in groups for r in g.runs), default=0)
    grid = np.linspace(0, max(top, 1), args.grid)
    drawn, lows, highs = False, [], []
    for g in groups:
        ys = group_curve(g, tag, grid, args.window)
        if not np.isfinite(ys).any():
            continue
        mean, low, high, n = mean_and_band(ys)
        (line,) = ax.plot(grid, mean, label=f"{g.label} (n={int(n.max())})")
        if band and (n > 1).any():
            ax.fill_between(grid, low, high, color=line.get_color(), alpha=0.2, linewidth=0)
        lows.append(np.nanmin(ys))
        highs.append(np.nanmax(ys))
        drawn = True
    if drawn and max(highs) > min(lows):
        margin = 0.05 * (max(highs) - min(lows))
        ax.set_ylim(min(lows) - margin, max(highs) + margin)
    ax.set_xlabel("environment steps")
    ax.xaxis.set_major_formatter(EngFormatter())  # 150k, 1M: readable tick labels
    ax.grid(alpha=0.3)
    if drawn:
        ax.legend(fontsize=7)
    else:
        ax.text(0.5, 0.5, f"{tag} not logged", ha="center", va="center", transform=ax.transAxes)
    return drawn


def learning_figures(groups: list[Group], args: Args, lines: list[str]) -> None:
    for algo in sorted({g.algo for g in groups}):
        envs = sorted({g.env_id for g in groups if g.algo == algo})
        fig, axes = panel_grid(len(envs))
        for ax, env in zip(axes, envs):
            plot_curves(ax, [g for g in groups if g.algo == algo and g.env_id == env], args.return_tag, args)
            ax.set(
                title=f"{algo.upper()} {env}", ylabel=f"{args.return_tag.split('/')[-1]} (mean of last {args.window})"
            )
        fig.tight_layout()
        fig.savefig(os.path.join(args.out, f"learning_curves_{algo}.png"))
        plt.close(fig)
        lines += [f"![learning curves {algo}](learning_curves_{algo}.png)", ""]


def ablation_figures(groups: list[Group], args: Args, lines: list[str]) -> None:
    wrote = False
    for algo in sorted({g.algo for g in groups}):
        panels = []  # one per env and sweep (exp names <algo>_<variant><suffix>)
        ablation = [
            g
            for g in groups
            if g.algo == algo and g.variant in ABLATION_VARIANTS and g.exp_name.startswith(f"{algo}_{g.variant}")
        ]
        for env, suffix in sorted({(g.env_id, g.exp_name[len(f"{algo}_{g.variant}") :]) for g in ablation}):
            present = [g for g in ablation if g.env_id == env and g.exp_name == f"{algo}_{g.variant}{suffix}"]
            if {g.variant for g in present} & {"motif", "criticality"}:
                panels.append((env + (f" [{suffix}]" if suffix else ""), present))
        if not panels:
            continue
        fig, axes = panel_grid(len(panels))
        for ax, (env, present) in zip(axes, panels):
            plot_curves(ax, present, args.return_tag, args, band=False)  # no bands, as in the paper
            ax.set(title=f"{algo.upper()} ablation, {env}", ylabel="return")
        fig.tight_layout()
        fig.savefig(os.path.join(args.out, f"ablation_{algo}.png"))
        plt.close(fig)
        lines += [f"![ablation {algo}](ablation_{algo}.png)", ""]
        wrote = True
    if not wrote:
        lines += ["No algorithm and env has the motif or criticality ablation variants: no Fig. 7.", ""]


def criticality_figures(groups: list[Group], args: Args, lines: list[str], notes: list[str]) -> None:
    for algo, env in sorted({(g.algo, g.env_id) for g in groups}):
        present = [g for g in groups if g.algo == algo and g.env_id == env]
        fig, axes = panel_grid(len(CRITICALITY_TAGS))
        missing = []
        for ax, (tag, title) in zip(axes, CRITICALITY_TAGS.items()):
            if not plot_curves(ax, present, tag, args):
                missing.append(tag)
            ax.set(title=title, ylabel=tag)
        fig.suptitle(f"{algo.upper()} {env}")
        fig.tight_layout()
        name = f"criticality_{algo}_{slug(env)}.png"
        fig.savefig(os.path.join(args.out, name))
        plt.close(fig)
        lines += [f"![criticality {algo} {env}]({name})", ""]
        if missing:
            notes.append(f"{algo} {env}: no run logged {', '.join(missing)}")


def aggregate_figure(algo: str, metrics: dict, args: Args) -> str | None:
    entries = metrics.get("final_return", {})
    if not entries:
        return None
    labels = list(entries)
    fig, axes = plt.subplots(
        1, len(AGGREGATES), figsize=(3.6 * len(AGGREGATES), 0.6 * len(labels) + 1.4), dpi=100, squeeze=False
    )
    for ax, name in zip(axes[0], AGGREGATES):
        for i, label in enumerate(labels):
            e = entries[label][name]
            ax.barh(i, e["high"] - e["low"], left=e["low"], height=0.6, alpha=0.6)
            ax.plot([e["estimate"]] * 2, [i - 0.3, i + 0.3], "k-", lw=2)
        ax.set(
            yticks=range(len(labels)),
            yticklabels=labels if name == "IQM" else [""] * len(labels),
            xlabel="normalized final return",
            title=name,
        )
        ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    path = f"aggregate_{algo}.png"
    fig.savefig(os.path.join(args.out, path))
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------- report.md

DEFINITIONS = """\
- **return at step s**: mean of the last {window} values of `{tag}` logged at
  steps <= s (fewer if fewer episodes have ended by then; undefined before the first one).
- **final return**: the return at the run's last step (`done.json`'s `global_step`, else the
  last logged step); undefined for a run that stopped early (no `done.json` and under 95% of
  its configured `total_timesteps`). **Return at {pct:g}%**: the return at {halfway:g} x the run's configured
  `total_timesteps`; undefined for a run that stopped before it.
- **mean ± std (n=k)**: over the seeds of a group, std the sample standard deviation (ddof=1);
  `n=k/m` when only k of the group's m seeds have the value.
- **change vs vanilla**: (mean of the variant - mean of vanilla) / |mean of vanilla| x 100,
  both means over seeds, vanilla of the same algorithm and env. At {pct:g}% of training this
  is the paper's "convergence rate" improvement (Section 5.3). In brackets, its 95% interval:
  Welch's t-interval of the difference of the two means, in percent of |mean of vanilla|
  (with two or more seeds on each side).
- **threshold** (Table 1): the lower of the two converged scores, min(mean final return of the
  variant, mean final return of vanilla). **Steps / seconds to threshold**: the first step at
  which a run's return reaches the threshold, and the training time to that point
  (`charts/train_time_s`: a resumed run's sessions without the time between them; for runs
  without that tag, the wall time from the run's first event); runs that never reach it are
  left out of the mean and counted in n. **Training time** (the returns table): `done.json`'s,
  the same measure. Times compare only runs on the same hardware under the same load.
- **Curves**: the mean over seeds with a 95% t-interval band (mean ± t(0.975, n-1) x std/sqrt(n));
  a curve continues past a shorter run's end with the seeds that are left.
- **Aggregates**: each run's score normalized per (algorithm, env) to (x - lowest) / (highest -
  lowest) over every run of that algorithm and env in this report; IQM over all runs of all
  envs (mean of the middle 50%, `scipy.stats.trim_mean(x, 0.25)`), median and mean of the
  envs' mean scores, with 95% percentile intervals from {reps} stratified bootstrap resamples
  (runs resampled within each env), as rliable's `get_interval_estimates` computes them.
"""


def uneven_notes(groups: list[Group], args: Args, notes: list[str]) -> None:
    """Append to ``notes`` what is uneven inside each group: single seeds, stopped runs,
    lengths, configs, missing tags."""
    for g in groups:
        who = f"{g.algo} {g.env_id} {g.label}"
        if len(g.runs) == 1:
            notes.append(f"{who}: a single seed ({g.runs[0].seed}); no std or band")
        stopped = [r.name for r in g.runs if not r.complete]
        if stopped:
            notes.append(
                f"{who}: {len(stopped)} run(s) stopped before their configured length (no done.json): "
                f"in the curves as far as they got, no final return: {', '.join(stopped)}"
            )
        older = [r.name for r in g.runs if r.complete and not r.finished]
        if older:
            notes.append(
                f"{who}: {len(older)} run(s) without done.json but logged to their configured length, "
                f"counted as finished: {', '.join(older)}"
            )
        lengths = sorted({r.last_step for r in g.runs})
        if len(lengths) > 1:
            notes.append(
                f"{who}: runs of different lengths ({lengths[0]:,} to {lengths[-1]:,} steps); final "
                "returns are each run's own last step, curves past the shortest use fewer seeds"
            )
        # a run saved before a setting existed trained with its ADDED_SETTINGS value
        configs = [cli.saved_settings(r.algo, r.config) for r in g.runs if r.config]
        differing = (
            sorted(
                k
                for k in set().union(*configs) - PER_RUN_KEYS
                if len({json.dumps(c.get(k), sort_keys=True) for c in configs}) > 1
            )
            if configs
            else []
        )
        if differing:
            shown = "; ".join(
                f"{k}: " + ", ".join(sorted({json.dumps(c.get(k), sort_keys=True) for c in configs}))
                for k in differing[:5]
            )
            notes.append(
                f"{who}: the seeds' configs differ ({shown}{'; ...' if len(differing) > 5 else ''}); "
                "give different settings different exp names (sweep --exp-suffix)"
            )
        for tag in (args.return_tag, *MOTIF_TAGS):
            lacking = [str(r.seed) for r in g.runs if tag not in r.scalars]
            if lacking:
                notes.append(f"{who}: seed(s) {', '.join(lacking)} logged no {tag}")


def returns_section(numbers: dict, pct: float) -> list[str]:
    """The final return and the return at the halfway point against vanilla."""
    body: list[str] = []
    body += [
        "## Returns and change against vanilla",
        "",
        f"| algo | env | variant | seeds (finished) | steps | final return | change | return at {pct:g}% | change | training time (s) |",  # noqa: E501
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in numbers["groups"]:
        body.append(
            f"| {row['algo']} | {row['env_id']} | {row['label']} | {len(row['seeds'])} ({row['finished']}) | "
            f"{fmt(row['steps'], 0)} | {fmt(row['final_return'])} | "
            f"{fmt_pct(row['final_change_pct'], row['final_change_ci95_pct'])} | "
            f"{fmt(row['return_at_halfway'], of=len(row['seeds']))} | "
            f"{fmt_pct(row['halfway_change_pct'], row['halfway_change_ci95_pct'])} | "
            f"{fmt(row['training_time_s'], 0)} |"
        )
    return body


def table1_section(numbers: dict) -> list[str]:
    """Table 1: steps and seconds to the lower converged score."""
    body: list[str] = []
    body += ["", "## Time and steps to the lower converged score (Table 1)", ""]
    if numbers["comparisons"]:
        body += [
            "| algo | env | variant | threshold | variant: steps | vanilla: steps | variant: seconds | vanilla: seconds |",  # noqa: E501
            "|---|---|---|---|---|---|---|---|",
        ]
        for c in numbers["comparisons"]:
            threshold = "n/a" if c["threshold"] is None else f"{c['threshold']:.1f}"
            body.append(
                f"| {c['algo']} | {c['env_id']} | {c['label']} | {threshold} | "
                f"{fmt(c['steps'], 0, c['seeds'])} | {fmt(c['vanilla_steps'], 0, c['vanilla_seeds'])} | "
                f"{fmt(c['seconds'], 1, c['seeds'])} | {fmt(c['vanilla_seconds'], 1, c['vanilla_seeds'])} |"
            )
    else:
        body.append("No group has a vanilla group of the same algorithm and env to compare with.")

    return body


def table2_section(numbers: dict) -> list[str]:
    """Table 2: the motif proportions, first -> last."""
    body: list[str] = []
    body += [
        "",
        "## Motif proportions, first -> last logged value (Table 2)",
        "",
        "| algo | env | variant | p4 | p5 | p9 | p10 |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in numbers["groups"]:
        cells = [f"{fmt(row['motifs'][t]['first'], 4)} -> {fmt(row['motifs'][t]['last'], 4)}" for t in MOTIF_TAGS]
        body.append(f"| {row['algo']} | {row['env_id']} | {row['label']} | " + " | ".join(cells) + " |")

    return body


def dose_response_section(groups: list[Group], numbers: dict, args: Args) -> list[str]:
    """The dose-response table and figure (cleancrit.dose); its numbers go into ``numbers``."""
    body: list[str] = []
    body += [
        "",
        "## Dose-response",
        "",
        "Per seed: the last logged value of each statistic; mean ± the 95% t-interval's half-width "
        "over seeds. Steps to the threshold average the seeds that reached it.",
        "",
    ]
    dose_lines, numbers["dose_response"] = dose_section(
        groups,
        lambda gs, g: vanilla_of(gs, g, args.baseline),
        args.dose_threshold,
        lambda r: run_return(r, r.last_step, args.window, args.return_tag) if r.complete else math.nan,
        lambda r, t: time_to_threshold(r, t, args.window, args.return_tag)[0],
        args.out,
        slug,
    )
    body += dose_lines or ["No algorithm and env has a baseline and two regularized groups.", ""]

    return body


def spectral_section(groups: list[Group], numbers: dict, args: Args, notes: list[str]) -> list[str]:
    """Fig. 6: the spectral figures and their first -> last table."""
    body: list[str] = []
    body += ["", "## Spectral radius, Lyapunov exponent, violation (Fig. 6)", ""]
    criticality_figures(groups, args, body, notes)
    body += [
        "First -> last logged value (the first finite one for scatter_q13, NaN until a motif pair",
        "exists); the paper's Fig. 6 ends near 1.000021.",
        "",
        "| algo | env | variant | " + " | ".join(t.removeprefix("crit/") for t in SPECTRAL_TAGS) + " |",
        "|---|---|---|" + "---|" * len(SPECTRAL_TAGS),
    ]
    for row in numbers["groups"]:
        cells = [f"{fmt(row['spectra'][t]['first'], 3)} -> {fmt(row['spectra'][t]['last'], 3)}" for t in SPECTRAL_TAGS]
        body.append(f"| {row['algo']} | {row['env_id']} | {row['label']} | " + " | ".join(cells) + " |")
    body.append("")

    return body


def scatter_section(groups: list[Group], args: Args, notes: list[str]) -> list[str]:
    """Fig. 5: each group's motif scatter before and after training (one seed), written as PNGs."""
    body: list[str] = []
    body += [
        "## Motif scatter before and after training (Fig. 5)",
        "",
        "One seed per group (the lowest); points on the red line satisfy w_ij w_ji = w_ii w_jj.",
        "",
    ]
    for g in groups:
        run = next((r for r in g.runs if r.images), None)
        if run is None:
            notes.append(f"{g.algo} {g.env_id} {g.label}: no run logged the motif scatter images")
            continue
        cells = []
        for tag in SCATTER_TAGS:
            if tag in run.images:
                name = f"scatter_{slug(g.algo)}_{slug(g.env_id)}_{slug(g.label)}_seed{run.seed}_{tag.rsplit('_', 1)[-1]}.png"  # noqa: E501
                with open(os.path.join(args.out, name), "wb") as f:
                    f.write(run.images[tag])
                cells.append(f"![{tag}]({name})")
        q13 = [r.scalars["crit/scatter_q13"].values for r in g.runs if "crit/scatter_q13" in r.scalars]
        share = (
            (
                f"; share of the motif pairs in quadrants I and III (w_ij w_ji and w_ii w_jj of one sign), "
                f"first -> last, mean over {len(q13)} seed(s): {np.mean([v[0] for v in q13]):.3f} -> "
                f"{np.mean([v[-1] for v in q13]):.3f}"
            )
            if q13
            else ""
        )
        body += [f"**{g.algo} {g.env_id} {g.label}**, seed {run.seed}{share}", "", " ".join(cells), ""]

    return body


def aggregate_section(aggregate: dict, args: Args, pct: float) -> list[str]:
    """The aggregate scores across envs and the probability of improvement over vanilla."""
    body: list[str] = []
    body += ["## Aggregate scores across envs (rliable-style)", ""]
    for algo, entry in aggregate.items():
        body += [
            f"**{algo.upper()}**, envs: {', '.join(entry['envs'])}",
            "",
            "| variant | score | envs | runs | IQM [95% CI] | median [95% CI] | mean [95% CI] |",
            "|---|---|---|---|---|---|---|",
        ]
        for metric, per_label in entry["metrics"].items():
            for label, e in per_label.items():
                cells = [f"{e[k]['estimate']:.3f} [{e[k]['low']:.3f}, {e[k]['high']:.3f}]" for k in AGGREGATES]
                what = "final" if metric == "final_return" else f"at {pct:g}%"
                body.append(f"| {label} | {what} | {e['envs']} | {e['runs']} | " + " | ".join(cells) + " |")
        figure = aggregate_figure(algo, entry["metrics"], args)
        body += ["", f"![aggregate {algo}]({figure})" if figure else "No env with distinct scores.", ""]
        if entry["probability_of_improvement"]:
            body += [
                "Probability of improvement over vanilla (final return; per env the share of (variant run, "
                "vanilla run) pairs the variant wins, ties half, averaged over envs; 95% stratified bootstrap):",
                "",
                "| variant | envs | P(variant > vanilla) [95% CI] |",
                "|---|---|---|",
            ]
            body += [
                f"| {label} | {e['envs']} | {e['estimate']:.3f} [{e['low']:.3f}, {e['high']:.3f}] |"
                for label, e in entry["probability_of_improvement"].items()
            ]
            body.append("")

    return body


def write_report(groups: list[Group], args: Args, notes: list[str], skipped: list[str]) -> str:
    os.makedirs(args.out, exist_ok=True)
    numbers = tables(groups, args, notes)
    aggregate = aggregates(groups, args, notes)
    pct = args.halfway * 100
    uneven_notes(groups, args, notes)
    lines = [
        "# cleancrit report",
        "",
        f"{sum(len(g.runs) for g in groups)} runs in {len(groups)} groups from `{args.runs_dir}`"
        + matching(tuple(args.include), "`{}`")
        + ".",
        "",
        "## Definitions",
        "",
        DEFINITIONS.format(
            window=args.window, tag=args.return_tag, pct=pct, halfway=args.halfway, reps=args.bootstrap_reps
        ),
        "",
    ]
    body: list[str] = ["## Learning curves (Fig. 4, Fig. 8)", ""]
    learning_figures(groups, args, body)
    body += ["## Ablation (Fig. 7)", ""]
    ablation_figures(groups, args, body)
    body += returns_section(numbers, pct)
    body += table1_section(numbers)
    body += table2_section(numbers)
    body += dose_response_section(groups, numbers, args)
    body += spectral_section(groups, numbers, args, notes)  # notes: the figures' missing tags
    body += scatter_section(groups, args, notes)
    body += aggregate_section(aggregate, args, pct)
    lines += ["## What is missing or uneven", ""]
    lines += (
        [f"- {n}" for n in notes + skipped]
        if notes or skipped
        else ["Nothing: every group has complete runs of equal length."]
    )
    lines += [""] + body
    with open(os.path.join(args.out, "report.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    for row in numbers["groups"]:
        del row["_group"]
    with open(os.path.join(args.out, "report.json"), "w") as f:
        json.dump(
            {
                "definitions": {"window": args.window, "halfway": args.halfway},
                **numbers,
                "aggregates": aggregate,
                "notes": notes + skipped,
            },
            f,
            indent=1,
        )
    return os.path.join(args.out, "report.md")


def main(args: Args) -> int:
    try:
        if args.window < 1 or not 0 < args.halfway <= 1 or args.grid < 2 or args.bootstrap_reps < 1:
            raise ReportError("--window >= 1, 0 < --halfway <= 1, --grid >= 2 and --bootstrap-reps >= 1 are needed")
        runs, skipped = [], []
        for path in find_runs(args.runs_dir, args.include):
            try:
                run = load_run(path)
            except OSError as e:  # e.g. removed while the report reads the folder
                skipped.append(f"{path}: unreadable ({e}); skipped")
                continue
            if run is not None and run.scalars:
                runs.append(run)
            else:
                skipped.append(f"{path}: no scalar events; skipped")
        if not runs:
            raise ReportError(f"no run under {args.runs_dir!r} logged any scalar")
        notes: list[str] = []
        path = write_report(group_runs(runs, notes), args, notes, skipped)
    except ReportError as e:
        print(f"report: error: {e}", file=sys.stderr)
        return 2
    print(f"report: wrote {path} ({len(runs)} runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(Args)))
