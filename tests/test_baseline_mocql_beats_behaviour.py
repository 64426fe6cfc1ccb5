"""MO-CQL on the trade-off task: its action rises with w1 and beats the behaviour's utility at both ends."""

import numpy as np

from tests._baseline_helpers import make_baseline, preference_sweep
from tests._core_helpers import tradeoff_rewards


def test_mocql_moves_with_the_preference_and_beats_behaviour():
    model = make_baseline("MOCQL")
    dataset = model.dataset
    model.learn(500)
    observations, preferences = preference_sweep()
    actions = model.predict(observations, preferences)[0].reshape(-1)
    assert actions[0] < -0.5 and actions[-1] > 0.5 and actions[-1] - actions[0] > 1.2, actions
    utilities = (tradeoff_rewards(actions) * preferences).sum(axis=1)
    behaviour_utility = (dataset.rewards * dataset.behaviour_preferences).sum(axis=1)
    for end, w in ((0, 0.0), (-1, 1.0)):
        near = np.abs(dataset.behaviour_preferences[:, 0] - w) < 0.1
        assert utilities[end] > behaviour_utility[near].mean(), (utilities[end], behaviour_utility[near].mean())
    stochastic = model.predict(observations, preferences, deterministic=False)[0]
    assert np.all(np.abs(stochastic) <= 1) and not np.allclose(stochastic.reshape(-1), actions)
