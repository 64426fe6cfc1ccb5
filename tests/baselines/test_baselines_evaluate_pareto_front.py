"""evaluate_pareto_front runs every baseline through the real batched rollout, at the target preferences."""

import gymnasium as gym
import numpy as np
import pytest

from sb3_prmorl.data import MODataset
from sb3_prmorl.evaluation import evaluate_pareto_front
from sb3_prmorl.toy import BASELINE_SETTINGS, TOY_ENV_ID, TOY_HORIZON


def toy_dataset(n_trajectories: int = 80, seed: int = 0) -> MODataset:
    """Episodes of the toy env by behaviour policies ``a = 2 w_b - 1 + noise``: objective k's return is ~2 H w_bk."""
    rng = np.random.default_rng(seed)
    env = gym.make(TOY_ENV_ID)
    trajectories = []
    for index, preference in enumerate(rng.dirichlet(np.ones(2), size=n_trajectories)):
        observation, _ = env.reset(seed=index)
        steps: dict[str, list] = {key: [] for key in ("observations", "actions", "rewards", "next_observations")}
        for _ in range(TOY_HORIZON):
            action = np.clip(2 * preference - 1 + 0.1 * rng.normal(size=2), -1, 1).astype(np.float32)
            next_observation, reward, _, _, _ = env.step(action)
            for key, value in zip(steps, (observation, action, reward, next_observation), strict=True):
                steps[key].append(value)
            observation = next_observation
        trajectory = {key: np.array(values) for key, values in steps.items()}
        trajectory["terminals"] = np.zeros(TOY_HORIZON, dtype=bool)
        trajectory["timeouts"] = np.arange(TOY_HORIZON) == TOY_HORIZON - 1
        trajectories.append(trajectory)
    return MODataset.from_trajectories(trajectories, env_id=TOY_ENV_ID)


@pytest.mark.parametrize("name", list(BASELINE_SETTINGS))
def test_evaluate_pareto_front_runs_each_baseline(name):
    cls, settings = BASELINE_SETTINGS[name]
    model = cls(dataset=toy_dataset(), seed=0, **settings)
    model.learn(300 if name != "MOCQL" else 30)
    preferences = np.array([[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]])
    result = evaluate_pareto_front(model, preferences=preferences, n_episodes=2)
    assert result.episode_returns.shape == (3, 2, 2)
    assert np.all(np.isfinite(result.mean_returns))
    # The imitators follow the behaviour of the target preference: objective 1's return rises with w1. MO-CQL
    # maximises w . Q instead, and here the objectives do not conflict (each rewards its own action dimension, so
    # a = (1, 1) is best wherever both weights are positive): its front need not be ordered in this env. It is
    # checked for order on the trade-off task instead (test_baseline_mocql_beats_behaviour.py).
    if name != "MOCQL":
        first = result.mean_returns[:, 0]
        assert first[0] < first[1] < first[2] and first[2] - first[0] > TOY_HORIZON, result.mean_returns
