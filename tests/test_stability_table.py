"""benchmarks/tables/stability.py's collapse check, against a series worked by hand."""

import dataclasses
import importlib.util
import pathlib
import shutil

TABLES = pathlib.Path(__file__).parents[1] / "benchmarks" / "tables"
spec = importlib.util.spec_from_file_location("stability", TABLES / "stability.py")
stability = importlib.util.module_from_spec(spec)
spec.loader.exec_module(stability)


def test_collapse_measures_the_longest_stretch_below_low_after_first_learning():
    # Window 2: the rolling means at the episode ends are 1000 (one episode), 1000, 500, 0, 500,
    # 1000, 500, 0. Learned at step 200; below 500 from 400 to 500 (100 steps), and from 800 to
    # the run's last step 1000 (200 steps, never recovered); a mean of exactly 500 is not below.
    steps = [100, 200, 300, 400, 500, 600, 700, 800]
    returns = [1000, 1000, 0, 0, 1000, 1000, 0, 0]
    c = stability.collapse(steps, returns, last_step=1000, high=900, low=500, window=2)
    assert c == {"learned_at": 200, "lowest_after": 0.0, "longest_below": 200}
    # Before the window has filled, one high episode is not yet "learned".
    c = stability.collapse([100, 200, 300], [1000, 0, 1000], last_step=300, high=900, low=500, window=2)
    assert c["learned_at"] is None


def test_a_run_that_never_dips_holds():
    c = stability.collapse([10, 20, 30, 40], [950, 950, 600, 950], last_step=50, high=900, low=500, window=1)
    assert c == {"learned_at": 10, "lowest_after": 600.0, "longest_below": 0}


def test_recorded_rows_stand_in_for_runs_no_longer_on_disk(tmp_path, capsys):
    """--record keeps a finished run's figures; with its directory gone the table reads them back."""
    import json

    from torch.utils.tensorboard import SummaryWriter

    run = tmp_path / "runs" / "InvertedPendulum-v5__td3_vanilla_fig8__3__1700000000"
    writer = SummaryWriter(str(run))
    for step, r in zip(range(100, 900, 100), [1000, 1000, 0, 0, 1000, 1000, 0, 0]):  # the series above
        writer.add_scalar("charts/episodic_return", r, step)
    writer.close()
    config = {"algo": "td3", "env_id": "InvertedPendulum-v5", "exp_name": "td3_vanilla_fig8", "seed": 3}
    (run / "config.json").write_text(json.dumps(config | {"total_timesteps": 1000}))
    (run / "done.json").write_text(json.dumps({"global_step": 1000, "wall_time_s": 12.5}))
    csv = tmp_path / "recorded.csv"
    args = stability.Args(str(tmp_path / "runs" / "*td3_vanilla*"), window=2, long=150, recorded=str(csv))
    assert stability.main(dataclasses.replace(args, record=True)) == 1  # 200 steps below 500: fails
    on_disk = capsys.readouterr().out.splitlines()[-1]
    assert on_disk == "| InvertedPendulum-v5__td3_vanilla_fig8__3 | 1000 | 200 | 0 | 200 | NO | 500 | 0 |"
    row = stability.read_recorded(str(csv))[0]
    assert (row["learned_at"], row["half"], row["final"], row["train_s"]) == (200, 500, 0, 12.5)
    shutil.rmtree(run)
    assert stability.main(args) == 1
    assert capsys.readouterr().out.splitlines()[-1] == on_disk.replace("__3 |", "__3 (recorded) |")
    other = dataclasses.replace(args, pattern=str(tmp_path / "runs" / "*sac_vanilla*"))
    assert stability.main(other) == 0 and len(capsys.readouterr().out.splitlines()) == 2  # no row matches
