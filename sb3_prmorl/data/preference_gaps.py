"""
Datasets with preference gaps: drop the trajectories whose behaviour preference lies in chosen bands.

A dataset that covers the whole preference simplex with good behaviour lets imitation of the nearest preference's
data do nearly as well as any offline RL method. Removing bands of behaviour preferences (MODULI's "preference
generalisation" test) asks a method to serve preferences that no trajectory was collected for. The bands are on
one objective's weight (``w_1`` by default) of each trajectory's behaviour preference, and the filtered dataset
records them in ``metadata["preference_gaps"]``, so that an evaluation can tell the preferences inside the gaps
from those outside.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sb3_prmorl.data.dataset import DatasetError, MODataset

#: Named gap variants, as quantile bands of the data's own behaviour preferences (so that they suit any dataset):
#: ``"narrow"`` keeps only the central 30% of the trajectories; ``"gapped"`` removes two interior bands of 15%
#: each.
PREFERENCE_GAP_VARIANTS: dict[str, tuple[str, tuple[tuple[float, float], ...]]] = {
    "narrow": ("keep", ((0.35, 0.65),)),
    "gapped": ("drop", ((0.2, 0.35), (0.6, 0.75))),
}

#: Where a trajectory's behaviour preference comes from: the stored one (``behaviour_preferences``) or the estimate
#: ``R(tau) / ||R(tau)||_1`` that PRMORL trains with when none is stored.
PREFERENCE_SOURCES = ("estimated", "stored")


def trajectory_preferences(dataset: MODataset, source: str = "estimated") -> np.ndarray:
    """
    Each trajectory's behaviour preference.

    :param dataset: the dataset
    :param source: ``"estimated"`` or ``"stored"`` (see :data:`PREFERENCE_SOURCES`)
    :return: shape ``(n_trajectories, n_objectives)``
    :raises ValueError: for an unknown source, or ``"stored"`` on a dataset that stores none
    """
    if source not in PREFERENCE_SOURCES:
        raise ValueError(f"source must be one of {PREFERENCE_SOURCES}, got {source!r}")
    if source == "estimated":
        return dataset.estimated_preferences()
    if dataset.behaviour_preferences is None:
        raise DatasetError(f"{dataset!r} stores no behaviour preferences: use source='estimated'")
    return np.asarray(dataset.behaviour_preferences, dtype=np.float64)


def filter_preference_bands(
    dataset: MODataset,
    bands: Sequence[tuple[float, float]],
    keep: bool = False,
    objective: int = 0,
    source: str = "estimated",
) -> MODataset:
    """
    Drop (or, with ``keep``, keep only) the trajectories whose behaviour preference's weight on ``objective`` lies in
    one of the closed bands ``[low, high]``.

    :param dataset: the dataset
    :param bands: ``(low, high)`` pairs within ``[0, 1]``
    :param keep: keep the trajectories in the bands instead of dropping them
    :param objective: the objective whose weight the bands are on
    :param source: where the behaviour preference comes from (see :data:`PREFERENCE_SOURCES`)
    :return: a new dataset; its ``metadata["preference_gaps"]`` lists every filter applied, this one last
    :raises ValueError: for a band outside ``[0, 1]`` or with ``low > high``, an objective out of range, or a filter
        that would leave no trajectory
    """
    bands = [(float(low), float(high)) for low, high in bands]
    if not bands:
        raise ValueError("bands is empty: give at least one (low, high) pair")
    for low, high in bands:
        if not 0.0 <= low <= high <= 1.0:
            raise ValueError(f"band ({low}, {high}) must satisfy 0 <= low <= high <= 1")
    if not 0 <= objective < dataset.n_objectives:
        raise ValueError(f"objective must lie in [0, {dataset.n_objectives}), got {objective}")
    weights = trajectory_preferences(dataset, source)[:, objective]
    inside = np.zeros(dataset.n_trajectories, dtype=bool)
    for low, high in bands:
        inside |= (weights >= low) & (weights <= high)
    kept = np.flatnonzero(inside if keep else ~inside)
    action = "keeping only" if keep else "dropping"
    if kept.size == 0:
        raise ValueError(
            f"{action} the bands {bands} of w_{objective + 1} ({source} preferences, which span "
            f"{weights.min():.3f} to {weights.max():.3f}) would leave none of the {dataset.n_trajectories} trajectories"
        )
    filtered = dataset.select_trajectories(kept)
    record = {
        "bands": [list(band) for band in bands],
        "keep": keep,
        "objective": objective,
        "source": source,
        "trajectories_kept": int(kept.size),
        "trajectories_before": dataset.n_trajectories,
    }
    filtered.metadata["preference_gaps"] = [*dataset.metadata.get("preference_gaps", []), record]
    return filtered


def preference_gap_variant(dataset: MODataset, name: str, objective: int = 0, source: str = "estimated") -> MODataset:
    """
    One of the named variants of :data:`PREFERENCE_GAP_VARIANTS`, its quantile bands turned into weight bands of
    this dataset's behaviour preferences.

    :param dataset: the full dataset
    :param name: ``"narrow"`` or ``"gapped"``
    :param objective: the objective whose weight the bands are on
    :param source: where the behaviour preference comes from (see :data:`PREFERENCE_SOURCES`)
    :return: the filtered dataset (:func:`filter_preference_bands`)
    :raises ValueError: for an unknown name
    """
    if name not in PREFERENCE_GAP_VARIANTS:
        raise ValueError(f"unknown preference-gap variant {name!r}; known: {list(PREFERENCE_GAP_VARIANTS)}")
    mode, quantile_bands = PREFERENCE_GAP_VARIANTS[name]
    weights = trajectory_preferences(dataset, source)[:, objective]
    bands = [tuple(np.quantile(weights, band)) for band in quantile_bands]
    filtered = filter_preference_bands(dataset, bands, keep=mode == "keep", objective=objective, source=source)
    filtered.metadata["preference_gaps"][-1]["variant"] = name
    return filtered


def in_preference_gaps(preferences: np.ndarray, metadata: dict) -> np.ndarray:
    """
    Which evaluation preferences lie where a dataset's :func:`filter_preference_bands` removed its behaviour data:
    inside a dropped band, or outside a kept one.

    :param preferences: shape ``(n, n_objectives)``
    :param metadata: the filtered dataset's ``metadata``
    :return: boolean mask, shape ``(n,)``; all ``False`` for a dataset without gaps
    """
    preferences = np.asarray(preferences, dtype=np.float64)
    gap = np.zeros(len(preferences), dtype=bool)
    for record in metadata.get("preference_gaps", []):
        weights = preferences[:, record["objective"]]
        inside = np.zeros(len(preferences), dtype=bool)
        for low, high in record["bands"]:
            inside |= (weights >= low) & (weights <= high)
        gap |= ~inside if record["keep"] else inside
    return gap
