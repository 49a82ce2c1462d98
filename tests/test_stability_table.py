"""benchmarks/tables/stability.py's collapse check, against a series worked by hand."""

import importlib.util
import pathlib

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
