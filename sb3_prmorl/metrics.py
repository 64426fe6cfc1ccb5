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
