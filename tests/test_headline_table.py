"""benchmarks/tables/headline.py's Table 1 statistic and aggregate, against values worked by hand."""

import importlib.util
import pathlib
import sys

import numpy as np

TABLES = pathlib.Path(__file__).parents[1] / "benchmarks" / "tables"
sys.path.insert(0, str(TABLES))
spec = importlib.util.spec_from_file_location("headline", TABLES / "headline.py")
headline = importlib.util.module_from_spec(spec)
spec.loader.exec_module(headline)


def row(last100, curve, final20=None):
    curve = np.array(curve, dtype=float)
    nan = float("nan")
    return {
        "last100": last100,
        "final20": curve[-1] if final20 is None else final20,
        "half20": curve[len(curve) // 2],
        "curve": curve,
        "curve_s": 10.0 * np.arange(1, len(curve) + 1),  # 10 s per 10k-step point
        **{k: nan for k in headline.END_TAGS},
    }


def test_threshold_is_the_lower_converged_score_and_steps_count_from_the_curve():
    rows = {
        ("A-v0", "vanilla", 1): row(90.0, [10, 50, 80, 100]),
        ("A-v0", "vanilla", 2): row(70.0, [10, 20, 40, 60]),  # vanilla's final mean 80
        ("A-v0", "crit", 1): row(120.0, [50, 90, 110, 120]),  # crit's 120: threshold 80
        ("A-v0", "crit", 2): row(30.0, [10, 10, 20, 120]),
    }
    lines = headline.table(rows, "vanilla")
    crit = next(line for line in lines if "| crit |" in line).split("|")
    # threshold 80; crit's seed 1 first at or above it at the 2nd point (20k steps, 20 s), seed 2 at
    # the 4th; vanilla's seed 1 at the 3rd, its seed 2 never (it ends at 60)
    assert crit[6].strip() == "80" and crit[7].strip() == "2 of 2 / 1 of 2"
    assert crit[8].strip() == "30000 +- 14142" and crit[9].strip() == "30000"
    assert crit[10].strip() == "30 +- 14" and crit[11].strip() == "30"


def test_probability_of_improvement_counts_pairs_and_halves_ties(monkeypatch):
    monkeypatch.setattr(headline, "random_return", lambda env, episodes: 0.0)
    rows = {
        ("A-v0", "vanilla", 1): row(10.0, [1]),
        ("A-v0", "vanilla", 2): row(30.0, [1]),
        ("A-v0", "crit", 1): row(20.0, [1]),  # beats 10, not 30: 1 of 2 pairs
        ("A-v0", "crit", 2): row(30.0, [1]),  # beats 10, ties 30: 1.5 of 2
        ("B-v0", "vanilla", 1): row(5.0, [1]),
        ("B-v0", "crit", 1): row(1.0, [1]),  # loses: 0
        ("Masked-v0", "vanilla", 1): row(2.0, [1]),  # no reference: in P, not in the IQM
        ("Masked-v0", "crit", 1): row(3.0, [1]),  # wins: 1
    }
    lines = headline.aggregate(rows, "vanilla", {"A-v0": 100.0, "B-v0": 10.0}, episodes=1, reps=200)
    crit = next(line for line in lines if line.startswith("| crit |")).split("|")
    # task A: (1 + 1.5) / 4 = 0.625; task B: 0; Masked: 1; mean over the three tasks 0.5417
    assert crit[5].strip().startswith("0.54 [") and crit[6].strip() == "3"
    # normalised: A 0.2, 0.3; B 0.1 -> the IQM of (0.1, 0.2, 0.3) trims nothing of three: 0.2
    assert crit[4].strip().startswith("0.20 [") and crit[2].strip() == "2" and crit[3].strip() == "3"


def test_each_task_takes_the_first_vanilla_group_it_has():
    rows = {
        ("Full-v0", "ppo_vanilla_baseline_rtanh", 1): row(1.0, [1]),
        ("Full-v0", "ppo_vanilla_baseline", 1): row(2.0, [1]),  # an older vanilla: left out here
        ("Full-v0", "ppo_lyapunov_headline", 1): row(3.0, [1]),
        ("Masked-v0", "ppo_vanilla_baseline", 1): row(4.0, [1]),
        ("Car-v0", "ppo_vanilla_headline", 1): row(5.0, [1]),
    }
    out = headline.label_vanilla(rows, ("ppo_vanilla_baseline_rtanh", "ppo_vanilla_baseline", "ppo_vanilla_headline"))
    assert {k: r["last100"] for k, r in out.items()} == {
        ("Full-v0", "vanilla", 1): 1.0,
        ("Full-v0", "ppo_lyapunov_headline", 1): 3.0,
        ("Masked-v0", "vanilla", 1): 4.0,
        ("Car-v0", "vanilla", 1): 5.0,
    }
