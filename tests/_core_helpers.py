"""A one-step trade-off task with a known answer, and small network sizes that keep the core tests fast."""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_prmorl.data import MODataset


def tradeoff_rewards(actions: np.ndarray) -> np.ndarray:
    """Rewards ``[-(a - 1)^2, -(a + 1)^2]`` of a 1-D action: preference w is best served by ``a = w1 - w2``."""
    a = np.asarray(actions, dtype=np.float64).reshape(-1)
    return np.stack((-((a - 1.0) ** 2), -((a + 1.0) ** 2)), axis=1)


def tradeoff_dataset(n_trajectories: int = 1500, noise: float = 0.4, seed: int = 0) -> MODataset:
    """
    One-step trajectories from behaviour policies of mixed preferences ``w_b``: ``a = clip(w_b1 - w_b2 + noise)``.
    """
    rng = np.random.default_rng(seed)
    preferences = rng.dirichlet(np.ones(2), size=n_trajectories)
    actions = np.clip(preferences[:, 0] - preferences[:, 1] + noise * rng.normal(size=n_trajectories), -1, 1)
    observations = rng.normal(size=(n_trajectories, 2))
    return MODataset(
        observations=observations,
        actions=actions[:, None],
        rewards=tradeoff_rewards(actions),
        next_observations=rng.normal(size=(n_trajectories, 2)),
        terminals=np.ones(n_trajectories, dtype=bool),
        timeouts=np.zeros(n_trajectories, dtype=bool),
        trajectory_lengths=np.ones(n_trajectories, dtype=np.int64),
        behaviour_preferences=preferences,
        metadata={"source": "tradeoff_dataset"},
    )


def small_policy_kwargs(policy: str) -> dict[str, Any]:
    """Networks a few times smaller than the paper's, so that a test learns in seconds."""
    actor = {"MSEPolicy": {"net_arch": (64, 64)}, "CVAEPolicy": {"net_arch": (64, 64)}}
    kwargs: dict[str, Any] = {"critic_arch": (64, 64)}
    if policy in actor:
        kwargs["actor_kwargs"] = actor[policy]
    else:
        kwargs["actor_kwargs"] = {"hidden_dim": 64, "n_steps": 5}
    return kwargs
