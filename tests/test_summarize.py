"""benchmarks/tables/summarize.py's readers of logged scalars, against hand-worked series."""

import importlib.util
import pathlib

import numpy as np

from cleancrit import report

spec = importlib.util.spec_from_file_location(
    "summarize", pathlib.Path(__file__).parents[1] / "benchmarks" / "tables" / "summarize.py"
)
summarize = importlib.util.module_from_spec(spec)
spec.loader.exec_module(summarize)


def series(pairs):
    steps, values = zip(*pairs)
    return report.Series(np.array(steps), np.array(values, dtype=float), np.zeros(len(steps)))


def test_at_reads_only_steps_up_to_the_query():
    """--at's eval (a window of 1) and rolling mean, through cleancrit.report.return_at."""
    ev = series([(5000, 10.0), (10000, 500.0), (15000, 1000.0)])
    assert list(summarize.return_at(ev, [12000, 15000], 1)) == [500.0, 1000.0]
    assert np.isnan(summarize.return_at(ev, [4999], 1)[0])
    rets = series([(100, 1.0), (200, 2.0), (300, 3.0), (400, 10.0)])
    assert summarize.return_at(rets, [350], 2)[0] == 2.5  # episodes at 200 and 300
    assert summarize.return_at(rets, [400], 20)[0] == 4.0  # fewer than the window: all of them
    assert np.isnan(summarize.return_at(rets, [50], 2)[0])


def test_steps_to_is_the_first_full_window_at_the_threshold():
    rets = series([(100, 0.0), (200, 10.0), (300, 10.0), (400, 10.0)])
    assert summarize.steps_to(rets, 10.0, window=2) == 300  # (10 + 10) / 2 first at step 300
    assert summarize.steps_to(rets, 11.0, window=2) is None


def test_seed_intervals_merges_runs_over_recorded_seeds(tmp_path, capsys):
    """benchmarks/tables/seed_intervals.py: a finished run on disk replaces its CSV row, an unfinished one
    and another task's are left out, the interval is mean +- t(0.975, n-1) s / sqrt(n)
    (t = 12.706 at n = 2), and --record appends what the CSV lacks."""
    import json

    from torch.utils.tensorboard import SummaryWriter

    spec = importlib.util.spec_from_file_location(
        "seed_intervals", pathlib.Path(__file__).parents[1] / "benchmarks" / "tables" / "seed_intervals.py"
    )
    seed_intervals = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(seed_intervals)
    for seed, done, env in ((1, True, "Env"), (3, False, "Env"), (4, True, "Other")):
        run = tmp_path / f"Env__g__{seed}"
        writer = SummaryWriter(str(run))
        for i, value in enumerate([0.0, 10.0, 10.0, 20.0]):  # window 2: 10 first at step 300
            writer.add_scalar("charts/episodic_return", value, (i + 1) * 100)
        writer.close()
        (run / "config.json").write_text(json.dumps({"env_id": env, "exp_name": "g", "seed": seed}))
        if done:
            (run / "done.json").write_text("{}")
    recorded = tmp_path / "recorded.csv"
    header = (
        "env_id,exp_name,seed,backward,steps_to_threshold,final,best,"
        "lyapunov_last,lyapunov_half_mean,lyap_estimate_half_mean,cpu\n"
    )
    recorded.write_text(
        header
        + "Env,g,1,autograd,999,1.0,1.0,0,,,c\nEnv,g,2,autograd,500,25.0,30.0,0,-0.5,,c\nOther,g,4,x,1,1,1,0,,,c\n"
    )
    seed_intervals.main(
        seed_intervals.Args(
            pattern=str(tmp_path / "Env__*"), threshold=10.0, window=2, recorded=str(recorded), env_id="Env"
        )
    )
    row = capsys.readouterr().out.strip().splitlines()[-1]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[:3] == ["`g`", "1,2", "2 of 2"]
    # steps: 300 (run, not the CSV's 999) and 500: mean 400, s = 141.42, half-width 12.706 * 100
    assert cells[3] == "400 +- 1271"
    # finals: (10 + 20) / 2 = 15 and 25: mean 20, s = 7.071, half-width 12.706 * 5 = 63.5
    assert cells[4] == "20 +- 64"
    assert cells[5] == "-0.500 (1 of 2)"
    # --record appends the finished runs of the task that the CSV lacks
    empty = tmp_path / "empty.csv"
    empty.write_text(header)
    seed_intervals.main(
        seed_intervals.Args(
            pattern=str(tmp_path / "Env__*"), threshold=10.0, window=2, recorded=str(empty), env_id="Env", record=True
        )
    )
    assert empty.read_text() == header + f"Env,g,1,handwritten,300,15.0,15.0,,,,{seed_intervals.cpu_name()}\n"


def test_span_means_average_each_half_open_span():
    """benchmarks/tables/spans.py: span i holds the steps in [edges[i], edges[i+1])."""
    spec = importlib.util.spec_from_file_location(
        "spans", pathlib.Path(__file__).parents[1] / "benchmarks" / "tables" / "spans.py"
    )
    spans = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(spans)
    s = series([(0, 1.0), (50, 3.0), (100, 10.0), (150, 20.0), (300, 7.0)])
    means = spans.span_means(s, [0, 100, 200, 300])
    assert means[:2] == [2.0, 15.0]  # step 100 opens the second span, not the first
    assert np.isnan(means[2])  # step 300 is the last edge: outside every span
