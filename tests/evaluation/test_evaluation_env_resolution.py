"""evaluate_pareto_front accepts an env id, a Gymnasium env, an SB3 VecEnv, or the model's own env id."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_prmorl.evaluation import evaluate_pareto_front, resolve_env
from sb3_prmorl.toy import TOY_ENV_ID, ScriptedModel


def test_every_env_form_resolves_to_its_id():
    env = gym.make(TOY_ENV_ID)
    vec_env = DummyVecEnv([lambda: gym.make(TOY_ENV_ID)])
    assert resolve_env(TOY_ENV_ID) == (TOY_ENV_ID, {})
    assert resolve_env(env) == (TOY_ENV_ID, {})
    assert resolve_env(vec_env) == (TOY_ENV_ID, {})
    assert resolve_env(None, ScriptedModel()) == (TOY_ENV_ID, {})


def test_same_front_whatever_the_env_form():
    prefs = np.array([[0.1, 0.9], [0.9, 0.1]])
    results = [
        evaluate_pareto_front(ScriptedModel(), env, preferences=prefs, n_episodes=2, bc_weight=0.4)
        for env in (TOY_ENV_ID, gym.make(TOY_ENV_ID), DummyVecEnv([lambda: gym.make(TOY_ENV_ID)]), None)
    ]
    for result in results[1:]:
        np.testing.assert_array_equal(result.episode_returns, results[0].episode_returns)


def test_unresolvable_env_is_named():
    with pytest.raises(ValueError, match="no env given"):
        resolve_env(None, ScriptedModel(env_id=None))
    with pytest.raises(ValueError, match="registered Gymnasium id"):
        resolve_env(object())
