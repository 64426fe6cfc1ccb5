"""Interval estimates over tasks and runs: the IQM and the probability of improvement match hand computations, and
the bootstrap resamples each task's runs apart from the others'."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_prmorl.intervals import Interval, aggregate_interval, interquartile_mean, probability_of_improvement


def test_the_iqm_is_the_mean_of_the_middle_half() -> None:
    # 8 runs, sorted -50, 1, 2, 3, 4, 5, 6, 100: 2 dropped at each end leaves 2, 3, 4, 5; 9 runs drop 2 as well.
    assert interquartile_mean(np.array([100.0, 1.0, 3.0, 4.0, 5.0, 6.0, 2.0, -50.0])) == pytest.approx(3.5)
    assert interquartile_mean(np.array([100.0, 1.0, 3.0, 4.0, 5.0, 6.0, 2.0, -50.0, 7.0])) == pytest.approx(4.0)


def test_the_pooled_iqm_of_several_tasks_trims_across_all_their_runs() -> None:
    # 4 tasks x 3 runs = 12 scores 1..12: 3 dropped at each end, the mean of 4..9.
    tasks = [[1.0, 5.0, 9.0], [2.0, 6.0, 10.0], [3.0, 7.0, 11.0], [4.0, 8.0, 12.0]]
    assert aggregate_interval(tasks).value == pytest.approx(6.5)
    assert aggregate_interval(tasks, np.mean).value == pytest.approx(6.5)


def test_the_probability_of_improvement_counts_pairs_and_half_the_ties() -> None:
    # Task 1: of the 9 pairs, x wins 1 + 1 + 3 and ties 2: (5 + 1) / 9. Task 2: x always loses: 0.
    x = [[1.0, 2.0, 3.0], [0.0, 0.0]]
    y = [[2.0, 2.0, 0.0], [1.0, 1.0]]
    result = probability_of_improvement(x, y)
    assert result.value == pytest.approx((6 / 9 + 0.0) / 2)
    assert result.low <= result.value <= result.high


def test_equal_runs_tie_and_a_method_always_ahead_has_a_degenerate_interval_at_one() -> None:
    runs = [[1.0, 2.0, 3.0], [10.0, 20.0, 30.0]]
    assert probability_of_improvement(runs, runs).value == pytest.approx(0.5)
    ahead = probability_of_improvement([[5.0, 6.0], [50.0, 60.0]], [[1.0, 2.0], [10.0, 20.0]])
    assert (ahead.value, ahead.low, ahead.high) == (1.0, 1.0, 1.0)


def test_each_task_is_resampled_apart_so_tasks_of_different_scale_never_mix() -> None:
    # Each task's runs are equal: any resample within tasks keeps the pooled mean at 50 exactly. Pooling the runs
    # before resampling would draw mixes of 0s and 100s, and the interval would widen to tens.
    result = aggregate_interval([[0.0, 0.0, 0.0], [100.0, 100.0, 100.0]], np.mean)
    assert (result.value, result.low, result.high) == (50.0, 50.0, 50.0)


def test_the_interval_holds_the_estimate_and_narrows_with_more_runs() -> None:
    rng = np.random.default_rng(0)
    few = aggregate_interval([rng.normal(1.0, 0.1, 3) for _ in range(2)], np.mean)
    many = aggregate_interval([rng.normal(1.0, 0.1, 30) for _ in range(2)], np.mean)
    assert few.low <= few.value <= few.high and many.low <= many.value <= many.high
    assert many.high - many.low < few.high - few.low


def test_the_same_seed_gives_the_same_interval() -> None:
    tasks = [[0.9, 1.0, 1.2], [0.5, 0.7, 0.6]]
    assert aggregate_interval(tasks, seed=3) == aggregate_interval(tasks, seed=3)


def test_format_gives_the_estimate_and_its_interval() -> None:
    assert Interval(0.98765, 0.9, 1.0123).format() == "0.988 [0.900, 1.012]"
    assert Interval(0.5, 0.25, 1.0).format(2) == "0.50 [0.25, 1.00]"


@pytest.mark.parametrize(
    ("scores", "message"),
    [([], "holds no task"), ([[1.0, 2.0], [3.0]], "task 1 needs a 1-d array of at least 2 runs"),
     ([[1.0, float("nan")]], "task 0 holds a non-finite score")],
)  # fmt: skip
def test_bad_scores_are_refused_with_the_task_named(scores: list, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        aggregate_interval(scores)


def test_improvement_needs_the_same_tasks_on_both_sides() -> None:
    with pytest.raises(ValueError, match="scores_x has 2 tasks, scores_y 1"):
        probability_of_improvement([[1.0, 2.0], [1.0, 2.0]], [[1.0, 2.0]])
    with pytest.raises(ValueError, match="confidence must lie in"):
        aggregate_interval([[1.0, 2.0]], confidence=95)
