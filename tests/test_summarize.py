"""benchmarks/summarize.py's readers of logged scalars, against hand-worked series."""

import importlib.util
import pathlib
from types import SimpleNamespace

import numpy as np

spec = importlib.util.spec_from_file_location(
    "summarize", pathlib.Path(__file__).parents[1] / "benchmarks" / "summarize.py"
)
summarize = importlib.util.module_from_spec(spec)
spec.loader.exec_module(summarize)


def series(pairs):
    return [SimpleNamespace(step=s, value=v, wall_time=0.0) for s, v in pairs]


def test_at_reads_only_steps_up_to_the_query():
    """--at's eval (a window of 1) and rolling mean, through cleancrit.report.return_at."""
    ev = summarize.series(series([(5000, 10.0), (10000, 500.0), (15000, 1000.0)]))
    assert list(summarize.return_at(ev, [12000, 15000], 1)) == [500.0, 1000.0]
    assert np.isnan(summarize.return_at(ev, [4999], 1)[0])
    rets = summarize.series(series([(100, 1.0), (200, 2.0), (300, 3.0), (400, 10.0)]))
    assert summarize.return_at(rets, [350], 2)[0] == 2.5  # episodes at 200 and 300
    assert summarize.return_at(rets, [400], 20)[0] == 4.0  # fewer than the window: all of them
    assert np.isnan(summarize.return_at(rets, [50], 2)[0])


def test_steps_to_is_the_first_full_window_at_the_threshold():
    rets = series([(100, 0.0), (200, 10.0), (300, 10.0), (400, 10.0)])
    assert summarize.steps_to(rets, 10.0, window=2) == 300  # (10 + 10) / 2 first at step 300
    assert summarize.steps_to(rets, 11.0, window=2) is None
