"""On a one-step task with a known answer, the learned action follows the preference and beats the data."""

import numpy as np
import pytest

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset, tradeoff_rewards

# Each test here trains more than about 1,000 gradient steps.
pytestmark = pytest.mark.slow


def test_action_moves_with_preference_and_beats_behaviour():
    dataset = tradeoff_dataset()
    model = PRMORL("MSEPolicy", dataset=dataset, batch_size=128, seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy"))
    model.learn(2000)

    weights = np.linspace(0, 1, 11)
    preferences = np.stack((weights, 1 - weights), axis=1)
    observations = np.random.default_rng(1).normal(size=(len(weights), 2))
    actions, _ = model.predict(observations, preferences, bc_weight=model.bc_weight_min)
    actions = actions.reshape(-1)
    # Optimal action for w is w1 - w2: the policy must rise with w1 across the range.
    assert np.all(np.diff(actions) > -0.05), actions
    assert actions[0] < -0.5 and actions[-1] > 0.5, actions

    utilities = (tradeoff_rewards(actions) * preferences).sum(axis=1)
    behaviour_utility = (dataset.rewards * dataset.behaviour_preferences).sum(axis=1)
    for end, w in ((0, 0.0), (-1, 1.0)):
        near = np.abs(dataset.behaviour_preferences[:, 0] - w) < 0.1
        assert utilities[end] > behaviour_utility[near].mean(), (utilities[end], behaviour_utility[near].mean())
