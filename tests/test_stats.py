"""cleancrit.stats against brute force and textbook tables."""

import itertools
import math

import numpy as np
import pytest
import scipy.stats

from cleancrit import stats


def test_t_interval_matches_the_t_table():
    mean, half = stats.t_interval([1.0, 2.0, 3.0, float("nan")])
    assert mean == 2.0
    assert half == pytest.approx(4.303 / math.sqrt(3), rel=1e-3)  # t(0.975, 2) = 4.303, s = 1
    assert math.isnan(stats.t_interval([5.0])[1])


def test_signed_rank_null_counts_every_sign_pattern():
    n = 7
    brute = np.zeros(n * (n + 1) // 2 + 1)
    for signs in itertools.product((0, 1), repeat=n):
        brute[sum(r for r, s in zip(range(1, n + 1), signs) if s)] += 1
    assert np.array_equal(stats.signed_rank_null(n), brute)


@pytest.mark.parametrize("n, table", [(5, None), (6, 0), (8, 3), (10, 8), (15, 25), (20, 52)])
def test_signed_rank_critical_values_match_the_published_table(n, table):
    assert stats.signed_rank_critical_value(n) == table  # two-sided, alpha = 0.05


def test_paired_comparison_by_hand():
    baseline = np.array([50.0, 49.0, 51.0, 48.0, 52.0, 50.5, 47.0, 53.0, 49.5, 51.5, np.nan])
    diffs = np.array([-3.0, -1.0, -4.5, 2.0, -2.5, -0.5, -6.0, 1.5, -3.5, -2.2, 0.0])
    result = stats.paired_comparison(baseline, baseline + diffs)
    d = diffs[:10]  # the last pair has a missing value
    walsh = sorted((d[i] + d[j]) / 2 for i in range(10) for j in range(i, 10))
    assert (result["n"], result["below"], result["above"]) == (10, 8, 2)
    assert result["median_diff"] == pytest.approx(np.median(walsh))
    assert (result["low"], result["high"]) == (pytest.approx(walsh[8]), pytest.approx(walsh[46]))  # 9th, 47th
    ranks = np.argsort(np.argsort(np.abs(d))) + 1
    t_plus = ranks[d > 0].sum()
    patterns = [sum(r for r, s in zip(range(1, 11), signs) if s) for signs in itertools.product((0, 1), repeat=10)]
    exact = 2 * min(np.mean(np.array(patterns) <= t_plus), np.mean(np.array(patterns) >= t_plus))
    assert result["p"] == pytest.approx(exact)


def test_paired_comparison_with_too_few_pairs_has_no_interval():
    result = stats.paired_comparison([1.0, 2.0, 3.0], [2.0, 2.5, 4.0])
    assert (
        result["low"] is None and result["high"] is None and result["median_diff"] == pytest.approx(0.875)
    )  # Walsh .5 .75 .75 1 1 1


def test_steps_to_score_waits_for_a_full_window():
    returns = [100.0, 0.0, 0.0, 60.0, 60.0, 70.0]
    # the first return alone is 100 >= 50, but a mean of 3 exists only from the third episode
    assert stats.steps_to_score(range(6), returns, 50.0, window=3) == 5  # (60 + 60 + 70) / 3
    assert stats.steps_to_score(range(6), returns, 40.0, window=3) == 4  # (0 + 60 + 60) / 3
    assert stats.steps_to_score(range(6), returns, 100.0, window=3) is None
    assert stats.steps_to_score(range(2), [10.0, 30.0], 20.0, window=5) == 1  # fewer episodes: all of them


def test_steps_to_score_against_a_loop():
    rng = np.random.default_rng(0)
    for _ in range(50):
        returns = rng.normal(size=int(rng.integers(1, 40))).cumsum()
        threshold, window = float(rng.normal(2.0)), int(rng.integers(1, 10))
        expected = next(
            (
                i
                for i in range(len(returns))
                if i + 1 >= min(window, len(returns)) and returns[max(0, i + 1 - window) : i + 1].mean() >= threshold
            ),
            None,
        )
        assert stats.steps_to_score(range(len(returns)), returns, threshold, window) == expected


def test_probability_of_improvement_by_hand():
    # task A: variant (3, 5) against baseline (4, 4): pairs 3<4, 3<4, 5>4, 5>4 -> 0.5
    # task B: variant (2,) against baseline (1, 2, 9): 2>1, tie (0.5), 2<9 -> 1.5 / 3 = 0.5
    # task C: variant (7, 8) against baseline (1,): all higher -> 1.0
    result = stats.probability_of_improvement([[3, 5], [2], [7, 8]], [[4, 4], [1, 2, 9], [1]], reps=500)
    assert result["estimate"] == pytest.approx((0.5 + 0.5 + 1.0) / 3)
    assert result["low"] <= result["estimate"] <= result["high"]
    one_sided = stats.probability_of_improvement([[10, 11]], [[1, 2, 3]], reps=200)
    assert one_sided == {"estimate": 1.0, "low": 1.0, "high": 1.0}  # no resample can change the order
    with pytest.raises(ValueError):
        stats.probability_of_improvement([[1.0]], [[1.0], [2.0]])


@pytest.mark.parametrize(
    "a, b", [([60.0, 80.0, 75.0, 90.0, 71.0], [45.0, 60.0, 52.0, 58.0, 49.0]), ([50.0, 60.0], [1.0, 2.0, 9.0])]
)
def test_welch_half_width_matches_scipys_welch_test(a, b):
    # the oracle: scipy's Welch t-test (equal_var=False) and its interval for mean(a) - mean(b)
    low, high = scipy.stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    half = stats.welch_half_width(np.std(a, ddof=1), len(a), np.std(b, ddof=1), len(b))
    assert (np.mean(a) - np.mean(b) - half, np.mean(a) - np.mean(b) + half) == (pytest.approx(low), pytest.approx(high))


def test_welch_half_width_needs_two_values_a_side():
    assert np.isnan(stats.welch_half_width(1.0, 1, 2.0, 5)) and np.isnan(stats.welch_half_width(None, 3, 2.0, 5))
    assert stats.welch_half_width(0.0, 3, 0.0, 4) == 0.0
