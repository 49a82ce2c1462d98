"""benchmarks/summarize.py's readers of logged scalars, against hand-worked series."""

import importlib.util
import pathlib
from types import SimpleNamespace

spec = importlib.util.spec_from_file_location(
    "summarize", pathlib.Path(__file__).parents[1] / "benchmarks" / "summarize.py")
summarize = importlib.util.module_from_spec(spec)
spec.loader.exec_module(summarize)


def series(pairs):
    return [SimpleNamespace(step=s, value=v) for s, v in pairs]


def test_latest_and_mean_at_use_only_steps_up_to_the_query():
    ev = series([(5000, 10.0), (10000, 500.0), (15000, 1000.0)])
    assert summarize.latest(ev, 12000).value == 500.0
    assert summarize.latest(ev, 15000).value == 1000.0
    assert summarize.latest(ev, 4999) is None
    rets = series([(100, 1.0), (200, 2.0), (300, 3.0), (400, 10.0)])
    assert summarize.mean_at(rets, 350, window=2) == 2.5  # episodes at 200 and 300
    assert summarize.mean_at(rets, 400, window=20) == 4.0  # fewer than the window: all of them
    assert summarize.mean_at(rets, 50, window=2) is None


def test_steps_to_is_the_first_full_window_at_the_threshold():
    rets = series([(100, 0.0), (200, 10.0), (300, 10.0), (400, 10.0)])
    assert summarize.steps_to(rets, 10.0, window=2) == 300  # (10 + 10) / 2 first at step 300
    assert summarize.steps_to(rets, 11.0, window=2) is None
