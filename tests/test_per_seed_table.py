"""benchmarks/tables/per_seed.py: peaks, evaluations, first -> last and the seed ranges, against
series worked by hand."""

import importlib.util
import math
import pathlib

from torch.utils.tensorboard import SummaryWriter

TABLES = pathlib.Path(__file__).parents[1] / "benchmarks" / "tables"
spec = importlib.util.spec_from_file_location("per_seed", TABLES / "per_seed.py")
per_seed = importlib.util.module_from_spec(spec)
spec.loader.exec_module(per_seed)


def write_run(root, seed, returns, evals, lyapunov):
    writer = SummaryWriter(str(root / f"InvertedPendulum-v5__td3_vanilla_fig8__{seed}__1700000000"))
    for step, r in zip(range(100, 100 * len(returns) + 1, 100), returns):
        writer.add_scalar("charts/episodic_return", r, step)
    for step, r in enumerate(evals):
        writer.add_scalar("charts/eval_return", r, 1000 * step)
    for step, x in enumerate(lyapunov):
        writer.add_scalar("crit/lyapunov_max", x, 1000 * step)
    writer.close()


def test_per_seed_figures_and_their_ranges(tmp_path, capsys):
    # Window 2, seed 1: rolling means 100, 200, 250, 300, so the peak mean (300) is not the best
    # episode (400). The first Lyapunov value is NaN and is skipped. No run logs rho. A run's last
    # step is its last logged one of any scalar (seed 1's evaluation at 2000).
    write_run(tmp_path, 1, [100, 300, 200, 400], [50, 700, 600], [math.nan, -0.5, 0.2])
    write_run(tmp_path, 2, [500, 500], [900], [-0.25, -0.125])
    args = per_seed.Args(str(tmp_path / "*fig8*"), window=2, tags=("crit/lyapunov_max", "crit/rho_I_plus_dtW"))
    assert per_seed.main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    name = "InvertedPendulum-v5__td3_vanilla_fig8"
    assert lines[0] == (
        "| run | steps | peak mean-2 | best episode | best eval | last eval | lyapunov_max | rho_I_plus_dtW |"
    )
    assert lines[2] == f"| {name}__1__1700000000 | 2000 | 300 | 400 | 700 | 600 | -0.5 -> 0.2 |  |"
    assert lines[3] == f"| {name}__2__1700000000 | 1000 | 500 | 500 | 900 | 900 | -0.25 -> -0.125 |  |"
    ranges = "1000..2000 | 300..500 | 400..500 | 700..900 | 600..900 | -0.5..-0.25 -> -0.125..0.2 |  |"
    assert lines[4] == f"| **{name}**, 2 seeds | {ranges}"
    assert per_seed.main(per_seed.Args(str(tmp_path / "*sac*"))) == 2
    assert "no run directory" in capsys.readouterr().out
