"""rollout_preferences splits many episodes into bounded batches without changing any episode."""

import numpy as np
import pytest

from sb3_prmorl.evaluation import episode_seeds, rollout_preferences
from sb3_prmorl.toy import TOY_ENV_ID, ScriptedModel
from tests._counting import count_rollouts


def test_batches_of_at_most_max_batch_episodes_match_one_batch(monkeypatch):
    sizes = count_rollouts(monkeypatch)
    rng = np.random.default_rng(0)
    prefs = rng.dirichlet(np.ones(2), size=20)
    weights = rng.uniform(0.2, 1.0, size=20)
    seeds = episode_seeds(0, 20, 1).reshape(-1)
    whole = rollout_preferences(ScriptedModel(), TOY_ENV_ID, prefs, weights, seeds, max_batch_episodes=None)
    split = rollout_preferences(ScriptedModel(), TOY_ENV_ID, prefs, weights, seeds, max_batch_episodes=7)
    assert sizes == [20, 7, 7, 6]
    np.testing.assert_array_equal(split.returns, whole.returns)
    np.testing.assert_array_equal(split.lengths, whole.lengths)


def test_bad_sizes_are_named():
    with pytest.raises(ValueError, match="max_batch_episodes"):
        rollout_preferences(ScriptedModel(), TOY_ENV_ID, np.ones((1, 2)) / 2, [0.5], [0], max_batch_episodes=0)
    with pytest.raises(ValueError, match="no episodes"):
        rollout_preferences(ScriptedModel(), TOY_ENV_ID, np.zeros((0, 2)), [], [])
    with pytest.raises(ValueError, match="one preference, bc weight and seed"):
        rollout_preferences(ScriptedModel(), TOY_ENV_ID, np.ones((2, 2)) / 2, [0.5], [0, 1])
