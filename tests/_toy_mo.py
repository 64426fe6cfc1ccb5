"""A tiny vector-reward env and fake PRMORL-like models whose returns depend on (w, w_bc) in a known way."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

TOY_ENV_ID = "ToyMO-v0"
TOY_HORIZON = 10


class ToyMOEnv(gym.Env):
    """
    ``n_objectives`` objectives, reward ``1 + a + noise`` per objective for an action ``a`` in ``[-1, 1]^n``; the
    observation holds a reset-time noise level drawn from the seed, so episodes differ only through their seeds.
    """

    def __init__(self, noise: float = 0.1, n_objectives: int = 2) -> None:
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_objectives,), dtype=np.float32)
        self.reward_space = spaces.Box(-np.inf, np.inf, shape=(n_objectives,), dtype=np.float32)
        self.noise = noise
        self._level = 0.0
        self._t = 0

    def _obs(self) -> np.ndarray:
        return np.array([self._level, self._t / TOY_HORIZON], dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._level = float(self.np_random.uniform(-1.0, 1.0))
        self._t = 0
        return self._obs(), {}

    def step(self, action):
        action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        reward = (1.0 + action + self.noise * self._level).astype(np.float32)
        self._t += 1
        return self._obs(), reward, False, self._t >= TOY_HORIZON, {}


if TOY_ENV_ID not in gym.registry:
    gym.register(TOY_ENV_ID, entry_point=ToyMOEnv, max_episode_steps=TOY_HORIZON, disable_env_checker=True)


class FakeModel:
    """The PRMORL protocol evaluation and adaptation rely on, with a linear policy ``a = (1 - w_bc)(2 w - 1)``."""

    def __init__(self, n_objectives: int = 2, bc_weight_min: float = 0.2, env_id: str | None = TOY_ENV_ID) -> None:
        self.n_objectives = n_objectives
        self.bc_weight_min = bc_weight_min
        self.env_id = env_id
        self.bc_weights = None
        self.calls: list[int] = []

    def action(self, preferences: np.ndarray, bc_weights: np.ndarray) -> np.ndarray:
        return (1.0 - bc_weights[:, None]) * (2.0 * preferences - 1.0)

    def predict_batch(self, observations, preferences, bc_weights, deterministic=True):
        assert observations.ndim == 2 and len(observations) == len(preferences) == len(bc_weights)
        self.calls.append(len(observations))
        return self.action(np.asarray(preferences), np.asarray(bc_weights)).astype(np.float32)


def peak_bc_weight(preferences: np.ndarray) -> np.ndarray:
    """Where :class:`PeakedModel`'s utility peaks: ``0.3 + 0.5 * w_0``."""
    return 0.3 + 0.5 * np.asarray(preferences)[:, 0]


class PeakedModel(FakeModel):
    """Acts ``a = 1 - 8 (w_bc - w_bc*(w))^2`` on every objective, so ``w . R`` is largest at ``w_bc*(w)``."""

    def action(self, preferences: np.ndarray, bc_weights: np.ndarray) -> np.ndarray:
        value = 1.0 - 8.0 * (bc_weights - peak_bc_weight(preferences)) ** 2
        return np.repeat(value[:, None], self.n_objectives, axis=1)
