"""MO-CQL on the trade-off task: its action rises with w1, beats the behaviour's utility at both ends, and its
front, evaluated by rollout, is ordered by preference."""

import numpy as np

from sb3_prmorl.evaluation import evaluate_pareto_front
from sb3_prmorl.toy import TRADEOFF_ENV_ID, preference_sweep, tradeoff_rewards
from tests._baseline_helpers import make_baseline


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
    # The front through the batched rollout: objective 1 (served by a = 1) rises with w1, objective 2 falls.
    front = evaluate_pareto_front(model, TRADEOFF_ENV_ID, preferences[::5], n_episodes=2).mean_returns
    assert np.all(np.diff(front[:, 0]) > 0) and np.all(np.diff(front[:, 1]) < 0), front
