"""A one-step trade-off task with a known answer, and small network sizes that keep the core tests fast."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces

from sb3_prmorl.data import MODataset

#: The one-step trade-off task of :func:`tradeoff_dataset` as a registered env, for evaluation by rollout.
TRADEOFF_ENV_ID = "ToyTradeoff-v0"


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


class TradeoffEnv(gym.Env):
    """One step: a normal 2-D observation, then the rewards of :func:`tradeoff_rewards` and termination."""

    def __init__(self) -> None:
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.reward_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        return self.np_random.normal(size=2).astype(np.float32), {}

    def step(self, action):
        rewards = tradeoff_rewards(np.clip(action, -1.0, 1.0))[0].astype(np.float32)
        return np.zeros(2, dtype=np.float32), rewards, True, False, {}


if TRADEOFF_ENV_ID not in gym.registry:
    gym.register(TRADEOFF_ENV_ID, entry_point=TradeoffEnv, max_episode_steps=1, disable_env_checker=True)


def small_model_file(path: Path, policy: str = "MSEPolicy") -> Path:
    """Save an untrained small PRMORL model on :func:`tradeoff_dataset` to ``path``."""
    from sb3_prmorl import PRMORL

    PRMORL(policy, dataset=tradeoff_dataset(50), seed=0, policy_kwargs=small_policy_kwargs(policy)).save(path)
    return path


def assert_same_predictions(model: Any, loaded: Any, observations: np.ndarray, preferences: np.ndarray) -> None:
    """Two models act alike, deterministically and stochastically (from the same torch seed)."""
    for deterministic in (True, False):
        th.manual_seed(5)
        expected, _ = model.predict(observations, preferences, deterministic=deterministic)
        th.manual_seed(5)
        actual, _ = loaded.predict(observations, preferences, deterministic=deterministic)
        np.testing.assert_array_equal(actual, expected)
