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


def test_memory_scores_pair_each_seed_with_its_full_state_run():
    last100 = {
        ("cleancrit/Hop-P-v5", "ppo_vanilla_baseline", 1): 800.0,  # (800 - 500) / (2000 - 500) = 0.20
        ("cleancrit/Hop-P-v5", "ppo_vanilla_baseline", 2): 900.0,  # (900 - 700) / (1700 - 700) = 0.20
        ("cleancrit/Hop-P-v5", "ppo_vanilla_baseline_nomem", 1): 500.0,
        ("cleancrit/Hop-P-v5", "ppo_vanilla_baseline_nomem", 2): 700.0,
        ("Hop-v5", baselines.FULL_STATE, 1): 2000.0,
        ("Hop-v5", baselines.FULL_STATE, 2): 1700.0,
        ("Hop-v5", baselines.FULL_STATE, 3): 2300.0,  # no masked runs of seed 3: no score
        ("cleancrit/Walk-V-v5", "ppo_vanilla_baseline", 1): 300.0,
        ("cleancrit/Walk-V-v5", "ppo_vanilla_baseline_nomem", 1): 400.0,  # no full-state run: no score
    }
    lines = baselines.memory_table({k: {"last100": v} for k, v in last100.items()})
    hop = next(line for line in lines if line.startswith("| cleancrit/Hop-P-v5 "))
    # spreads: recurrent 850 +- 71 starts at 779, above memoryless 600 +- 141's end at 741
    cells = [c.strip() for c in hop.split("|")[1:-1]]
    assert cells == [
        "cleancrit/Hop-P-v5",
        "850 +- 71 (n=2)",
        "600 +- 141 (n=2)",
        "2000 +- 300 (n=3)",
        "0.20 / 0.20",
        "yes",
    ]
    walk = [c.strip() for c in next(line for line in lines if line.startswith("| cleancrit/Walk-V-v5 ")).split("|")]
    assert walk[4:7] == ["-", "-", "-"]  # one seed each and no full-state run: no score, no spread
    assert not any(line.startswith("| Hop-v5") for line in lines)


def test_overlapping_spreads_are_not_a_memory_effect():
    last100 = {("cleancrit/Hop-P-v5", "ppo_vanilla_baseline", s): v for s, v in ((1, 800.0), (2, 1000.0))}
    last100 |= {("cleancrit/Hop-P-v5", "ppo_vanilla_baseline_nomem", s): v for s, v in ((1, 700.0), (2, 800.0))}
    hop = baselines.memory_table({k: {"last100": v} for k, v in last100.items()})[2]
    assert hop.split("|")[-2].strip() == "no"  # 900 - 141 = 759 is under 750 + 71 = 821


def test_no_memory_score_where_the_full_state_run_is_not_above_the_memoryless_one():
    last100 = {
        ("cleancrit/Hop-P-v5", "ppo_vanilla_baseline", 1): 900.0,  # (900 - 1000) / (950 - 1000) would read 2.0
        ("cleancrit/Hop-P-v5", "ppo_vanilla_baseline_nomem", 1): 1000.0,
        ("Hop-v5", baselines.FULL_STATE, 1): 950.0,
        ("cleancrit/Hop-P-v5", "ppo_vanilla_baseline", 2): 600.0,  # (600 - 500) / (1500 - 500) = 0.10
        ("cleancrit/Hop-P-v5", "ppo_vanilla_baseline_nomem", 2): 500.0,
        ("Hop-v5", baselines.FULL_STATE, 2): 1500.0,
    }
    hop = baselines.memory_table({k: {"last100": v} for k, v in last100.items()})[2]
    assert hop.split("|")[5].strip() == "n/a / 0.10"
