"""Small, fast settings of the baselines on the one-step trade-off task."""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_prmorl.baselines import BCP, MOCQL, MORvS
from tests._core_helpers import tradeoff_dataset

#: Each baseline with networks of 64 x 64 and the settings under which it learns the toy task in seconds.
BASELINE_SETTINGS: dict[str, tuple[type, dict[str, Any]]] = {
    "BCP": (BCP, {"batch_size": 128, "policy_kwargs": {"actor_kwargs": {"net_arch": (64, 64)}}}),
    "MORvS": (MORvS, {"batch_size": 128, "policy_kwargs": {"actor_kwargs": {"net_arch": (64, 64)}}}),
    "MOCQL": (
        MOCQL,
        {
            "batch_size": 64,
            "learning_rate": 1e-3,
            "n_sampled_actions": 4,
            "ent_coef": "auto_0.1",
            "policy_kwargs": {"actor_kwargs": {"net_arch": (64, 64)}, "critic_arch": (64, 64)},
        },
    ),
}


def make_baseline(name: str, n_trajectories: int = 1500, **kwargs: Any):
    """A baseline on :func:`tradeoff_dataset` with the settings of :data:`BASELINE_SETTINGS`."""
    cls, settings = BASELINE_SETTINGS[name]
    return cls(dataset=tradeoff_dataset(n_trajectories), seed=0, **{**settings, **kwargs})


def preference_sweep(n: int = 11) -> tuple[np.ndarray, np.ndarray]:
    """``n`` preferences from ``[0, 1]`` to ``[1, 0]`` and as many random observations."""
    weights = np.linspace(0, 1, n)
    return np.random.default_rng(1).normal(size=(n, 2)), np.stack((weights, 1 - weights), axis=1)
