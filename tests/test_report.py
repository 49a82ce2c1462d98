"""cleancrit.report on synthetic event files with known values: exact table numbers."""

import json
import math
import os

import matplotlib.colors
import numpy as np
import pytest
import scipy.stats
from torch.utils.tensorboard import SummaryWriter

from cleancrit import dose as dose_mod
from cleancrit import report
from cleancrit.plots import plt

T0 = 1000.0  # wall time of each run's first event; returns are logged at T0 + step / 10


def write_run(
    runs,
    name,
    returns,
    p_first=0.0125,
    p_last=0.1,
    total=1000,
    done=True,
    config=None,
    scatter=True,
    end=None,
    eval_returns=(),
    resumed_after=None,
):
    """A run directory as the algorithms write it: events up to step `end` (default: total),
    config.json, done.json; ``resumed_after`` (a step): the run stopped there and was resumed
    an hour later, and logs its training time (charts/train_time_s, the step / 10 s)."""
    end = total if end is None else end
    wall = lambda step: T0 + step / 10 + (3600 if resumed_after is not None and step > resumed_after else 0)  # noqa: E731
    env, exp, seed, _ = name.split("__")
    d = os.path.join(runs, name)
    w = SummaryWriter(d)
    for m in (4, 5, 9, 10):
        w.add_scalar(f"crit/p{m}", p_first, 0, walltime=T0)
        w.add_scalar(f"crit/p{m}", p_last, end, walltime=wall(end))
    for tag in report.CRITICALITY_TAGS:
        w.add_scalar(tag, 1.2, 0, walltime=T0)
        w.add_scalar(tag, 1.0, end, walltime=wall(end))
    for step, q in ((0, math.nan), (end // 2, 0.5), (end, 0.25)):  # NaN: no motif pair yet
        w.add_scalar("crit/scatter_q13", q, step, walltime=wall(step))
    for step, r in returns:
        w.add_scalar("charts/episodic_return", r, step, walltime=wall(step))
        if resumed_after is not None:
            w.add_scalar("charts/train_time_s", step / 10, step, walltime=wall(step))
    for step, r in eval_returns:
        w.add_scalar("charts/eval_return", r, step, walltime=wall(step))
    if scatter:
        fig, ax = plt.subplots()
        ax.plot([0, 1])
        w.add_figure("crit/motif_scatter_before", fig, 0)
        plt.close(fig)
    w.close()
    cfg = {
        "algo": "ppo",
        "env_id": env,
        "exp_name": exp,
        "seed": int(seed),
        "total_timesteps": total,
        "variant": exp.split("_", 1)[1],
        "init": "default",
        "hidden_size": 16,
    } | (config or {})
    with open(os.path.join(d, "config.json"), "w") as f:
        json.dump(cfg, f)
    if done:
        with open(os.path.join(d, "done.json"), "w") as f:
            json.dump({"global_step": total, "wall_time_s": total / 10, "recent_return": 0.0}, f)


@pytest.fixture
def known_runs(tmp_path):
    runs = str(tmp_path / "runs")
    steps = (100, 300, 500, 700, 1000)
    write_run(runs, "Env-v0__ppo_vanilla__1__1", zip(steps, (10, 20, 30, 40, 50)), scatter=True)
    write_run(runs, "Env-v0__ppo_vanilla__2__1", zip(steps, (10, 10, 50, 50, 70)))
    write_run(runs, "Env-v0__ppo_motif+criticality__1__1", zip(steps, (20, 40, 60, 60, 60)), 0.0125, 0.100)
    write_run(runs, "Env-v0__ppo_motif+criticality__2__1", zip(steps, (30, 50, 70, 80, 80)), 0.0127, 0.098)
    return runs


def test_return_at_is_the_mean_of_the_last_window_episodes():
    s = report.Series(np.array([10, 20, 20, 40]), np.array([1.0, 2.0, 3.0, 4.0]), np.zeros(4))
    got = report.return_at(s, [5, 10, 20, 39, 40, 100], window=2)
    np.testing.assert_allclose(got, [np.nan, 1.0, 2.5, 2.5, 3.5, 3.5])


def test_iqm_and_bootstrap():
    assert report.iqm(np.arange(1.0, 9.0)) == 4.5  # mean of 3, 4, 5, 6
    out = report.stratified_bootstrap([np.full(4, 0.5), np.full(3, 0.7)], reps=100, seed=0)
    assert out["mean"] == {"estimate": pytest.approx(0.6), "low": pytest.approx(0.6), "high": pytest.approx(0.6)}
    assert out["median"]["estimate"] == pytest.approx(0.6)  # median of the two envs' means


def test_tables_from_known_values(known_runs, tmp_path):
    out = tmp_path / "report"
    assert report.main(report.Args(runs_dir=known_runs, out=str(out), window=2, bootstrap_reps=200)) == 0
    numbers = json.loads((out / "report.json").read_text())
    vanilla, crit = numbers["groups"]
    assert (vanilla["variant"], crit["variant"]) == ("vanilla", "motif+criticality")
    # final = mean of the last 2 returns at step 1000; 50% = at step 500
    assert vanilla["final_return"] == {"mean": 52.5, "std": pytest.approx(np.std([45, 60], ddof=1)), "n": 2}
    assert vanilla["return_at_halfway"]["mean"] == 27.5  # (20+30)/2, (10+50)/2
    assert crit["final_return"]["mean"] == 70.0  # 60, 80
    assert crit["return_at_halfway"]["mean"] == 55.0  # 50, 60
    assert crit["halfway_change_pct"] == 100.0  # (55 - 27.5) / 27.5
    assert crit["final_change_pct"] == pytest.approx(100 * 17.5 / 52.5)
    # the intervals' oracle: scipy's Welch test of the seeds' values, in percent of vanilla's mean
    for key, values, reference in (
        ("final_change", ([60, 80], [45, 60]), 52.5),
        ("halfway_change", ([50, 60], [25, 30]), 27.5),
    ):
        low, high = scipy.stats.ttest_ind(*values, equal_var=False).confidence_interval(0.95)
        pct, half = crit[f"{key}_pct"], crit[f"{key}_ci95_pct"]
        assert (pct - half, pct + half) == (pytest.approx(100 * low / reference), pytest.approx(100 * high / reference))
    assert vanilla["halfway_change_ci95_pct"] is None
    (c,) = numbers["comparisons"]
    assert c["threshold"] == 52.5  # the lower converged score: vanilla's
    # rolling-2 returns reach 52.5 at step 700 (seed 1: (60+60)/2) and 500 (seed 2: (50+70)/2)
    assert c["steps"] == {"mean": 600.0, "std": pytest.approx(141.42135623730951), "n": 2}
    assert c["seconds"]["mean"] == pytest.approx(60.0)  # 70 s and 50 s after the first event
    # vanilla: seed 1 never reaches 52.5 (45 at the end), seed 2 at step 1000 ((50+70)/2)
    assert c["vanilla_steps"] == {"mean": 1000.0, "std": None, "n": 1}
    assert c["vanilla_seconds"]["mean"] == pytest.approx(100.0)
    p4 = crit["motifs"]["crit/p4"]
    assert p4["first"]["mean"] == pytest.approx(0.0126) and p4["last"]["mean"] == pytest.approx(0.099)
    # final returns 60, 80 against vanilla's 45, 60: 60 > 45, 60 = 60 (half), 80 > 45, 80 > 60
    improvement = numbers["aggregates"]["ppo"]["probability_of_improvement"]["motif+criticality"]
    assert (improvement["estimate"], improvement["envs"]) == (3.5 / 4, 1)

    md = (out / "report.md").read_text()
    assert (
        "| ppo | Env-v0 | motif+criticality | 2 (2) | 1000 ± 0 (n=2) | 70.0 ± 14.1 (n=2) | +33.3% [-77.2, +143.9] | "
        "55.0 ± 7.1 (n=2) | +100.0% [-25.8, +225.8] |" in md
    )
    assert (
        "| ppo | Env-v0 | motif+criticality | 52.5 | 600 ± 141 (n=2) | 1000 (n=1/2) | 60.0 ± 14.1 (n=2) | 100.0 (n=1/2) |"  # noqa: E501
        in md
    )
    assert "0.0126 ± 0.0001 (n=2) -> 0.0990 ± 0.0014 (n=2)" in md
    # Fig. 6's table: first -> last of each spectral figure, scatter_q13 from its first finite value
    assert crit["spectra"]["crit/scatter_q13"]["first"]["mean"] == 0.5
    assert crit["spectra"]["crit/scatter_q13"]["last"]["mean"] == 0.25
    assert "| 1.200 ± 0.000 (n=2) -> 1.000 ± 0.000 (n=2) |" in md
    assert "| 0.500 ± 0.000 (n=2) -> 0.250 ± 0.000 (n=2) |" in md
    assert crit["spectra"]["crit/max_re_eig_W"]["first"]["n"] == 0  # not logged: n/a, no error
    assert "Nothing: every group has complete runs" in md
    for png in (
        "learning_curves_ppo.png",
        "criticality_ppo_Env-v0.png",
        "aggregate_ppo.png",
        "scatter_ppo_Env-v0_vanilla_seed1_before.png",
    ):
        img = plt.imread(out / png)[..., :3]
        assert img.ndim == 3 and min(img.shape[:2]) > 200 and img.std() > 0.05, png  # a drawn figure
    # both groups are drawn: matplotlib's first two line colours appear in the learning curves
    curves = plt.imread(out / "learning_curves_ppo.png")[..., :3]
    for colour in ("#1f77b4", "#ff7f0e"):
        rgb = np.array(matplotlib.colors.to_rgb(colour))
        assert (np.abs(curves - rgb).max(-1) < 0.02).sum() > 100, colour
    assert "ablation_ppo.png" not in md  # neither motif nor criticality alone: no Fig. 7


def test_eval_return_tag(tmp_path):
    """--return-tag charts/eval_return reads the evaluations instead of the training episodes."""
    runs, out = str(tmp_path / "runs"), tmp_path / "report"
    steps = (250, 500, 750, 1000)
    for seed, evals in ((1, (100, 400, 900, 1000)), (2, (100, 200, 500, 800))):
        write_run(
            runs,
            f"Env-v0__td3_vanilla__{seed}__1",
            zip(steps, (5, 5, 5, 5)),
            config={"algo": "td3"},
            eval_returns=zip(steps, evals),
        )
    args = dict(runs_dir=runs, out=str(out), bootstrap_reps=50, window=1)
    assert report.main(report.Args(**args, return_tag="charts/eval_return")) == 0
    (group,) = json.loads((out / "report.json").read_text())["groups"]
    assert group["final_return"]["mean"] == 900.0  # (1000 + 800) / 2
    assert group["return_at_halfway"]["mean"] == 300.0  # (400 + 200) / 2, at step 500
    assert "`charts/eval_return`" in (out / "report.md").read_text()
    assert report.main(report.Args(**args)) == 0  # the default: the training episodes
    (group,) = json.loads((out / "report.json").read_text())["groups"]
    assert group["final_return"]["mean"] == 5.0


def test_a_setting_newer_than_a_run_counts_as_the_value_it_trained_with(known_runs, tmp_path):
    # each exp's seed 1 predates --recurrent-lr-scale (trained at 1.0, cli.ADDED_SETTINGS); vanilla's
    # seed 2 has it at 1.0, td3_slow's at 0.1: only td3_slow's configs differ
    for name, config in (
        ("Env-v0__td3_vanilla__1__1", {}),
        ("Env-v0__td3_vanilla__2__1", {"recurrent_lr_scale": 1.0}),
        ("Env-v0__td3_slow__1__1", {}),
        ("Env-v0__td3_slow__2__1", {"recurrent_lr_scale": 0.1}),
    ):
        write_run(known_runs, name, [(10, 1.0)], config={"algo": "td3"} | config)
    out = tmp_path / "report"
    assert report.main(report.Args(runs_dir=known_runs, out=str(out), window=2, bootstrap_reps=50)) == 0
    md = (out / "report.md").read_text()
    assert "td3 Env-v0 vanilla: the seeds' configs differ" not in md
    assert "td3 Env-v0 slow: the seeds' configs differ (recurrent_lr_scale: 0.1, 1.0)" in md


def test_uneven_runs_are_stated(known_runs, tmp_path):
    steps = (100, 300, 500)
    write_run(known_runs, "Env-v0__ppo_motif__1__1", zip(steps, (1, 2, 3)), done=False, end=500)  # stopped
    write_run(known_runs, "Env-v0__ppo_motif__1__2", zip(steps, (1, 2, 3)), done=False, end=500)  # duplicate
    write_run(known_runs, "Other-v0__ppo_vanilla__1__1", [], config={"hidden_size": 32})  # no episodes
    write_run(known_runs, "Other-v0__ppo_vanilla__2__1", [(10, 1.0)])
    out = tmp_path / "report"
    assert report.main(report.Args(runs_dir=known_runs, out=str(out), window=2, bootstrap_reps=50)) == 0
    md = (out / "report.md").read_text()
    assert "ppo Env-v0 motif: a single seed (1)" in md
    assert "ppo Env-v0 motif: 1 run(s) stopped before their configured length" in md
    assert "2 run directories; used Env-v0__ppo_motif__1__2 (latest), ignored Env-v0__ppo_motif__1__1" in md
    assert "ppo Other-v0 vanilla: the seeds' configs differ (hidden_size: 16, 32)" in md
    assert "ppo Other-v0 vanilla: seed(s) 1 logged no charts/episodic_return" in md
    assert "ablation_ppo.png" in md  # motif exists for Env-v0
    # the motif run stopped at step 500 of 1000: its return at 50% is defined, its final return not
    row = next(r for r in json.loads((out / "report.json").read_text())["groups"] if r["variant"] == "motif")
    assert row["return_at_halfway"]["mean"] == 2.5 and row["final_return"]["n"] == 0
    assert "| ppo | Env-v0 | motif | 1 (0) | 500 (n=1) | n/a | n/a | 2.5 (n=1) | -90.9% |" in md


def test_bad_input_is_one_line(tmp_path, capsys):
    assert report.main(report.Args(runs_dir=str(tmp_path / "nope"))) == 2
    assert capsys.readouterr().err.strip().count("\n") == 0
    (tmp_path / "empty").mkdir()
    assert report.main(report.Args(runs_dir=str(tmp_path / "empty"))) == 2
    assert "no run directories" in capsys.readouterr().err


def test_include_reads_the_runs_any_glob_matches(known_runs, capsys):
    found = report.find_runs(known_runs, ("*__ppo_vanilla__1__*", "*criticality__2__*"))
    assert [os.path.basename(p) for p in found] == ["Env-v0__ppo_motif+criticality__2__1", "Env-v0__ppo_vanilla__1__1"]
    assert len(report.find_runs(known_runs, "*")) == 4
    assert report.main(report.Args(runs_dir=known_runs, include=("Other-*", "*__sac_*"))) == 2
    assert "matching 'Other-*' or '*__sac_*'" in capsys.readouterr().err


def test_load_matching_reads_the_run_directories_a_path_glob_matches(known_runs):
    os.makedirs(os.path.join(known_runs, "Env-v0__ppo_vanilla__3__1"))  # no event file yet
    open(os.path.join(known_runs, "Env-v0__ppo_vanilla__4__1"), "w").close()  # a file, not a run
    runs = report.load_matching(os.path.join(known_runs, "Env-v0__ppo_vanilla__*"))
    assert [(r.name, r.seed) for r in runs] == [("Env-v0__ppo_vanilla__1__1", 1), ("Env-v0__ppo_vanilla__2__1", 2)]
    assert report.finite_ends(runs[0].scalars["crit/scatter_q13"].values) == (0.5, 0.25)  # the NaN skipped
    assert all(math.isnan(x) for x in report.finite_ends([math.nan]))


def test_dose_response_table_and_baseline(tmp_path):
    """Two vanilla groups (the report must be told which is the baseline), a dose series with
    the shared Adam at doses 0.1 and 1, one with sgd, and an unequal-lambda group: the table's
    numbers are the seeds' own, steps to the threshold come from the smoothed returns."""
    runs = str(tmp_path / "runs")
    steps = (100, 300, 500, 700, 1000)
    reg = lambda lm, lc, **kw: {"reg": {"crit": True, "lambda_motif": lm, "lambda_crit": lc} | kw}  # noqa: E731
    vanilla, mc = {1: (10, 50, 90, 100, 100), 2: (10, 30, 70, 100, 100)}, {"variant": "motif+criticality"}
    lyap = {"variant": "lyapunov"} | reg(30.0, 10.0, crit_mode="lyapunov", lyap_target=-0.05, lambda_lyap=1.0)
    groups = {  # exp name: (returns of seed s, config, other arguments to write_run)
        "ppo_vanilla_dr": (lambda s: vanilla[s], {"variant": "vanilla"}, {}),
        "ppo_vanilla_other": (lambda s: (0,) * 5, {"variant": "vanilla"}, {}),
        "ppo_motif+criticality_dr_d0.1": (lambda s: (10, 40, 100, 100, 100), mc | reg(0.1, 0.1), {}),
        "ppo_motif+criticality_dr_d1": (lambda s: (5, 5, 5, 5, 10 * s), mc | reg(1.0, 1.0), {"p_last": 0.09}),
        "ppo_motif+criticality_dr_sgd": (lambda s: (5,) * 5, mc | reg(1, 1, reg_optimizer="sgd", reg_sgd_lr=0.01), {}),
        "ppo_motif+criticality_dr_default": (lambda s: (5,) * 5, mc | reg(30.0, 10.0), {}),
        "ppo_lyapunov_dr_lyapunov-0.05": (lambda s: vanilla[1], lyap, {}),
    }
    for seed in (1, 2):
        for name, (returns, config, extra) in groups.items():
            write_run(runs, f"Env-v0__{name}__{seed}__1", zip(steps, returns(seed)), config=config, **extra)
    out = tmp_path / "report"
    args = report.Args(
        runs_dir=runs, out=str(out), window=1, bootstrap_reps=50, baseline="ppo_vanilla_dr", dose_threshold=90.0
    )
    assert report.main(args) == 0
    dose = json.loads((out / "report.json").read_text())["dose_response"]["ppo Env-v0"]
    assert dose["baseline"] == "ppo_vanilla_dr" and dose["threshold"] == 90.0
    rows = {r["label"].split("[")[-1].rstrip("]"): r for r in dose["rows"]}
    base = rows["ppo_vanilla_dr"]
    assert base["series"] is None and base["steps_to_threshold"][:1] == [(500 + 700) / 2]
    d01, d1 = rows["ppo_motif+criticality_dr_d0.1"], rows["ppo_motif+criticality_dr_d1"]
    assert (d01["dose"], d01["series"]) == (0.1, "shared, values") and d01["steps_to_threshold"][0] == 500
    assert d1["dose"] == 1.0 and d1["reached"] == 0 and d1["final_return"][0] == pytest.approx(15.0)
    half = 12.706204736174707 * np.std([10, 20], ddof=1) / np.sqrt(2)  # t(0.975, 1 dof)
    assert d1["final_return"][1] == pytest.approx(half)
    assert d1["crit/p4"][0] == pytest.approx(0.09)
    sgd = rows["ppo_motif+criticality_dr_sgd"]
    assert (sgd["dose"], sgd["series"]) == (pytest.approx(0.01), "sgd, values")
    assert rows["ppo_motif+criticality_dr_default"]["dose"] is None
    assert "ppo_vanilla_other" not in rows  # not the baseline, not regularized
    lyap = rows["ppo_lyapunov_dr_lyapunov-0.05"]  # the global mode: labelled by its target, no motif dose
    assert (lyap["dose"], lyap["series"]) == (None, "lyapunov, target -0.05, lambda_lyap 1")
    assert (out / "dose_ppo_Env-v0.png").stat().st_size > 10_000
    text = (out / "report.md").read_text()
    assert "baseline `ppo_vanilla_dr`, threshold 90" in text and "lambdas 30, 10 (shared, values)" in text
    assert "| lyapunov, target -0.05, lambda_lyap 1 |" in text
    # violations span magnitudes (the paper's core starts near 1e-6): significant digits
    assert dose_mod.fmt_ci((1.31e-6, 2.5e-8, 3), 3, general=True) == "1.31e-06 ± 2.5e-08"
    assert dose_mod.fmt_ci((0.5, math.nan, 1), 3) == "0.500"
    # without --baseline the variants have no unique vanilla group: no dose section, a note
    args.baseline = None
    assert report.main(args) == 0
    assert json.loads((out / "report.json").read_text())["dose_response"] == {}


def test_a_resumed_runs_time_leaves_out_the_gap(tmp_path):
    """Seconds to the threshold and the training time count a resumed run's sessions, not the
    hour between them (charts/train_time_s and done.json); a run without the tag falls back
    to its events' wall times."""
    runs, out, steps = str(tmp_path / "runs"), tmp_path / "report", (100, 300, 500, 700, 1000)
    write_run(runs, "Env-v0__ppo_vanilla__1__1", zip(steps, (10, 20, 30, 40, 50)))
    write_run(runs, "Env-v0__ppo_motif__1__1", zip(steps, (10, 20, 30, 60, 60)), resumed_after=500)
    assert report.main(report.Args(runs_dir=runs, out=str(out), window=1, bootstrap_reps=50)) == 0
    numbers = json.loads((out / "report.json").read_text())
    (c,) = numbers["comparisons"]
    assert c["threshold"] == 50.0 and c["steps"]["mean"] == 700.0
    assert c["seconds"]["mean"] == pytest.approx(70.0)  # not 70 + 3600
    assert c["vanilla_steps"]["mean"] == 1000.0 and c["vanilla_seconds"]["mean"] == pytest.approx(100.0)
    assert [g["training_time_s"]["mean"] for g in numbers["groups"]] == [pytest.approx(100.0)] * 2  # done.json's
    assert "training time (s)" in (out / "report.md").read_text()


def test_curves_span_the_seeds_values_not_the_t_band():
    """Two seeds give a 95% t-band 12.7 standard errors wide; the axis keeps to the seeds'
    values (5% margin), so the curves stay readable."""
    steps = np.array([0.0, 100.0, 200.0])
    runs = [
        report.Run(
            path=f"r{seed}",
            algo="ppo",
            env_id="E",
            variant="vanilla",
            exp_name="ppo_vanilla",
            seed=seed,
            total_timesteps=200,
            finished=True,
            last_step=200,
            start_time=0.0,
            scalars={"crit/rho_W": report.Series(steps, values, steps)},
        )
        for seed, values in ((1, np.array([1.0, 2.0, 3.0])), (2, np.array([1.0, 4.0, 5.0])))
    ]
    group = report.Group("ppo", "E", "vanilla", "ppo_vanilla", 200, runs)
    fig, ax = plt.subplots()
    assert report.plot_curves(ax, [group], "crit/rho_W", report.Args(runs_dir="unused", grid=5))
    low, high = ax.get_ylim()
    plt.close(fig)
    assert low == pytest.approx(1.0 - 0.2) and high == pytest.approx(5.0 + 0.2)
