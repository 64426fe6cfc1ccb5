"""Multi-objective metrics of a set of vector returns (all objectives maximised)."""

from __future__ import annotations

import numpy as np


def non_dominated(points: np.ndarray) -> np.ndarray:
    """
    Boolean mask of the points that no other point Pareto-dominates (objectives maximised).

    Duplicates of a non-dominated point are all kept.

    :param points: shape ``(n_points, n_objectives)``
    :return: mask of shape ``(n_points,)``
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2:
        raise ValueError(f"points must have shape (n_points, n_objectives), got {points.shape}")
    mask = np.ones(len(points), dtype=bool)
    # Sorting by the first objective, descending, means only earlier points can dominate later ones.
    order = np.lexsort(tuple(-points[:, k] for k in reversed(range(points.shape[1]))))
    sorted_points = points[order]
    for rank in range(len(sorted_points)):
        if not mask[order[rank]]:
            continue
        later = sorted_points[rank + 1 :]
        dominated = np.all(later <= sorted_points[rank], axis=1) & np.any(later < sorted_points[rank], axis=1)
        mask[order[rank + 1 :][dominated]] = False
    return mask


def pareto_front(points: np.ndarray) -> np.ndarray:
    """The non-dominated points, sorted by the first objective (ascending)."""
    points = np.asarray(points, dtype=np.float64)
    front = points[non_dominated(points)]
    return front[np.lexsort(tuple(front[:, k] for k in reversed(range(front.shape[1]))))]


def _as_points(points: np.ndarray, name: str = "points") -> np.ndarray:
    """Validate a ``(n_points, n_objectives)`` array of finite values and return it as float64."""
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] == 0:
        raise ValueError(f"{name} must have shape (n_points, n_objectives), got {points.shape}")
    if not np.all(np.isfinite(points)):
        raise ValueError(f"{name} contain NaN or inf")
    return points


def hypervolume(points: np.ndarray, ref_point: np.ndarray | list[float]) -> float:
    """
    Hypervolume of a set of vector returns against a reference point (objectives maximised).

    Points that do not strictly dominate the reference point enclose nothing and contribute nothing.

    :param points: shape ``(n_points, n_objectives)``
    :param ref_point: the reference point, shape ``(n_objectives,)``; the origin for D4MORL-style objectives
    :return: the hypervolume (0 for an empty set)
    """
    import moocore

    points = _as_points(points)
    ref = np.asarray(ref_point, dtype=np.float64).reshape(-1)
    if ref.shape[0] != points.shape[1]:
        raise ValueError(f"ref_point has {ref.shape[0]} entries but points have {points.shape[1]} objectives")
    if not np.all(np.isfinite(ref)):
        raise ValueError("ref_point contains NaN or inf")
    inside = np.all(points > ref, axis=1)
    if not inside.any():
        return 0.0
    # moocore 0.3.2 negates a large input array in place when maximising, so it gets its own copy.
    return float(moocore.hypervolume(np.array(points[inside], copy=True), ref=ref.copy(), maximise=True))


def sparsity(points: np.ndarray) -> float:
    """
    Sparsity of the non-dominated points (lower is denser):
    ``sum_i sum_j (P_i(j) - P_i(j + 1))^2 / (|P| - 1)`` with ``P_i`` objective ``i`` of the front, sorted.

    :param points: shape ``(n_points, n_objectives)``; dominated points are dropped first
    :return: the sparsity; 0 when the front has fewer than 2 points
    """
    points = _as_points(points)
    front = points[non_dominated(points)]
    if len(front) < 2:
        return 0.0
    gaps = np.diff(np.sort(front, axis=0), axis=0)
    return float(np.sum(gaps**2) / (len(front) - 1))


def expected_utility(preferences: np.ndarray, returns: np.ndarray) -> float:
    """
    Expected utility: the mean over preferences of ``w . R(w)``.

    :param preferences: shape ``(n_preferences, n_objectives)``
    :param returns: the (mean) vector return reached at each preference, same shape
    :return: the expected utility
    """
    preferences = _as_points(preferences, "preferences")
    returns = _as_points(returns, "returns")
    if preferences.shape != returns.shape:
        raise ValueError(f"preferences {preferences.shape} and returns {returns.shape} must have the same shape")
    return float(np.mean(np.sum(preferences * returns, axis=1)))


def _best_utilities(preferences: np.ndarray, points: np.ndarray, name: str) -> np.ndarray:
    """``max_v w . v`` over the points ``v``, for each preference ``w``; shape ``(n_preferences,)``."""
    preferences = _as_points(preferences, "preferences")
    points = _as_points(points, name)
    if points.shape[1] != preferences.shape[1] or len(points) == 0:
        raise ValueError(
            f"{name} must have shape (n_points >= 1, {preferences.shape[1]}) to match the preferences, "
            f"got {points.shape}"
        )
    return (preferences @ points.T).max(axis=1)


def expected_utility_max(preferences: np.ndarray, points: np.ndarray) -> float:
    """
    The expected utility metric EUM (Zintgraf et al. 2015; morl-baselines' ``expected_utility``): the mean over
    preferences of the best ``w . v`` among the points, ``mean_w max_v w . v``. Unlike :func:`expected_utility`
    (the paper's EU, ``w . R(w)`` of the return reached *at* ``w``), any point may serve any preference.

    :param preferences: shape ``(n_preferences, n_objectives)``
    :param points: the front's vector returns, shape ``(n_points, n_objectives)`` (dominated points change
        nothing for non-negative preferences)
    :return: the EUM
    """
    return float(np.mean(_best_utilities(preferences, points, "points")))


def maximum_utility_loss(preferences: np.ndarray, points: np.ndarray, reference_points: np.ndarray) -> float:
    """
    Maximum utility loss against a reference front (morl-baselines' ``maximum_utility_loss``):
    ``max_w (max_{r in reference} w . r - max_{v in points} w . v)``. Negative when the points beat the
    reference at every preference.

    :param preferences: shape ``(n_preferences, n_objectives)``
    :param points: the front's vector returns, shape ``(n_points, n_objectives)``
    :param reference_points: the reference front (a known or best-known front), shape ``(n_reference, n_objectives)``
    :return: the largest loss over the preferences
    """
    reference = _best_utilities(preferences, reference_points, "reference_points")
    return float(np.max(reference - _best_utilities(preferences, points, "points")))
