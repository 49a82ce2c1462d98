"""benchmarks/tables/baselines.py's normalised aggregate, against scores worked by hand."""

import importlib.util
import math
import pathlib

spec = importlib.util.spec_from_file_location(
    "baselines", pathlib.Path(__file__).parents[1] / "benchmarks" / "tables" / "baselines.py"
)
baselines = importlib.util.module_from_spec(spec)
spec.loader.exec_module(baselines)


def test_scores_are_normalised_by_random_and_the_reference(monkeypatch):
    monkeypatch.setattr(baselines, "random_return", lambda env, episodes: {"A-v0": 0.0, "B-v0": 10.0}[env])
    last100 = {
        ("A-v0", "ppo_mlp_reference", 1): 100.0,
        ("A-v0", "ppo_mlp_reference", 2): 300.0,  # reference 200: recurrent 100 -> 0.5, 200 -> 1.0
        ("A-v0", "ppo_vanilla_baseline", 1): 100.0,
        ("A-v0", "ppo_vanilla_baseline", 2): 200.0,
        ("B-v0", "ppo_mlp_reference", 1): 110.0,  # random 10, reference 110: 10 -> 0.0, 60 -> 0.5
        ("B-v0", "ppo_vanilla_baseline", 1): 10.0,
        ("B-v0", "ppo_vanilla_baseline", 2): 60.0,
        ("B-v0", "ppo_vanilla_baseline", 3): math.nan,  # an unfinished seed counts nowhere
    }
    lines = baselines.aggregate({k: {"last100": v} for k, v in last100.items()}, episodes=1, reps=200)
    assert "| A-v0 | 0 | 200 | ppo_vanilla_baseline | 0.50 / 1.00 |" in lines
    assert "| B-v0 | 10 | 110 | ppo_vanilla_baseline | 0.00 / 0.50 / nan |" in lines
    # the IQM of (0.0, 0.5, 0.5, 1.0) is the mean of the middle two: 0.5
    row = next(line for line in lines if line.startswith("| ppo_vanilla_baseline | 2 | 4 |"))
    assert row.split("|")[4].strip().startswith("0.50 [")


def test_only_full_state_tasks_get_cleanrls_anchor():
    assert baselines.cleanrl_anchor("Walker2d-v5") == (2288, 572)
    assert baselines.cleanrl_anchor("cleancrit/Walker2d-P-v5") is None
    assert baselines.cleanrl_anchor("Ant-v5") is None  # published at 8M steps only
