"""A baseline on the one-step trade-off task, with the settings under which it learns it in seconds."""

from __future__ import annotations

from typing import Any

from sb3_prmorl.toy import BASELINE_SETTINGS, tradeoff_dataset


def make_baseline(name: str, n_trajectories: int = 1500, **kwargs: Any):
    """A baseline on :func:`~sb3_prmorl.toy.tradeoff_dataset` with its :data:`~sb3_prmorl.toy.BASELINE_SETTINGS`."""
    cls, settings = BASELINE_SETTINGS[name]
    return cls(dataset=tradeoff_dataset(n_trajectories), seed=0, **{**settings, **kwargs})
