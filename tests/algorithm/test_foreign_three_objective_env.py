"""An env from another package (mo-gymnasium's convention: a vector reward and ``reward_space``), made with
``gymnasium.make``, serves PRMORL as its env instance with three objectives: training, adaptation, evaluation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from sb3_prmorl import PRMORL, evaluate_pareto_front
from sb3_prmorl.data import MODataset
from sb3_prmorl.preferences import simplex_lattice
from sb3_prmorl.rollout import resolve_env
from sb3_prmorl.toy import small_policy_kwargs

ENV_ID = "ForeignThreeObjective-v0"


class ForeignThreeObjectiveEnv(gym.Env):
    """Three objectives: one per action component, and an energy cost weighted by ``energy_weight``."""

    def __init__(self, energy_weight: float = 0.5) -> None:
        self.energy_weight = energy_weight
        self.observation_space = spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.reward_space = spaces.Box(-np.inf, np.inf, (3,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.np_random.normal(size=3).astype(np.float32), {}

    def step(self, action):
        action = np.clip(action, -1.0, 1.0)
        rewards = np.array([action[0], action[1], -self.energy_weight * float(action @ action)], dtype=np.float32)
        return self.np_random.normal(size=3).astype(np.float32), rewards, False, False, {}


if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point=ForeignThreeObjectiveEnv, max_episode_steps=10, disable_env_checker=True)


def _dataset(n_trajectories: int = 40, length: int = 10) -> MODataset:
    rng = np.random.default_rng(0)
    n = n_trajectories * length
    actions = rng.uniform(-1, 1, size=(n, 2))
    rewards = np.column_stack((actions[:, 0], actions[:, 1], -0.5 * (actions**2).sum(axis=1)))
    ends = np.zeros(n, dtype=bool)
    ends[length - 1 :: length] = True
    return MODataset(
        observations=rng.normal(size=(n, 3)),
        actions=actions,
        rewards=rewards,
        next_observations=rng.normal(size=(n, 3)),
        terminals=np.zeros(n, dtype=bool),
        timeouts=ends,
        trajectory_lengths=np.full(n_trajectories, length),
        metadata={"source": "test"},
    )


def test_a_foreign_env_made_by_gymnasium_trains_adapts_and_evaluates():
    env = gym.make(ENV_ID)
    model = PRMORL(
        "MSEPolicy", env=env, dataset=_dataset(), batch_size=32, seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy")
    )
    model.learn(30)
    lattice = simplex_lattice(3, 2)
    model.adapt_weight(preference=lattice, n_iterations=1, n_trajectories=2, max_steps=5)
    assert model.bc_weights_for(lattice).shape == (6,)
    result = evaluate_pareto_front(model, preferences=lattice, n_episodes=1, max_steps=5)
    # The rollouts re-made the env by its id and summed its three rewards over the 5 steps.
    assert result.mean_returns.shape == (6, 3)
    assert np.all(result.mean_returns[:, 2] <= 0) and np.all(np.abs(result.mean_returns[:, :2]) <= 5)
    assert np.isfinite(result.hypervolume) and np.isfinite(result.expected_utility)


def test_an_instance_is_rolled_out_with_the_arguments_it_was_made_with():
    model = PRMORL(
        "MSEPolicy", dataset=_dataset(), batch_size=32, seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy")
    )
    model.learn(10)
    made = gym.make(ENV_ID, energy_weight=2.0, max_episode_steps=4)
    assert resolve_env(made) == (ENV_ID, {"energy_weight": 2.0, "max_episode_steps": 4})
    assert resolve_env(gym.make(ENV_ID)) == (ENV_ID, {})
    lattice = simplex_lattice(3, 1)
    front = evaluate_pareto_front(model, env=made, preferences=lattice, n_episodes=1)
    same = evaluate_pareto_front(
        model, env=ENV_ID, preferences=lattice, n_episodes=1, max_steps=4, env_kwargs={"energy_weight": 2.0}
    )
    default = evaluate_pareto_front(model, env=ENV_ID, preferences=lattice, n_episodes=1)
    np.testing.assert_array_equal(front.episode_returns, same.episode_returns)
    assert not np.allclose(front.episode_returns, default.episode_returns)
    # Given at construction, the instance's arguments also serve evaluate and adapt without an env.
    built_with = PRMORL(
        "MSEPolicy", env=made, dataset=_dataset(), seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy")
    )
    assert resolve_env(None, built_with) == (ENV_ID, {"energy_weight": 2.0, "max_episode_steps": 4})


def test_an_instance_without_an_id_is_refused_where_rollouts_need_one():
    unregistered = gym.wrappers.TimeLimit(ForeignThreeObjectiveEnv(), 10)
    model = PRMORL(
        "MSEPolicy",
        env=unregistered,
        dataset=_dataset(),
        batch_size=32,
        seed=0,
        policy_kwargs=small_policy_kwargs("MSEPolicy"),
    )
    model.learn(2)
    # Training needs no id; batched rollouts re-make the env, so they refuse one they cannot re-make.
    with pytest.raises(ValueError, match="the model has no env_id; pass an env id"):
        evaluate_pareto_front(model, preferences=simplex_lattice(3, 1), n_episodes=1, max_steps=2)
    with pytest.raises(ValueError, match="create it with gymnasium.make or pass the env id"):
        evaluate_pareto_front(model, env=unregistered, preferences=simplex_lattice(3, 1), n_episodes=1, max_steps=2)
