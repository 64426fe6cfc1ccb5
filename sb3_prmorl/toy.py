"""
Toy tasks with known answers, for tests, examples and the toy benchmarks (as SB3's ``common/envs`` are).

- ``ToyMO-v0`` (:class:`ToyMOEnv`): a 10-step vector-reward env whose reward is ``1 + a + noise`` per objective.
- ``ToyTradeoff-v0`` (:class:`TradeoffEnv`) and :func:`tradeoff_dataset`: a one-step trade-off whose rewards
  ``[-(a - 1)^2, -(a + 1)^2]`` make ``a = w_1 - w_2`` the best action for preference ``w``.
- :class:`ScriptedModel` and :class:`PeakedModel`: stand-ins for a trained preference-conditioned model, with the
  protocol that evaluation and weight adaptation use; :class:`PeakedModel`'s best ``w_bc`` per preference is
  :func:`peak_bc_weight`, so an adaptation method can be checked against it.
- :func:`small_policy_kwargs` and :data:`BASELINE_SETTINGS`: network sizes and settings under which PRMORL and the
  baselines learn these tasks in seconds.

Importing this module registers both env ids with Gymnasium.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_prmorl.baselines import BCP, MOCQL, MORvS
from sb3_prmorl.data import MODataset

__all__ = [
    "BASELINE_SETTINGS",
    "TOY_ENV_ID",
    "TOY_HORIZON",
    "TRADEOFF_ENV_ID",
    "PeakedModel",
    "ScriptedModel",
    "ToyMOEnv",
    "TradeoffEnv",
    "peak_bc_weight",
    "preference_sweep",
    "small_policy_kwargs",
    "tradeoff_dataset",
    "tradeoff_rewards",
]

TOY_ENV_ID = "ToyMO-v0"
TOY_HORIZON = 10
#: The one-step trade-off task of :func:`tradeoff_dataset` as a registered env, for evaluation by rollout.
TRADEOFF_ENV_ID = "ToyTradeoff-v0"


class ToyMOEnv(gym.Env):
    """
    ``n_objectives`` objectives, reward ``1 + a + noise`` per objective for an action ``a`` in ``[-1, 1]^n``; the
    observation holds a reset-time noise level drawn from the seed, so episodes differ only through their seeds.

    :param noise: scale of the reset-time noise added to every reward
    :param n_objectives: number of objectives (and action dimensions)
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
        """Draw the episode's noise level."""
        super().reset(seed=seed)
        self._level = float(self.np_random.uniform(-1.0, 1.0))
        self._t = 0
        return self._obs(), {}

    def step(self, action):
        """The vector reward ``1 + a + noise * level``; truncated after :data:`TOY_HORIZON` steps."""
        action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        reward = (1.0 + action + self.noise * self._level).astype(np.float32)
        self._t += 1
        return self._obs(), reward, False, self._t >= TOY_HORIZON, {}


def tradeoff_rewards(actions: np.ndarray) -> np.ndarray:
    """Rewards ``[-(a - 1)^2, -(a + 1)^2]`` of a 1-D action: preference w is best served by ``a = w1 - w2``."""
    a = np.asarray(actions, dtype=np.float64).reshape(-1)
    return np.stack((-((a - 1.0) ** 2), -((a + 1.0) ** 2)), axis=1)


