"""
Interval estimates of scores over several tasks and a few runs each, the way rliable reports them.

Paper: Agarwal, R., et al. "Deep Reinforcement Learning at the Edge of the Statistical Precipice", NeurIPS 2021.
A task's runs are resampled with replacement apart from every other task's (the stratified bootstrap), so an
interval reflects the spread between seeds, never a mix-up of tasks of different scale. The resampling is
``scipy.stats.bootstrap``'s, which resamples each of several samples independently (the ``report`` extra).
rliable itself is not used: its pinned ``arch < 8`` fails to import beside pandas 3.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Interval:
    """
    A point estimate with its two-sided bootstrap confidence interval.

    :param value: the statistic on the runs as they are
    :param low: the interval's lower end
    :param high: the interval's upper end
    """

    value: float
    low: float
    high: float

    def format(self, decimals: int = 3) -> str:
        """``value [low, high]``, each with ``decimals`` decimals."""
        return f"{self.value:.{decimals}f} [{self.low:.{decimals}f}, {self.high:.{decimals}f}]"


def _runs_per_task(scores: Sequence[Sequence[float]], name: str = "scores") -> list[np.ndarray]:
    tasks = [np.asarray(task, dtype=np.float64) for task in scores]
    if not tasks:
        raise ValueError(f"{name} holds no task")
    for index, task in enumerate(tasks):
        if task.ndim != 1 or len(task) < 2:
            raise ValueError(f"{name}: task {index} needs a 1-d array of at least 2 runs, got shape {task.shape}")
        if not np.all(np.isfinite(task)):
            raise ValueError(f"{name}: task {index} holds a non-finite score: {task.tolist()}")
    return tasks


def interquartile_mean(scores: np.ndarray, axis: int = -1) -> np.ndarray:
    """
    The interquartile mean of the scores along ``axis``: the mean after dropping ``floor(n / 4)`` of the ``n``
    scores at each end (scipy's ``trim_mean``, as rliable's ``aggregate_iqm`` takes it).
    """
    from scipy.stats import trim_mean

    return trim_mean(scores, 0.25, axis=axis)


def aggregate_interval(
    scores: Sequence[Sequence[float]],
    statistic: Callable[..., np.ndarray] = interquartile_mean,
    confidence: float = 0.95,
    n_resamples: int = 2000,
    seed: int = 0,
) -> Interval:
    """
    A statistic of all runs of all tasks pooled (the IQM by default), with its stratified bootstrap interval.

    :param scores: per task, that task's runs (at least 2 each; tasks may have different numbers of runs)
    :param statistic: maps pooled scores to one value along ``axis`` (vectorised, as ``np.mean`` is)
    :param confidence: the interval's coverage
    :param n_resamples: bootstrap resamples
    :param seed: seed of the resampling
    :return: the statistic and its percentile interval
    """
    tasks = _runs_per_task(scores)

    def pooled(*resampled: np.ndarray, axis: int = -1) -> np.ndarray:
        return statistic(np.concatenate(resampled, axis=axis), axis=axis)

    return _bootstrap(tasks, pooled, confidence, n_resamples, seed)


def probability_of_improvement(
    scores_x: Sequence[Sequence[float]],
    scores_y: Sequence[Sequence[float]],
    confidence: float = 0.95,
    n_resamples: int = 2000,
    seed: int = 0,
) -> Interval:
    """
    The probability that a run of X scores above a run of Y on the same task, averaged over the tasks (ties count
    one half: the Mann-Whitney U statistic over the number of pairs), with its stratified bootstrap interval in
    which X's and Y's runs are resampled apart.

    :param scores_x: per task, X's runs
    :param scores_y: per task, Y's runs, the tasks in the same order
    :param confidence: the interval's coverage
    :param n_resamples: bootstrap resamples
    :param seed: seed of the resampling
    :return: ``P(X > Y)`` and its percentile interval (0.5: neither is ahead)
    """
    tasks_x, tasks_y = _runs_per_task(scores_x, "scores_x"), _runs_per_task(scores_y, "scores_y")
    if len(tasks_x) != len(tasks_y):
        raise ValueError(f"scores_x has {len(tasks_x)} tasks, scores_y {len(tasks_y)}: they must be the same tasks")
    n_tasks = len(tasks_x)

    def improvement(*resampled: np.ndarray, axis: int = -1) -> np.ndarray:
        per_task = []
        for x, y in zip(resampled[:n_tasks], resampled[n_tasks:], strict=True):
            x, y = np.moveaxis(x, axis, -1)[..., :, None], np.moveaxis(y, axis, -1)[..., None, :]
            per_task.append(((x > y) + 0.5 * (x == y)).mean(axis=(-2, -1)))
        return np.mean(per_task, axis=0)

    return _bootstrap([*tasks_x, *tasks_y], improvement, confidence, n_resamples, seed)


def _bootstrap(
    samples: list[np.ndarray], statistic: Callable[..., np.ndarray], confidence: float, n_resamples: int, seed: int
) -> Interval:
    try:
        from scipy.stats import bootstrap
    except ImportError as error:
        raise ImportError("interval estimates need scipy: pip install 'sb3-prmorl[report]'") from error
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    value = float(statistic(*samples, axis=-1))
    # Percentile intervals, as rliable's; BCa's jackknife is undefined with the 2 to 5 runs a task has here.
    result = bootstrap(
        samples,
        statistic,
        n_resamples=n_resamples,
        confidence_level=confidence,
        method="percentile",
        vectorized=True,
        paired=False,
        rng=np.random.default_rng(seed),
    )
    interval = result.confidence_interval
    return Interval(value, float(interval.low), float(interval.high))