def tradeoff_dataset(n_trajectories: int = 1500, noise: float = 0.4, seed: int = 0) -> MODataset:
    """
    One-step trajectories from behaviour policies of mixed preferences ``w_b``: ``a = clip(w_b1 - w_b2 + noise)``.

    :param n_trajectories: trajectories (one transition each)
    :param noise: standard deviation of the behaviour's action noise
    :param seed: seed of the draws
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


class TradeoffEnv(gym.Env):
    """One step: a normal 2-D observation, then the rewards of :func:`tradeoff_rewards` and termination."""

    def __init__(self) -> None:
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.reward_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """A normal observation."""
        super().reset(seed=seed)
        return self.np_random.normal(size=2).astype(np.float32), {}

    def step(self, action):
        """The trade-off rewards of the (clipped) action, and the end of the episode."""
        rewards = tradeoff_rewards(np.clip(action, -1.0, 1.0))[0].astype(np.float32)
        return np.zeros(2, dtype=np.float32), rewards, True, False, {}


for _env_id, _entry_point, _horizon in ((TOY_ENV_ID, ToyMOEnv, TOY_HORIZON), (TRADEOFF_ENV_ID, TradeoffEnv, 1)):
    if _env_id not in gym.registry:
        gym.register(_env_id, entry_point=_entry_point, max_episode_steps=_horizon, disable_env_checker=True)


class ScriptedModel:
    """
    The protocol evaluation and adaptation rely on (``predict_batch``, ``takes_bc_weight``, ``n_objectives``,
    ``bc_weight_min``, ``env_id``, ``bc_weights``), with the linear policy ``a = (1 - w_bc)(2 w - 1)``; it records
    each batch size.

    :param n_objectives: number of objectives
    :param bc_weight_min: the smallest w_bc it was "trained" for
    :param env_id: the env it acts in
    """

    takes_bc_weight: ClassVar[bool] = True

    def __init__(self, n_objectives: int = 2, bc_weight_min: float = 0.2, env_id: str | None = TOY_ENV_ID) -> None:
        self.n_objectives = n_objectives
        self.bc_weight_min = bc_weight_min
        self.env_id = env_id
        self.bc_weights = None
        #: the batch size of every ``predict_batch`` call
        self.calls: list[int] = []

    def action(self, preferences: np.ndarray, bc_weights: np.ndarray) -> np.ndarray:
        """The scripted action of each row."""
        return (1.0 - bc_weights[:, None]) * (2.0 * preferences - 1.0)

    def predict_batch(self, observations, preferences, bc_weights, deterministic=True):
        """One action per row, as :meth:`sb3_prmorl.PRMORL.predict_batch`."""
        assert observations.ndim == 2 and len(observations) == len(preferences) == len(bc_weights)
        self.calls.append(len(observations))
        return self.action(np.asarray(preferences), np.asarray(bc_weights)).astype(np.float32)


def peak_bc_weight(preferences: np.ndarray) -> np.ndarray:
    """Where :class:`PeakedModel`'s utility peaks: ``0.3 + 0.5 * w_0``."""
    return 0.3 + 0.5 * np.asarray(preferences)[:, 0]


class PeakedModel(ScriptedModel):
    """Acts ``a = 1 - 8 (w_bc - w_bc*(w))^2`` on every objective, so ``w . R`` is largest at ``w_bc*(w)``."""

    def action(self, preferences: np.ndarray, bc_weights: np.ndarray) -> np.ndarray:
        """The scripted action: its utility peaks at :func:`peak_bc_weight`."""
        value = 1.0 - 8.0 * (bc_weights - peak_bc_weight(preferences)) ** 2
        return np.repeat(value[:, None], self.n_objectives, axis=1)


def small_policy_kwargs(policy: str) -> dict[str, Any]:
    """PRMORL networks a few times smaller than the paper's, so that the toy tasks learn in seconds."""
    actor = {"MSEPolicy": {"net_arch": (64, 64)}, "CVAEPolicy": {"net_arch": (64, 64)}}
    kwargs: dict[str, Any] = {"critic_arch": (64, 64)}
    if policy in actor:
        kwargs["actor_kwargs"] = actor[policy]
    else:
        # The chain's steps are left to PRMORL's n_diffusion_steps / n_flow_steps.
        kwargs["actor_kwargs"] = {"hidden_dim": 64}
    return kwargs


#: Each baseline with networks of 64 x 64 and the settings under which it learns the trade-off task in seconds.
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


def preference_sweep(n: int = 11) -> tuple[np.ndarray, np.ndarray]:
    """``n`` preferences from ``[0, 1]`` to ``[1, 0]`` and as many random observations."""
    weights = np.linspace(0, 1, n)
    return np.random.default_rng(1).normal(size=(n, 2)), np.stack((weights, 1 - weights), axis=1)
